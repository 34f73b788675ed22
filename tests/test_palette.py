"""The server's figures and the dashboard draw with one palette (server/palette.py,
web/js/palette.js)."""

from __future__ import annotations

import re

from live_server import REPO

from server import palette


def test_the_dashboard_and_the_server_have_the_same_colours():
    js = (REPO / "web/js/palette.js").read_text()
    exported = {name: re.findall(r'"(#[0-9a-f]{6})"', value)
                for name, value in re.findall(r"export const (\w+) = (\[[^\]]*\]|\"[^\"]*\")", js)}
    assert exported == {"PALETTE": list(palette.PALETTE), "STANCE": [palette.STANCE],
                        "BEFORE": [palette.BEFORE], "AFTER": [palette.AFTER]}
    assert len(set(palette.PALETTE)) == len(palette.PALETTE)


def test_no_figure_module_picks_its_own_colours():
    """Colours in figure code come from the palette (greys and black for axes aside)."""
    for path in ("server/figures.py", "server/experiments/report.py", "server/compensation/report.py"):
        text = (REPO / path).read_text()
        assert not re.search(r'"#[0-9a-fA-F]{6}"|"tab:\w+"|prop_cycle', text), path

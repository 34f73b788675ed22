"""``experiment NAME --engine both``: every engine on the same seeds, one table, CSV and figure
beside each engine's own outputs (server.experiments.cross_engine)."""

from __future__ import annotations

import csv

import pytest

from server.backends.simulation import ENGINES
from server.cli import main as cli_main



def test_both_engines_side_by_side_with_the_paper(tmp_path, capsys):
    code = cli_main(["experiment", "fig13", "--engine", "both", "--trials", "1", "--workers", "1",
                     "--distance", "0.05", "--max-time", "4", "--out", str(tmp_path)])
    assert code == 0
    table = capsys.readouterr().out
    assert "| condition | " + " | ".join(ENGINES) + " | paper |" in table
    assert "101.4 cm left" in table
    rows = list(csv.DictReader((tmp_path / "fig13_engines.csv").open()))
    assert [(r["condition"], r["engine"]) for r in rows] == [(c, e) for c in ("S1", "S2", "S3") for e in ENGINES]
    assert all(r["arrived"] == "1" and r["deviation_mean_cm"] for r in rows)
    assert (tmp_path / "fig13_engines.png").stat().st_size > 0 and (tmp_path / "fig13_engines.md").exists()
    for engine in ENGINES:
        trials = list(csv.DictReader((tmp_path / engine / "fig13_trials.csv").open()))
        assert [t["seed"] for t in trials] == ["0", "0", "0"], "the same seeds on every engine"


def test_unknown_engine_is_refused(tmp_path):
    with pytest.raises(SystemExit):
        cli_main(["experiment", "fig13", "--engine", "ode", "--out", str(tmp_path)])

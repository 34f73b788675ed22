"""``hexapod-cpg figure``: the controller figures are written as real PNGs."""

import subprocess
import sys

import matplotlib.image as mpimg
import numpy as np


def test_figure_cli_writes_fig4_and_fig7(tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "server.cli", "figure", "all", "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=120, check=True,
    )
    for name in ("fig4_gaits.png", "fig7_cpg_sync.png"):
        path = tmp_path / name
        assert str(path) in result.stdout
        image = mpimg.imread(path)
        assert image.shape[0] > 400 and image.shape[1] > 800
        # Not a blank canvas: the bars and curves cover a real share of the pixels.
        assert np.mean(image[..., :3].mean(axis=2) < 0.6) > 0.05

"""What a compensation run writes: result.json and a before/after trajectory figure."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from server.palette import AFTER, BEFORE
from server.plotting import save_figure, subplots


def trajectory_figure(result, path: Path) -> Path:
    """Top view of the uncompensated and the compensated walk against the straight line."""
    data = result.to_dict()
    fig, ax = subplots(figsize=(7, 4.5))
    ax.axhline(0.0, color="0.6", lw=1, ls="--", label="straight line")
    for key, colour in (("before", BEFORE), ("after", AFTER)):
        walk = data[key]
        if not walk:
            continue
        xy = np.asarray(walk["path"], dtype=float).reshape(-1, 2)
        dev = walk["lateral_deviation_m"]
        dev_text = f"{100 * dev:+.1f} cm at 2 m" if dev is not None else walk["outcome"]
        ax.plot(xy[:, 0], xy[:, 1], color=colour, lw=2, label=f"{'uncompensated' if key == 'before' else 'compensated'} {walk['setting']['label']}: {dev_text}")
    ax.axvline(2.0, color="0.8", lw=1)
    ax.set_xlabel("along the initial heading (m)")
    ax.set_ylabel("lateral, + left (m)")
    ax.set_aspect("equal", adjustable="datalim")
    damage = ", ".join(f"{leg} {mode}" for leg, mode in data["damage"].items())
    ax.set_title(f"Compensation of {damage} ({data['n_cpgs']} CPGs, {data['method']}, {data['trials']} trials)", fontsize=10)
    ax.legend(fontsize=8, loc="best")
    return save_figure(fig, path)


def write_report(result, out: Path) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    json_path = out / "result.json"
    json_path.write_text(json.dumps(result.to_dict(), indent=1))
    return [json_path, trajectory_figure(result, out / "trajectories.png")]

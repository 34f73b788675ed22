"""Experiment outputs in the manner of the paper: CSV of every trial, PNG figures, a
markdown table (paper Fig. 4, 10, 12, 13; amosii.md §9)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

from server.palette import PALETTE
from server.plotting import save_figure, subplots

CSV_FIELDS = (
    "condition", "trial", "seed", "outcome", "arrived", "lateral_deviation_m", "distance_m",
    "heading_change_deg", "mean_speed_m_s", "time_s", "final_lateral_m",
)


def _cm(x: float | None) -> str:
    return "–" if x is None else f"{100 * x:.1f}"


def markdown_table(result) -> str:
    lines = [
        f"**{result.name}** (seed {result.seed}): lateral deviation at the target distance, arrived trials only; + = left",
        "",
        "| condition | arrived | deviation mean ± sd (cm) | abs. deviation mean (cm) | heading change (°) | speed (cm/s) |",
        "|---|---|---|---|---|---|",
    ]
    for label, s in result.summary.items():
        sd = "" if s["deviation_std_m"] is None else f" ± {_cm(s['deviation_std_m'])}"
        lines.append(
            f"| {label} | {s['arrived']}/{s['trials']} | {_cm(s['deviation_mean_m'])}{sd} | "
            f"{_cm(s['abs_deviation_mean_m'])} | {s['heading_change_mean_deg']:+.1f} | {100 * s['speed_mean_m_s']:.2f} |"
        )
    return "\n".join(lines) + "\n"


def write_csv(result, path: Path) -> None:
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=CSV_FIELDS, extrasaction="ignore")
        writer.writeheader()
        for row in result.trials:
            writer.writerow(row)


def plot_trajectories(result, path: Path) -> None:
    """Paths in the tape frame, one colour per condition (paper Fig. 10)."""
    fig, ax = subplots(figsize=(7, 5))
    colours = PALETTE
    for i, label in enumerate(result.summary):
        for row in (r for r in result.trials if r["condition"] == label):
            xy = list(zip(*row["path"])) if row["path"] else ([], [])
            ax.plot(xy[0], xy[1], color=colours[i % len(colours)], lw=1.2, alpha=0.8,
                    label=label if row["trial"] == 0 else None)
            if not row["arrived"] and row["path"]:
                ax.plot(*row["path"][-1], "x", color=colours[i % len(colours)])
    target = max(r.get("distance_m", 0) for r in result.trials) if result.trials else 2.0
    ax.axhline(0.0, color="k", lw=0.8, ls=":")
    ax.axvline(target, color="grey", lw=0.8, ls="--")
    ax.set_xlabel("distance along the line (m)")
    ax.set_ylabel("lateral deviation (m, + left)")
    ax.set_title(f"{result.name}: trajectories (x = did not arrive)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=8)
    save_figure(fig, path, dpi=120)


def plot_deviation_bars(result, path: Path) -> None:
    """Mean |lateral deviation| per condition with every trial as a dot (paper Fig. 12, 13)."""
    fig, ax = subplots(figsize=(6, 4))
    labels = list(result.summary)
    for i, label in enumerate(labels):
        s = result.summary[label]
        rows = [r for r in result.trials if r["condition"] == label]
        if s["arrived"]:
            ax.bar(i, 100 * s["abs_deviation_mean_m"], color=PALETTE[i % len(PALETTE)], alpha=0.7)
            ax.text(i, 100 * s["abs_deviation_mean_m"], f"{100 * s['abs_deviation_mean_m']:.1f}", ha="center", va="bottom")
            dots = [100 * abs(r["lateral_deviation_m"]) for r in rows if r["arrived"]]
            ax.plot([i] * len(dots), dots, "k.", ms=5)
        if s["arrived"] < s["trials"]:
            ax.text(i, 1.0, f"did not arrive\n{s['trials'] - s['arrived']}/{s['trials']}", ha="center", va="bottom", fontsize=8)
    ax.set_xticks(range(len(labels)), labels)
    ax.set_ylabel("lateral deviation (cm)")
    ax.set_title(f"{result.name}: deviation after the target distance")
    save_figure(fig, path, dpi=120)


def plot_speeds(result, path: Path) -> None:
    """Mean walking speed per condition with the spread over trials (paper Fig. 4)."""
    fig, ax = subplots(figsize=(6, 4))
    labels = list(result.summary)
    means = [100 * result.summary[label]["speed_mean_m_s"] for label in labels]
    sds = [100 * (result.summary[label]["speed_std_m_s"] or 0.0) for label in labels]
    ax.bar(range(len(labels)), means, yerr=sds, color=[PALETTE[i % len(PALETTE)] for i in range(len(labels))],
           alpha=0.8, capsize=4)
    ax.set_xticks(range(len(labels)), labels)
    ax.set_xlabel("gait (CPG period)")
    ax.set_ylabel("speed (cm/s)")
    ax.set_title(f"{result.name}: walking speed per gait")
    save_figure(fig, path, dpi=120)


def write_outputs(result, out_dir: Path) -> None:
    """CSV, figures, markdown table and the full result as JSON into ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    csv_path = out_dir / f"{result.name}_trials.csv"
    write_csv(result, csv_path)
    result.csv = str(csv_path)
    figures = [out_dir / f"{result.name}_trajectories.png"]
    plot_trajectories(result, figures[0])
    if result.name == "gaits":
        figures.append(out_dir / f"{result.name}_speeds.png")
        plot_speeds(result, figures[-1])
    else:
        figures.append(out_dir / f"{result.name}_deviation.png")
        plot_deviation_bars(result, figures[-1])
    result.figures = [str(p) for p in figures]
    (out_dir / f"{result.name}_table.md").write_text(result.table_md)
    (out_dir / f"{result.name}_result.json").write_text(json.dumps(result.to_dict()))

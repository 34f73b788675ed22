"""One experiment on every physics engine, side by side with the paper (docs/simulation.md,
"Two engines"): a result that holds in one engine only is a property of that engine.

``hexapod-cpg experiment NAME --engine both`` runs the experiment's conditions on each engine
of ``ENGINES`` with the same seeds (trial k of every condition on seed ``seed + k`` in every
engine, so the engines are compared on the same perturbations), writes each engine's own
outputs into ``OUT/<engine>/`` and the comparison into ``OUT``: a markdown table and a CSV
(per condition and engine: deviation mean ± sd, heading, speed, arrived; the paper's
measurement beside them, amosii.md §9) and one figure with both engines.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Callable

from server.backends.simulation import ENGINES
from server.experiments.runner import ExperimentResult, run_experiment
from server.palette import PALETTE
from server.plotting import save_figure, subplots

#: What the paper measured per condition (amosii.md §9; paper Fig. 4, 10, 12, 13).
PAPER: dict[str, dict[str, str]] = {
    "gaits": {f"P{p}": "speed falls as P rises (Fig. 4)" for p in (4, 5, 6, 8, 9)},
    "fig10": {"middle P4": "curves left", "middle P5": "straight", "middle P6": "still right",
              "middle P8": "sharper right"},
    "fig12": {"S1": "did not arrive (3/3)", "S2": "29.2 cm (abs.)", "S3": "11.8 cm (abs.)"},
    "fig13": {"S1": "101.4 cm left", "S2": "34.2 cm (abs.)", "S3": "3.6 cm (abs.)"},
}
CSV_FIELDS = ("condition", "engine", "trials", "arrived", "deviation_mean_cm", "deviation_std_cm",
              "heading_change_mean_deg", "speed_mean_cm_s", "paper")


def _cm(x: float | None) -> str:
    return "" if x is None else f"{100 * x:.1f}"


def _rows(results: dict[str, ExperimentResult]) -> list[dict]:
    name = next(iter(results.values())).name
    rows = []
    for label in next(iter(results.values())).summary:
        for engine, result in results.items():
            s = result.summary[label]
            rows.append({
                "condition": label, "engine": engine, "trials": s["trials"], "arrived": s["arrived"],
                "deviation_mean_cm": _cm(s["deviation_mean_m"]), "deviation_std_cm": _cm(s["deviation_std_m"]),
                "heading_change_mean_deg": f"{s['heading_change_mean_deg']:.1f}",
                "speed_mean_cm_s": f"{100 * s['speed_mean_m_s']:.2f}", "paper": PAPER.get(name, {}).get(label, ""),
            })
    return rows


def markdown_table(results: dict[str, ExperimentResult]) -> str:
    """Condition per line: each engine's deviation (cm, + left) / heading / speed, the paper's."""
    first = next(iter(results.values()))
    engines = list(results)
    lines = [
        f"**{first.name}** on {', '.join(engines)} (seed {first.seed}, same seeds on every engine): lateral deviation "
        "at the target distance, mean ± sd over arrived trials (cm, + = left) / heading change (°) / speed (cm/s)",
        "",
        "| condition | " + " | ".join(engines) + " | paper |",
        "|---|" + "---|" * len(engines) + "---|",
    ]
    by_key = {(r["condition"], r["engine"]): r for r in _rows(results)}
    for label in first.summary:
        cells = []
        for engine in engines:
            r = by_key[(label, engine)]
            dev = f"{r['deviation_mean_cm']} ± {r['deviation_std_cm'] or '–'}" if r["arrived"] else "–"
            arrived = "" if r["arrived"] == r["trials"] else f" ({r['arrived']}/{r['trials']} arrived)"
            cells.append(f"{dev} / {float(r['heading_change_mean_deg']):+.1f}° / {r['speed_mean_cm_s']}{arrived}")
        lines.append(f"| {label} | " + " | ".join(cells) + f" | {PAPER.get(first.name, {}).get(label, '')} |")
    return "\n".join(lines) + "\n"


def plot_engines(results: dict[str, ExperimentResult], path: Path) -> None:
    """Per condition, each engine's signed deviation (bar: mean, dots: trials); speed for gaits."""
    first = next(iter(results.values()))
    labels = list(first.summary)
    speeds = first.name == "gaits"
    width = 0.8 / len(results)
    fig, ax = subplots(figsize=(7, 4))
    for k, (engine, result) in enumerate(results.items()):
        xs = [i + (k - (len(results) - 1) / 2) * width for i in range(len(labels))]
        for x, label in zip(xs, labels):
            rows = [r for r in result.trials if r["condition"] == label and (speeds or r["arrived"])]
            values = [100 * (r["mean_speed_m_s"] if speeds else r["lateral_deviation_m"]) for r in rows]
            if values:
                ax.bar(x, sum(values) / len(values), width, color=PALETTE[k % len(PALETTE)], alpha=0.75,
                       label=engine if label == labels[0] else None)
                ax.plot([x] * len(values), values, "k.", ms=4)
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xticks(range(len(labels)), labels)
    ax.set_ylabel("speed (cm/s)" if speeds else "lateral deviation at the target (cm, + left)")
    ax.set_title(f"{first.name}: {' vs '.join(results)}")
    ax.legend(fontsize=8)
    save_figure(fig, path, dpi=120)


def run_cross_engine(
    name: str, trials: int = 5, seed: int = 0, settings: dict | None = None, out_dir: Path | str | None = None,
    workers: int | None = None, overrides: dict | None = None, engines: tuple[str, ...] = ENGINES,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[dict[str, ExperimentResult], str]:
    """Run ``name`` on every engine (see module doc): the results per engine and the table."""
    results = {}
    for k, engine in enumerate(engines):
        step = (lambda done, total, k=k: progress(k * total + done, len(engines) * total)) if progress else None
        results[engine] = run_experiment(
            name, trials=trials, seed=seed, settings=settings, workers=workers, progress=step,
            out_dir=None if out_dir is None else Path(out_dir) / engine,
            overrides={**(overrides or {}), "engine": engine},
        )
    table = markdown_table(results)
    if out_dir is not None:
        out = Path(out_dir)
        (out / f"{name}_engines.md").write_text(table)
        with (out / f"{name}_engines.csv").open("w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=CSV_FIELDS)
            writer.writeheader()
            writer.writerows(_rows(results))
        plot_engines(results, out / f"{name}_engines.png")
    return results, table

"""Which of the paper's claims survive the robot's unmeasured physical parameters?

AMOSII's servo stiffness, torque cap, backlash, foot spring and foot–floor friction were
never measured (physics.md §5). This sweeps each over its plausible range, one at a time and
as a Latin-hypercube sample of all of them together, runs the headline conditions at every
point (healthy tripod; Fig. 10 with the middle CPG at 4, 5, 6 and all at 8; Fig. 13 S1 and
S2) and says, for each claim of the paper, at which points it holds (docs/simulation.md,
"Robustness of the paper's claims"). Trials run through :class:`TrialRunner`: a local
process pool, or Ray tasks on a cluster.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from server.backends.physical_spec import AMOSII
from server.backends.simulation import ENGINES, engine_class
from server.experiments.pool import TrialRunner
from server.experiments.runner import conditions_for, summarize
from server.plotting import save_figure, subplots

#: Plausible range of each unmeasured parameter (physics.md §5; the original simulator's
#: 19.6 N·m down to a hobby servo's 2.4 N·m stall torque).
RANGES: dict[str, tuple[float, float]] = {
    "servo.stiffness_nm_per_rad": (30.0, 250.0),
    "servo.torque_cap_nm": (2.4, 19.6),
    "servo.backlash_rad": (0.0, math.radians(1.0)),
    "contact.friction": (0.6, 1.5),
    "foot.stiffness_n_per_m": (500.0, 3000.0),
}
#: The conditions every point runs: (experiment, condition) of server.experiments.runner.
CONDITIONS = {
    "healthy P4": ("gaits", "P4"),
    "fig10 middle 4": ("fig10", "middle P4"),
    "fig10 middle 5": ("fig10", "middle P5"),
    "fig10 middle 6": ("fig10", "middle P6"),
    "fig10 all 8": ("fig10", "middle P8"),
    "fig13 S1": ("fig13", "S1"),
    "fig13 S2": ("fig13", "S2"),
}
#: How far off the line a healthy walk may end and still count as straight (the paper's
#: healthy robot: 3.6 cm at P4, 11.8 cm at P8), and how far a turn must go to count.
STRAIGHT_M = 0.15
TURN_DEG = 10.0


def _abs_dev(s: dict) -> float:
    """Mean |deviation| at the distance; a condition where most trials did not arrive is infinitely far."""
    return s["abs_deviation_mean_m"] if s["arrived"] * 2 > s["trials"] else math.inf


#: claim -> (what it says, test on the per-condition summaries of one point).
CLAIMS: dict[str, tuple[str, Callable[[dict], bool]]] = {
    "healthy straight": (
        f"healthy tripod ends within {100 * STRAIGHT_M:.0f} cm of the line",
        lambda s: _abs_dev(s["healthy P4"]) <= STRAIGHT_M),
    "fig10 turns right": (
        f"Fig. 10 damage, all CPGs at 8: heading turns right by {TURN_DEG:.0f}° or more",
        lambda s: s["fig10 all 8"]["heading_change_mean_deg"] <= -TURN_DEG),
    "fig10 4/5/6 cut to 1/3": (
        "a desynchronized middle CPG at 4, 5 and 6 each cut the all-at-8 deviation to 1/3 or less",
        lambda s: all(_abs_dev(s[f"fig10 middle {p}"]) <= _abs_dev(s["fig10 all 8"]) / 3 for p in (4, 5, 6))),
    "fig10 order 4>5>6>8": (
        "headings ordered: middle at 4 turns furthest left, then 5, 6, all at 8",
        lambda s: (s["fig10 middle 4"]["heading_change_mean_deg"] > s["fig10 middle 5"]["heading_change_mean_deg"]
                   > s["fig10 middle 6"]["heading_change_mean_deg"] > s["fig10 all 8"]["heading_change_mean_deg"])),
    "fig13 5/4/6 compensates": (
        "Fig. 13 damage: periods 5/4/6 end at half the tripod's deviation or less",
        lambda s: _abs_dev(s["fig13 S2"]) <= _abs_dev(s["fig13 S1"]) / 2),
}


@dataclass(frozen=True)
class Point:
    """One setting of the physical parameters: ``kind`` base, one-at-a-time or hypercube."""

    kind: str
    physics: tuple[tuple[str, float], ...]

    @property
    def label(self) -> str:
        return ", ".join(f"{k}={v:.4g}" for k, v in self.physics) or "base"


def sweep_points(engine: str, levels: int = 3, samples: int = 20, seed: int = 0,
                 parameters: tuple[str, ...] | None = None) -> list[Point]:
    """The base spec, ``levels`` evenly spaced values of each parameter alone (its range's
    ends included), and ``samples`` Latin-hypercube points of all parameters together.
    ``parameters`` (default: all of ``RANGES``) limits the sweep to those; parameters the
    engine does not model (PyBullet: backlash) stay at the base value."""
    if not (isinstance(levels, int) and levels >= 2):
        raise ValueError("levels: must be a whole number >= 2")
    if not (isinstance(samples, int) and samples >= 0):
        raise ValueError("samples: must be a whole number >= 0")
    unknown = set(parameters or ()) - set(RANGES)
    if unknown:
        raise ValueError(f"parameters: unknown {', '.join(sorted(unknown))} (known: {', '.join(RANGES)})")
    unmodelled = set(getattr(engine_class(engine), "UNMODELLED_PHYSICS", ()))
    ranges = {k: r for k, r in RANGES.items() if k not in unmodelled and (parameters is None or k in parameters)}
    points = [Point("base", ())]
    for name, (lo, hi) in ranges.items():
        points += [Point("one at a time", ((name, float(v)),)) for v in np.linspace(lo, hi, levels)]
    rng = np.random.default_rng(seed)
    # Latin hypercube: each parameter's range cut into `samples` strata, one sample in each,
    # the strata paired at random across parameters.
    strata = np.stack([(rng.permutation(samples) + rng.random(samples)) / samples for _ in ranges], axis=1)
    for row in strata:
        physics = tuple((name, float(lo + u * (hi - lo))) for (name, (lo, hi)), u in zip(ranges.items(), row))
        points.append(Point("hypercube", physics))
    return points


def run_robustness(
    engine: str = ENGINES[0], trials: int = 2, seed: int = 0, levels: int = 3, samples: int = 20,
    parameters: tuple[str, ...] | None = None, overrides: dict | None = None, workers: int = 2, ray_address: str | None = None, out_dir: Path | str | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> dict:
    """Every point of :func:`sweep_points` × the headline conditions × ``trials`` seeds.

    ``overrides`` apply to every trial (e.g. ``distance_m``, 2 m by default).
    Returns {"points": [...per point: physics, claims held...], "fractions": {claim:
    {"one at a time": f, "hypercube": f}}, "trials": [rows]}; writes CSV, JSON, a markdown
    table and a figure into ``out_dir`` when given."""
    points = sweep_points(engine, levels, samples, seed, parameters)
    jobs, keys = [], []
    for i, point in enumerate(points):
        for name, (experiment, label) in CONDITIONS.items():
            settings = conditions_for(experiment, overrides={
                **(overrides or {}), "engine": engine, "physics": dict(point.physics)})[label]
            for k in range(trials):
                jobs.append((settings, seed + k))
                keys.append((i, name, k))
    rows = []
    with TrialRunner(workers, ray_address) as runner:
        for (i, name, k), result in zip(keys, runner.imap(jobs)):
            rows.append({"point": i, "condition": name, "trial": k, **result.to_dict()})
            if progress:
                progress(len(rows), len(jobs))
    out_points = []
    for i, point in enumerate(points):
        summary = summarize([r for r in rows if r["point"] == i])
        out_points.append({
            "point": i, "kind": point.kind, "physics": dict(point.physics), "label": point.label,
            "summary": summary, "claims": {c: bool(test(summary)) for c, (_, test) in CLAIMS.items()},
        })
    fractions = {
        claim: {kind: _fraction([p for p in out_points if p["kind"] == kind], claim) for kind in ("one at a time", "hypercube")}
        for claim in CLAIMS
    }
    distance_m = jobs[0][0].distance_m
    result = {"engine": engine, "trials_per_condition": trials, "distance_m": distance_m, "seed": seed,
              "base": {c: out_points[0]["claims"][c] for c in CLAIMS}, "fractions": fractions,
              "points": out_points, "trials": rows}
    if out_dir is not None:
        write_outputs(result, Path(out_dir))
    return result


def _fraction(points: list[dict], claim: str) -> float | None:
    return sum(p["claims"][claim] for p in points) / len(points) if points else None


def markdown_table(result: dict) -> str:
    """Per claim: held at the base spec, fraction of one-at-a-time and hypercube points."""
    lines = [f"**robustness** ({result['engine']}, {result['trials_per_condition']} trials per condition, "
             f"{result['distance_m']:g} m): where each claim of the paper holds", "",
             "| claim | base spec | one at a time | Latin hypercube |", "|---|---|---|---|"]
    for claim, (text, _) in CLAIMS.items():
        f = result["fractions"][claim]
        cell = lambda x: "–" if x is None else f"{100 * x:.0f} %"  # noqa: E731
        lines.append(f"| {text} | {'holds' if result['base'][claim] else 'fails'} | {cell(f['one at a time'])} | "
                     f"{cell(f['hypercube'])} |")
    lines += ["", "| one-at-a-time point | " + " | ".join(CLAIMS) + " |", "|---|" + "---|" * len(CLAIMS)]
    for p in result["points"]:
        if p["kind"] != "hypercube":
            lines.append(f"| {p['label']} | " + " | ".join("✓" if p["claims"][c] else "✗" for c in CLAIMS) + " |")
    return "\n".join(lines) + "\n"


def write_outputs(result: dict, out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    fields = ["point", "condition", "trial", "seed", "outcome", "arrived", "lateral_deviation_m", "heading_change_deg",
              "mean_speed_m_s", "distance_m", "time_s"]
    physics_names = sorted({k for p in result["points"] for k in p["physics"]})
    by_point = {p["point"]: p for p in result["points"]}
    with (out / "robustness_trials.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=fields + physics_names, extrasaction="ignore")
        writer.writeheader()
        for row in result["trials"]:
            physics = {**{k: AMOSII.to_dict()[k] for k in physics_names}, **by_point[row["point"]]["physics"]}
            writer.writerow({**row, **physics})
    (out / "robustness_result.json").write_text(json.dumps({k: v for k, v in result.items() if k != "trials"}, indent=1))
    (out / "robustness_table.md").write_text(markdown_table(result))
    _figure(result, out / "robustness.png")


def _figure(result: dict, path: Path) -> None:
    """Left: each one-at-a-time point, claim held or not; right: fraction of the hypercube."""
    oat = [p for p in result["points"] if p["kind"] != "hypercube"]
    claims = list(CLAIMS)
    fig, (ax, bx) = subplots(1, 2, figsize=(12, 4.8), gridspec_kw={"width_ratios": [3, 1]})
    grid = np.array([[p["claims"][c] for p in oat] for c in claims], dtype=float)
    ax.imshow(grid, cmap="RdYlGn", vmin=0, vmax=1, aspect="auto")
    ax.set_yticks(range(len(claims)), claims)
    ax.set_xticks(range(len(oat)), [p["label"].replace("servo.", "").replace("contact.", "").replace("foot.", "foot ")
                                    for p in oat], rotation=70, ha="right", fontsize=7)
    ax.set_title(f"one parameter at a time ({result['engine']}): green holds, red fails")
    fractions = [result["fractions"][c]["hypercube"] or 0.0 for c in claims]
    bx.barh(range(len(claims)), fractions, color="#4c72b0")
    bx.set_yticks(range(len(claims)), [])
    bx.invert_yaxis()
    bx.set_xlim(0, 1)
    bx.set_xlabel("fraction of hypercube points")
    bx.set_title("all parameters at once")
    save_figure(fig, path)

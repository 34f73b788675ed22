"""The paper's experiments as conditions × seeded trials, run in worker processes.

amosii.md §9 and the paper §IV: Fig. 4 (speed per gait), Fig. 10 (CTr of LM, RF, RH locked;
front and hind CPG at period 8; middle CPG at 4, 5, 6, or synchronized at 8), Fig. 12
(S1 damaged at period 8, S2 middle CPG at 5, S3 healthy at 8) and Fig. 13 (RH and LM locked:
S1 tripod, S2 periods 5/4/6, S3 healthy tripod). Trial k of every condition uses seed
``seed + k``, so conditions are compared on the same perturbations (paired trials).
"""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from server.experiments.report import markdown_table, write_outputs
from server.experiments.pool import TrialRunner
from server.experiments.trial import TrialSettings

FIG10_DAMAGE = (("LM", "ctr_locked"), ("RF", "ctr_locked"), ("RH", "ctr_locked"))
FIG13_DAMAGE = (("LM", "ctr_locked"), ("RH", "ctr_locked"))


def _middle(period: int) -> TrialSettings:
    """Fig. 10/12 damage; front and hind at 8, the middle CPG at ``period`` (8 = synchronized)."""
    return TrialSettings(periods=(8, period, 8), synchronized=(period == 8, True), damage=FIG10_DAMAGE)


def _gait(period: int, damage=()) -> TrialSettings:
    return TrialSettings(periods=(period,) * 3, synchronized=(True, True), damage=damage)


#: name -> (description, {condition label: settings}).
CONDITIONS: dict[str, tuple[str, dict[str, TrialSettings]]] = {
    "gaits": (
        "Fig. 4: healthy robot, all CPGs synchronized, speed and straightness per gait (P = 4, 5, 6, 8, 9)",
        {f"P{p}": _gait(p) for p in (4, 5, 6, 8, 9)},
    ),
    "fig10": (
        "Fig. 10: CTr of LM, RF, RH locked; front and hind CPG at period 8; middle CPG at 4, 5, 6 or synchronized (8)",
        {f"middle P{p}": _middle(p) for p in (4, 5, 6, 8)},
    ),
    "fig12": (
        "Fig. 12: S1 LM, RF, RH locked, all at period 8; S2 middle CPG at period 5; S3 healthy at period 8",
        {"S1": _middle(8), "S2": _middle(5), "S3": _gait(8)},
    ),
    "fig13": (
        "Fig. 13: S1 RH and LM locked, tripod (all period 4); S2 front/middle/hind at 5/4/6; S3 healthy tripod",
        {
            "S1": _gait(4, FIG13_DAMAGE),
            "S2": TrialSettings(periods=(5, 4, 6), synchronized=(False, False), damage=FIG13_DAMAGE),
            "S3": _gait(4),
        },
    ),
}
EXPERIMENTS: dict[str, str] = {name: desc for name, (desc, _) in CONDITIONS.items()}
EXPERIMENTS["custom"] = "One condition from settings: n_cpgs, periods, synchronized, damage, distance_m, max_time_s, drive"


@dataclass
class ExperimentResult:
    name: str
    seed: int
    conditions: dict[str, dict]
    trials: list[dict]
    summary: dict[str, dict]
    figures: list[str] = field(default_factory=list)
    table_md: str = ""
    csv: str | None = None

    def to_dict(self) -> dict:
        return asdict(self)


def conditions_for(name: str, settings: dict | TrialSettings | None = None, overrides: dict | None = None) -> dict[str, TrialSettings]:
    """The conditions of an experiment; ``overrides`` (e.g. distance_m) apply to every one."""
    if name == "custom":
        if settings is None:
            raise ValueError("settings: required for the custom experiment")
        base = settings if isinstance(settings, TrialSettings) else TrialSettings.from_dict(settings)
        conditions = {"custom": base}
    elif name in CONDITIONS:
        conditions = dict(CONDITIONS[name][1])
    else:
        raise ValueError(f"experiment: unknown {name!r} (known: {', '.join(EXPERIMENTS)})")
    if overrides:
        unknown = set(overrides) - set(TrialSettings.__dataclass_fields__)
        if unknown:
            raise ValueError(f"overrides: unknown field(s) {', '.join(sorted(unknown))}")
        # JSON-like values (e.g. "sim": {...} from the CLI or REST), checked as custom settings are.
        conditions = {label: TrialSettings.from_dict({**s.to_dict(), **overrides}) for label, s in conditions.items()}
    return conditions


def summarize(trials: list[dict]) -> dict[str, dict]:
    """Per condition: trials, arrived count, mean/std of the signed and absolute deviation
    (arrived trials only), mean speed and heading change."""
    out: dict[str, dict] = {}
    for label in dict.fromkeys(t["condition"] for t in trials):
        rows = [t for t in trials if t["condition"] == label]
        dev = np.array([t["lateral_deviation_m"] for t in rows if t["arrived"]], dtype=float)
        out[label] = {
            "trials": len(rows),
            "arrived": int(sum(t["arrived"] for t in rows)),
            "deviation_mean_m": float(dev.mean()) if dev.size else None,
            "deviation_std_m": float(dev.std(ddof=1)) if dev.size > 1 else None,
            "abs_deviation_mean_m": float(np.abs(dev).mean()) if dev.size else None,
            "abs_deviation_std_m": float(np.abs(dev).std(ddof=1)) if dev.size > 1 else None,
            "speed_mean_m_s": float(np.mean([t["mean_speed_m_s"] for t in rows])),
            "speed_std_m_s": float(np.std([t["mean_speed_m_s"] for t in rows], ddof=1)) if len(rows) > 1 else None,
            "heading_change_mean_deg": float(np.mean([t["heading_change_deg"] for t in rows])),
        }
    return out


def run_trials(
    conditions: dict, trials: int, seed: int = 0, workers: int | None = None,
    progress: Callable[[int, int], None] | None = None, ray_address: str | None = None,
) -> list[dict]:
    """Every condition ``trials`` times (trial k on seed ``seed + k``), in ``workers``
    processes (default: CPU count; 1 runs in this process) or as Ray tasks; one row per trial."""
    jobs = [(label, k, s, seed + k) for label, s in conditions.items() for k in range(trials)]
    workers = min(workers or os.cpu_count() or 1, len(jobs))
    rows: list[dict] = []
    with TrialRunner(workers, ray_address) as runner:
        for (label, k, _, _), result in zip(jobs, runner.imap([(s, sd) for _, _, s, sd in jobs])):
            rows.append({"condition": label, "trial": k, **result.to_dict()})
            if progress:
                progress(len(rows), len(jobs))
    return rows


def run_experiment(
    name: str, trials: int = 5, seed: int = 0, settings: dict | TrialSettings | None = None,
    out_dir: Path | str | None = None, workers: int | None = None,
    progress: Callable[[int, int], None] | None = None, overrides: dict | None = None,
) -> ExperimentResult:
    """Run every condition of ``name`` ``trials`` times; write CSV, PNGs and a markdown
    table into ``out_dir`` when given. ``workers`` processes (default: CPU count; 1 runs
    in this process)."""
    if not isinstance(trials, int) or isinstance(trials, bool) or trials < 1:
        raise ValueError("trials: must be a positive integer")
    if workers is not None and (not isinstance(workers, int) or workers < 1):
        raise ValueError("workers: must be a positive integer")
    conditions = conditions_for(name, settings, overrides)
    rows = run_trials(conditions, trials, seed, workers, progress)
    result = ExperimentResult(
        name=name, seed=seed, conditions={label: s.to_dict() for label, s in conditions.items()},
        trials=rows, summary=summarize(rows),
    )
    result.table_md = markdown_table(result)
    if out_dir is not None:
        write_outputs(result, Path(out_dir))
    return result

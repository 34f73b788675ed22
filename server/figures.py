"""Figures of the controller alone, in the manner of the paper: Fig. 4 (gait diagram per
period) and Fig. 7 (master vs client x1, synchronized and not). ``hexapod-cpg figure``."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from controller import GAIT_NAMES, LocomotionController
from controller.analysis import swing_diagram
from server.palette import PALETTE, STANCE
from server.plotting import save_figure, subplots

#: Leg rows top to bottom with the paper's names (R1 = RF ... L3 = LH).
PAPER_LEG_ROWS = (("R1", 0), ("R2", 1), ("R3", 2), ("L1", 3), ("L2", 4), ("L3", 5))
WARMUP_UPDATES = 3000  # the master's orbit has converged by then at every gait period


def gait_figure(path: Path, window_updates: int = 360) -> Path:
    """Fig. 4: stance (filled) and swing (white) per leg, for periods 9, 8, 6, 5, 4."""
    periods = (9, 8, 6, 5, 4)
    fig, axes = subplots(len(periods), 1, figsize=(9, 9), sharex=True)
    for ax, period in zip(axes, periods):
        ctrl = LocomotionController(n_cpgs=1, period=period)
        swing_diagram(ctrl, WARMUP_UPDATES)
        stance = ~swing_diagram(ctrl, window_updates)
        for row, (name, leg) in enumerate(PAPER_LEG_ROWS):
            runs = _runs(stance[:, leg])
            ax.broken_barh(runs, (row - 0.4, 0.8), color=STANCE)
        ax.set_yticks(range(6), [name for name, _ in PAPER_LEG_ROWS])
        ax.set_ylim(5.6, -0.6)
        ax.set_title(f"P = {period}: {GAIT_NAMES[period].replace('_', ' ')}  (cycle {period * (2 * period + 1)} updates)", fontsize=10, loc="left")
    axes[-1].set_xlabel("controller updates (filled = stance, white = swing)")
    return _save(fig, "Gaits from the CPG period alone (cf. paper Fig. 4)", path)


def _save(fig, title: str, path: Path) -> Path:
    fig.suptitle(title)
    return save_figure(fig, path)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(start, length) of each run of True."""
    edges = np.diff(np.concatenate([[0], mask.astype(int), [0]]))
    starts, ends = np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0]
    return list(zip(starts, ends - starts))


def cpg_figure(path: Path, window_updates: int = 60) -> Path:
    """Fig. 7: x1 of the master (period 4) and a client, (a) synchronized, (b) at period 5."""
    fig, axes = subplots(2, 1, figsize=(9, 5.5), sharex=True)
    for ax, synchronized, title in (
        (axes[0], True, "(a) synchrony: client's M-neuron active"),
        (axes[1], False, "(b) asynchrony: client at its own period 5"),
    ):
        ctrl = LocomotionController(n_cpgs=3, period=4)
        if not synchronized:
            ctrl.set_period(1, 5)
            ctrl.set_synchronized(1, False)
        for _ in range(WARMUP_UPDATES):
            ctrl.step()
        x1 = np.empty((window_updates, 2))
        for t in range(window_updates):
            ctrl.step()
            x1[t] = ctrl.modules[0].cpg.o1, ctrl.modules[1].cpg.o1
        ax.plot(x1[:, 0], "-o", ms=3, color=PALETTE[0], label="master x1 (P = 4)")
        ax.plot(x1[:, 1], "--s", ms=3, color=PALETTE[1], label="client x1" + (" (synchronized)" if synchronized else " (P = 5)"))
        ax.set_ylabel("x1")
        ax.set_ylim(-0.05, 1.1)
        ax.set_title(title, fontsize=10, loc="left")
        ax.legend(loc="upper right", fontsize=8, ncol=2)
    axes[-1].set_xlabel("controller updates")
    return _save(fig, "Master and client CPG outputs (cf. paper Fig. 7)", path)


FIGURES = {"gaits": ("fig4_gaits.png", gait_figure), "cpg": ("fig7_cpg_sync.png", cpg_figure)}


def run(args: argparse.Namespace) -> int:
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    names = FIGURES if args.figure == "all" else [args.figure]
    for name in names:
        filename, make = FIGURES[name]
        print(make(out / filename))
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "figure", help="controller figures like the paper's Fig. 4 and Fig. 7",
        description="Draw figures of the controller alone (no simulator), as PNG files in --out. "
                    "gaits: the gait diagram (stance/swing per leg) of each stabilised period, cf. Fig. 4; "
                    "cpg: the master's and a client's x1, synchronized and not, cf. Fig. 7; all: both.")
    p.add_argument("figure", choices=[*FIGURES, "all"],
                   help="gaits (fig4_gaits.png), cpg (fig7_cpg_sync.png) or all")
    p.add_argument("--out", default="figures", help="output directory (default: figures)")
    p.set_defaults(func=run)

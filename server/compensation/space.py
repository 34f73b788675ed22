"""The space of CPG settings a damage compensation searches.

A candidate gives the master a gait period and each client either its M-neuron
(synchronized to the master) or its own gait period: 5 · 6^(n−1) candidates, 180 for three
CPGs and 38 880 for six.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from controller import GAIT_NAMES

#: Gait periods a CPG may take (amosii.md §1: the orbits chaos control stabilises).
PERIODS: tuple[int, ...] = tuple(sorted(GAIT_NAMES))
#: A client gene: 0 = synchronized, k = own period PERIODS[k − 1].
SYNC = 0


@dataclass(frozen=True, order=True)
class Candidate:
    """One CPG setting: the master's period and one gene per client."""

    genes: tuple[int, ...]

    @property
    def n_cpgs(self) -> int:
        return len(self.genes)

    @property
    def periods(self) -> tuple[int, ...]:
        """Own period per CPG (a synchronized client oscillates with the master's)."""
        master = PERIODS[self.genes[0]]
        return (master, *(master if g == SYNC else PERIODS[g - 1] for g in self.genes[1:]))

    @property
    def synchronized(self) -> tuple[bool, ...]:
        return (False, *(g == SYNC for g in self.genes[1:]))

    def label(self) -> str:
        """e.g. ``8/5/s``: master 8, middle at 5, hind synchronized."""
        return "/".join(
            [str(PERIODS[self.genes[0]])] + ["s" if g == SYNC else str(PERIODS[g - 1]) for g in self.genes[1:]]
        )

    def to_dict(self) -> dict:
        return {"label": self.label(), "periods": list(self.periods), "synchronized": list(self.synchronized)}

    @classmethod
    def from_setting(cls, periods, synchronized) -> "Candidate":
        """From per-CPG periods and sync flags (the master's flag is ignored)."""
        genes = [PERIODS.index(periods[0])]
        for p, s in zip(periods[1:], synchronized[1:]):
            genes.append(SYNC if s else PERIODS.index(p) + 1)
        return cls(tuple(genes))


class CompensationSpace:
    """All candidates for ``n_cpgs`` CPGs, with the moves a local search makes."""

    def __init__(self, n_cpgs: int):
        if n_cpgs not in (3, 6):
            raise ValueError(f"cpgs must be 3 or 6 for a compensation, got {n_cpgs!r}")
        self.n_cpgs = n_cpgs
        self.choices = (len(PERIODS), *([len(PERIODS) + 1] * (n_cpgs - 1)))

    @property
    def size(self) -> int:
        return int(np.prod(self.choices))

    def __iter__(self):
        for genes in itertools.product(*(range(c) for c in self.choices)):
            yield Candidate(genes)

    def uncompensated(self, period: int) -> Candidate:
        """Every CPG at ``period``, all clients synchronized: where the damage leaves the robot."""
        return Candidate((PERIODS.index(period), *([SYNC] * (self.n_cpgs - 1))))

    def random(self, rng: np.random.Generator) -> Candidate:
        return Candidate(tuple(int(rng.integers(c)) for c in self.choices))

    def neighbour(self, candidate: Candidate, rng: np.random.Generator) -> Candidate:
        """Change one CPG's gene to another value."""
        genes = list(candidate.genes)
        i = int(rng.integers(self.n_cpgs))
        genes[i] = (genes[i] + 1 + int(rng.integers(self.choices[i] - 1))) % self.choices[i]
        return Candidate(tuple(genes))

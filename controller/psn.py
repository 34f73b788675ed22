"""Phase switching network (amosii.md §3): the post-processed CPG signals (c0, c1) to the
signal n11 that drives every leg; I2 = 1 selects the forward phase relation."""

from __future__ import annotations

import math

tanh = math.tanh


class PhaseSwitchingNetwork:
    """Twelve tanh units, each computed from the previous update's values (amosii.md §3)."""

    def __init__(self, I2: float = 1.0):
        self.I2 = I2
        self.reset()

    def reset(self) -> None:
        self.n = [0.0] * 12
        self._c0 = 0.0
        self._c1 = 0.0

    @property
    def n11(self) -> float:
        return self.n[11]

    def step(self, c0: float, c1: float) -> float:
        n, c0p, c1p, I2 = self.n, self._c0, self._c1, self.I2
        self.n = [
            tanh(-I2 + 1.0),
            tanh(I2),
            tanh(0.5 * c1p - 5.0 * n[0]),
            tanh(0.5 * c0p - 5.0 * n[1]),
            tanh(0.5 * c0p - 5.0 * n[0]),
            tanh(0.5 * c1p - 5.0 * n[1]),
            tanh(0.5 * n[2] + 0.5),
            tanh(0.5 * n[3] + 0.5),
            tanh(0.5 * n[4] + 0.5),
            tanh(0.5 * n[5] + 0.5),
            tanh(3.0 * n[6] + 3.0 * n[7] - 1.35),
            tanh(3.0 * n[8] + 3.0 * n[9] - 1.35),
        ]
        self._c0, self._c1 = c0, c1
        return self.n[11]

"""CPG post-processing: a hysteresis unit with a time window and an integrator per CPG
output, turning the P-periodic CPG output into a sawtooth of period P·(2P+1) (amosii.md §2)."""

from __future__ import annotations

import math

#: Hysteresis thresholds θh for the first and the second CPG output.
THETA_H = (-0.5, -0.6)


class SawtoothUnit:
    """Post-processing of one CPG output (amosii.md §2).

    Every N = 2P+1 updates the hysteresis unit h ← s(1.1·h + 8·(o + θh)) samples the
    output (on the other updates its input is 0), s(x) = tanh(5x). The integrator resets
    when h jumps (|Δh| > 0.5) and then ramps by 2/N while h is on its active side, by
    2/((1 − P)·N) otherwise, clipped to [−1, 1]. ``sign`` = +1 for the first neuron, −1
    for the second (its integrator uses the opposite signs).
    """

    def __init__(self, theta_h: float, sign: int):
        self.theta_h = theta_h
        self.sign = sign
        self.reset()

    def reset(self) -> None:
        self.h = 0.0
        self.out = 0.0

    def step(self, o: float, period: int, k: int) -> float:
        """Advance with the CPG output ``o``; ``k`` = updates since the timebase reset."""
        n = 2 * period + 1
        drive = 8.0 * (o + self.theta_h) if k % n == 0 else 0.0
        h = math.tanh(5.0 * (1.1 * self.h + drive))
        active = self.sign * h > 0.0
        if abs(h - self.h) > 0.5:
            self.out = -1.0 if active else 1.0
        self.h = h
        if active:
            self.out += 2.0 / n
        elif period > 1:  # P = 1 has no falling ramp (and 1 − P = 0)
            self.out += 2.0 / ((1 - period) * n)
        self.out = min(1.0, max(-1.0, self.out))
        return self.out


class PostProcessing:
    """Both outputs of one CPG to the two sawtooth signals (c0, c1)."""

    def __init__(self):
        self.units = (SawtoothUnit(THETA_H[0], +1), SawtoothUnit(THETA_H[1], -1))

    def reset(self) -> None:
        for unit in self.units:
            unit.reset()

    def step(self, o1: float, o2: float, period: int, k: int) -> tuple[float, float]:
        return self.units[0].step(o1, period, k), self.units[1].step(o2, period, k)

"""Velocity regulating network, one per body side (amosii.md §3): approximates x·y with
x = tanh(1.75·n11) and y = tanh(5·I); I = −1 walks that side forward, +1 reverses it."""

from __future__ import annotations

import math

tanh = math.tanh

W = 1.7246
BIAS = -2.48285


class VelocityRegulatingNetwork:
    """Input units, four hidden units and an output, each a step behind the last (§3).

    The input units' tanh matters: x and y fed raw into the hidden units saturate them
    and the output is identically 0 (amosii.md §3).
    """

    def __init__(self):
        self.reset()

    def reset(self) -> None:
        self.x = 0.0
        self.y = 0.0
        self.hidden = (0.0, 0.0, 0.0, 0.0)  # (+,+) (−,−) (+,−) (−,+)
        self.out = 0.0

    def step(self, n11: float, I: float) -> float:
        x, y = self.x, self.y
        hpp, hmm, hpm, hmp = self.hidden
        self.out = tanh(0.5 * (hpp + hmm - hpm - hmp))
        self.hidden = (
            tanh(W * x + W * y + BIAS),
            tanh(-W * x - W * y + BIAS),
            tanh(W * x - W * y + BIAS),
            tanh(-W * x + W * y + BIAS),
        )
        self.x = tanh(1.75 * n11)
        self.y = tanh(5.0 * I)
        return self.out

"""One CPG's motor pattern: post-processing, PSN, the two VRNs and the pre-motor neurons
(amosii.md §2–3). Every leg a CPG owns draws its pre-motor signals from here."""

from __future__ import annotations

import math

from .postprocessing import PostProcessing
from .psn import PhaseSwitchingNetwork
from .vrn import VelocityRegulatingNetwork

tanh = math.tanh


class MotorPattern:
    """From CPG outputs to the pre-motor signals (TC right, TC left, CTr, FTi).

    Pre-motor neurons (amosii.md §3), from the previous update's values like every unit:
    TC = tanh(−2.5·VRN_side), CTr = tanh(5·n11 − 0.5), FTi = tanh(5·n11·I1 − 0.5), I1 = 1.
    """

    def __init__(self, I1: float = 1.0):
        self.I1 = I1
        self.postprocessing = PostProcessing()
        self.psn = PhaseSwitchingNetwork()
        self.vrn_right = VelocityRegulatingNetwork()
        self.vrn_left = VelocityRegulatingNetwork()
        self.reset()

    def reset(self) -> None:
        self.postprocessing.reset()
        self.psn.reset()
        self.vrn_right.reset()
        self.vrn_left.reset()
        self.c = (0.0, 0.0)
        self.premotor = (0.0, 0.0, 0.0, 0.0)

    def step(self, o1: float, o2: float, period: int, k: int, I_right: float, I_left: float) -> tuple[float, float, float, float]:
        """Advance one update; returns (TC right, TC left, CTr, FTi)."""
        n11 = self.psn.n11
        self.premotor = (
            tanh(-2.5 * self.vrn_right.out),
            tanh(-2.5 * self.vrn_left.out),
            tanh(5.0 * n11 - 0.5),
            tanh(5.0 * n11 * self.I1 - 0.5),
        )
        self.vrn_right.step(n11, I_right)
        self.vrn_left.step(n11, I_left)
        self.c = self.postprocessing.step(o1, o2, period, k)
        self.psn.step(*self.c)  # the PSN itself uses the previous c
        return self.premotor

"""Per-leg delay lines: where the gaits come from (amosii.md §4)."""

from __future__ import annotations

import numpy as np

#: τ (ipsilateral) and τL (contralateral) delays in controller updates (amosii.md §4).
TAU = 18
TAU_L = 90


def leg_delays(tau: int = TAU, tau_l: int = TAU_L) -> np.ndarray:
    """Delays in LEGS order (RF RM RH LF LM LH): R0 2τ, R1 τ, R2 0, L0 2τ+τL, L1 τ+τL, L2 τL."""
    return np.array([2 * tau, tau, 0, 2 * tau + tau_l, tau + tau_l, tau_l], dtype=np.intp)


class LegDelayLines:
    """Each leg's own delay line of its pre-motor signals (TC, CTr, FTi).

    What enters a leg's line is the signal of the CPG that owns the leg; the delay belongs
    to the leg, so regrouping CPGs keeps every leg's history (amosii.md §4).
    """

    def __init__(self, delays: np.ndarray):
        self.delays = np.asarray(delays, dtype=np.intp)
        if self.delays.shape != (6,) or self.delays.min() < 0:
            raise ValueError("delays: six non-negative integers expected")
        # +2: the delayed value and the one before it (to see whether CTr is rising).
        self.length = int(self.delays.max()) + 2
        self._legs = np.arange(6)
        self.reset()

    def reset(self) -> None:
        self.history = np.zeros((self.length, 6, 3))
        self.t = 0
        self._filled = False

    def step(self, entry: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Push (6, 3) signals; return the delayed (6, 3) signals and the delayed CTr one update earlier.

        Before a leg's signal has arrived its line holds the first entry, so the leg stands
        still in that posture instead of reading zeros.
        """
        if not self._filled:
            self.history[:] = entry
            self._filled = True
        self.history[self.t % self.length] = entry
        idx = (self.t - self.delays) % self.length
        delayed = self.history[idx, self._legs]
        previous_ctr = self.history[(idx - 1) % self.length, self._legs, 1]
        self.t += 1
        return delayed, previous_ctr

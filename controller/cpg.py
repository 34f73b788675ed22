"""The two-neuron chaotic CPG with adaptive chaos control and the client's M-neuron.

amosii.md §1 (chaos control, its timing and sign) and §5 (eq. 5–6 of the paper: the
client CPG whose first neuron follows the master while its M-neuron is active).
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

MAX_PERIOD = 10
#: The five gaits: name of each period whose orbit the chaos control stabilises (amosii.md §1, §4).
GAIT_NAMES = {9: "slow_wave", 8: "fast_wave", 6: "transition", 5: "tetrapod", 4: "tripod"}
#: Tolerance on |o(t) - o(t-k)| for calling the output k-periodic.
PERIODIC_TOL = 1e-6
_HISTORY = 2 * MAX_PERIOD + 1


def validate_period(period: int | None) -> int | None:
    """An int in 1..10, or None for chaos (no control). Raises ValueError otherwise."""
    if period is None:
        return None
    if isinstance(period, bool) or not isinstance(period, (int, np.integer)):
        raise ValueError(f"period must be an integer 1..{MAX_PERIOD} or None, got {period!r}")
    if not 1 <= period <= MAX_PERIOD:
        raise ValueError(f"period must be in 1..{MAX_PERIOD} or None, got {period}")
    return int(period)


def sigmoid(a: float) -> float:
    """σ(a) = 1/(1 + e^−a)."""
    # Written to never overflow exp() for large |a|.
    if a >= 0.0:
        return 1.0 / (1.0 + math.exp(-a))
    e = math.exp(a)
    return e / (1.0 + e)


class ChaosCPG:
    """Chaotic two-neuron CPG; chaos control stabilises a period-P orbit (amosii.md §1).

        a1 = w11·o1 + w12·o2 + θ1 + I1,   a2 = w21·o1 + θ2 + I2,   o = σ(a)

    Every P+1 updates (a control step) the input I = W·(μ − 1)·Δ acts for that one update,
    with Δ = o(now) − o(at the last control step), and μ ← μ + λ·|Δ|²/P. ``period=None``
    switches the control off: the free network is chaotic.

    As a client (§5) :meth:`step` takes the master's first output: with the M-neuron
    active (α = 1) the control input is shunted and o1 = σ(a1) + α·(o1,master − σ(a1)).
    """

    w11, w12, w21 = -22.0, 5.9, -6.6
    θ1, θ2 = -3.4, 3.8
    λ = 0.05

    def __init__(self, period: int | None = 4):
        self._period = validate_period(period)
        # The period post-processing keeps using while the CPG runs free (chaos).
        self.postprocessing_period = self._period or 4
        self.reset()

    # -- state -----------------------------------------------------------------------
    def reset(self) -> None:
        """o = (0, 0), μ = 0, control buffer cleared (amosii.md §1)."""
        self.o1 = 0.0
        self.o2 = 0.0
        self.mu = 0.0
        # Slot 0 of the control buffer (the output of the last control step, or the
        # initial state) and how many outputs have followed it.
        self._ref1 = 0.0
        self._ref2 = 0.0
        self._since_control = 0
        self.updates_since_reset = 0
        self._history: deque[tuple[float, float]] = deque(maxlen=_HISTORY)

    @property
    def period(self) -> int | None:
        return self._period

    @period.setter
    def period(self, period: int | None) -> None:
        """Setting a period (even the same one) resets the CPG (amosii.md §1)."""
        self._period = validate_period(period)
        if self._period is not None:
            self.postprocessing_period = self._period
        self.reset()

    @property
    def o(self) -> np.ndarray:
        """The outputs (o1, o2), each in [0, 1]."""
        return np.array([self.o1, self.o2])

    # -- dynamics --------------------------------------------------------------------
    def step(self, master_o1: float | None = None) -> np.ndarray:
        """One update; returns (o1, o2). ``master_o1`` given = M-neuron active (α = 1)."""
        self.advance(master_o1)
        return self.o

    def advance(self, master_o1: float | None = None) -> None:
        """:meth:`step` without building the output array (the controller's hot path)."""
        I1 = I2 = 0.0
        control_step = False
        P = self._period
        if master_o1 is None and P is not None and self._since_control == P:
            d1 = self.o1 - self._ref1
            d2 = self.o2 - self._ref2
            g = self.mu - 1.0  # (μ − 1), not the +μ that eq. (2) prints (amosii.md §1)
            I1 = self.w11 * g * d1 + self.w12 * g * d2
            I2 = self.w21 * g * d1
            self.mu += self.λ * (d1 * d1 + d2 * d2) / P
            control_step = True
        s1 = sigmoid(self.w11 * self.o1 + self.w12 * self.o2 + self.θ1 + I1)
        s2 = sigmoid(self.w21 * self.o1 + self.θ2 + I2)
        if master_o1 is None:
            self.o1 = s1
        else:
            α = 1.0
            # (1 − α)·σ + α·m is exactly m for α = 1: the client copies the master bit for bit.
            self.o1 = (1.0 - α) * s1 + α * master_o1
        self.o2 = s2
        if control_step:
            self._ref1, self._ref2 = self.o1, self.o2
            self._since_control = 0
        else:
            self._since_control += 1
        self.updates_since_reset += 1
        self._history.append((self.o1, self.o2))

    # -- observation -----------------------------------------------------------------
    def minimal_period(self, tol: float = PERIODIC_TOL) -> int | None:
        """Smallest k ≤ 10 with |o(t) − o(t − k)| < tol over the last 10 updates, else None."""
        h = self._history
        if len(h) < _HISTORY:
            return None
        arr = np.asarray(h)
        window = MAX_PERIOD
        recent = arr[-window:]
        for k in range(1, MAX_PERIOD + 1):
            if np.max(np.abs(recent - arr[-window - k : len(arr) - k])) < tol:
                return k
        return None

    def periodic_with(self, period: int | None) -> bool:
        """True when the recent output is periodic with exactly this (minimal) period."""
        return period is not None and self.minimal_period() == period

    @property
    def converged(self) -> bool:
        """The orbit is periodic with the set period (to within PERIODIC_TOL)."""
        return self.periodic_with(self._period)

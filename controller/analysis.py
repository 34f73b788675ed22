"""Measurements on the controller's signals: the chaos of the free CPG and gait diagrams.
Pure functions used by the tests, the figures and the experiments."""

from __future__ import annotations

import math

import numpy as np

from .cpg import ChaosCPG, sigmoid
from .locomotion import LocomotionController


def largest_lyapunov_exponent(n_updates: int = 20000, transient: int = 1000, o0: tuple[float, float] = (0.1, 0.2)) -> float:
    """Largest Lyapunov exponent (per update) of the uncontrolled CPG (amosii.md §1).

    Benettin's method: a tangent vector carried by the map's Jacobian
    J = [[w11·σ'(a1), w12·σ'(a1)], [w21·σ'(a2), 0]] and renormalised each update.
    """
    cpg = ChaosCPG(period=None)
    cpg.o1, cpg.o2 = o0
    for _ in range(transient):
        cpg.advance()
    v = np.array([1.0, 0.0])
    total = 0.0
    for _ in range(n_updates):
        s1 = cpg.w11 * cpg.o1 + cpg.w12 * cpg.o2 + cpg.θ1
        s2 = cpg.w21 * cpg.o1 + cpg.θ2
        d1 = _dsigmoid(s1)
        d2 = _dsigmoid(s2)
        jac = np.array([[cpg.w11 * d1, cpg.w12 * d1], [cpg.w21 * d2, 0.0]])
        v = jac @ v
        norm = float(np.hypot(*v))
        total += math.log(norm)
        v /= norm
        cpg.advance()
    return total / n_updates


def _dsigmoid(a: float) -> float:
    s = sigmoid(a)
    return s * (1.0 - s)


def swing_diagram(controller: LocomotionController, n_updates: int) -> np.ndarray:
    """Step the controller; (n_updates, 6) bools, True where a leg is lifted (LEGS order)."""
    diagram = np.empty((n_updates, 6), dtype=bool)
    for t in range(n_updates):
        controller.step()
        diagram[t] = controller.swing
    return diagram

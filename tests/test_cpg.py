"""ChaosCPG (amosii.md §1) and post-processing (§2): periodic orbits, chaos, sawtooth."""

import numpy as np
import pytest

from controller import ChaosCPG
from controller.analysis import largest_lyapunov_exponent
from controller.postprocessing import PostProcessing

GAITS = (4, 5, 6, 8, 9)


def run(cpg: ChaosCPG, n: int) -> np.ndarray:
    return np.array([cpg.step() for _ in range(n)])


@pytest.mark.parametrize("period", GAITS)
def test_gait_periods_reach_an_exactly_periodic_orbit(period):
    cpg = ChaosCPG(period)
    o = run(cpg, 6000)
    tail = o[-600:]
    # Exactly P-periodic (to rounding) ...
    assert np.max(np.abs(tail[period:] - tail[:-period])) < 1e-12
    # ... and no shorter period: a real period-P orbit, not a fixed point.
    for k in range(1, period):
        assert np.max(np.abs(tail[k:] - tail[:-k])) > 1e-2
    assert cpg.converged
    assert cpg.minimal_period() == period
    # μ settles on a small constant.
    mu = cpg.mu
    run(cpg, 500)
    assert cpg.mu == pytest.approx(mu, abs=1e-12)
    assert 0.0 < mu < 0.1


@pytest.mark.parametrize("period", (3, 7, 10))
def test_periods_without_a_stable_orbit_do_not_claim_convergence(period):
    cpg = ChaosCPG(period)
    o = run(cpg, 6000)
    tail = o[-600:]
    assert np.max(np.abs(tail[period:] - tail[:-period])) > 1e-3
    assert not cpg.converged


def test_uncontrolled_cpg_is_chaotic():
    cpg = ChaosCPG(None)
    tail = run(cpg, 3000)[-500:]
    assert cpg.mu == 0.0 and not cpg.converged
    assert cpg.minimal_period() is None
    for k in range(1, 11):  # no period up to the largest a gait may have
        assert np.max(np.abs(tail[k:] - tail[:-k])) > 0.1
    exponent = largest_lyapunov_exponent()
    assert 0.2 < exponent < 0.45  # amosii.md §1: about +0.3 per update


def test_setting_a_period_resets_the_cpg():
    cpg = ChaosCPG(8)
    run(cpg, 300)
    assert cpg.converged and cpg.mu > 0
    cpg.period = 5
    assert (cpg.o1, cpg.o2, cpg.mu, cpg.updates_since_reset) == (0.0, 0.0, 0.0, 0)
    assert not cpg.converged


@pytest.mark.parametrize("bad", [0, 11, -1, 4.0, "4", True])
def test_invalid_periods_are_refused(bad):
    with pytest.raises(ValueError, match="period"):
        ChaosCPG(bad)
    cpg = ChaosCPG(4)
    with pytest.raises(ValueError, match="period"):
        cpg.period = bad
    assert cpg.period == 4


@pytest.mark.parametrize("period", GAITS)
def test_post_processing_gives_a_sawtooth_of_period_p_times_2p_plus_1(period):
    cpg = ChaosCPG(period)
    run(cpg, 6000)  # converged orbit
    pp = PostProcessing()
    n = 2 * period + 1
    T = period * n
    c0 = []
    for k in range(1, 20 * T + 1):
        cpg.advance()
        c0.append(pp.step(cpg.o1, cpg.o2, period, cpg.updates_since_reset)[0])
    c0 = np.array(c0[-6 * T:])
    assert np.array_equal(c0[T:], c0[:-T])
    for k in range(1, T):
        if T % k == 0:
            assert not np.allclose(c0[k:], c0[:-k])
    # One rising ramp of 2P+1 updates and one falling ramp of (P−1)(2P+1) updates.
    rising = np.diff(c0[: T + 1]) > 0
    assert rising.sum() == n
    assert c0.min() == pytest.approx(-1.0) and c0.max() == pytest.approx(1.0)

"""Gaits from the period alone (paper Fig. 4, amosii.md §4), read off the CTr commands:
a leg is in swing while its CTr command is above the stance value (lifted)."""

import numpy as np
import pytest

from controller import LEGS, LocomotionController
from controller.layout import CTR, standing_commands

STANCE_CTR = standing_commands()[CTR][0]
R0, R1, R2, L0, L1, L2 = range(6)


def lifted(period: int, n_cycles: int = 6, drive: str = "forward", warmup: int = 3000):
    """(updates, 6) swing diagram over whole cycles after convergence, plus the TC commands."""
    ctrl = LocomotionController(n_cpgs=1, period=period)
    ctrl.set_drive(drive)
    for _ in range(warmup):
        ctrl.step()
    T = period * (2 * period + 1)
    u = np.array([ctrl.step().copy() for _ in range(n_cycles * T)])
    return u[:, CTR] > STANCE_CTR + 1e-9, u


def swing_onsets(swing: np.ndarray) -> list[np.ndarray]:
    starts = swing[1:] & ~swing[:-1]
    return [np.nonzero(starts[:, leg])[0] + 1 for leg in range(6)]


@pytest.mark.parametrize("period", (4, 5, 6, 8, 9))
def test_swing_lasts_one_p_th_of_the_period(period):
    swing, _ = lifted(period)
    T = period * (2 * period + 1)
    # One swing of 2P+1 updates per cycle T = P(2P+1): a fraction of 1/P.
    assert np.all(swing.sum(axis=0) == swing.shape[0] // T * (2 * period + 1))
    for onsets in swing_onsets(swing):
        assert np.all(np.diff(onsets) == T)


def test_period_4_is_a_tripod():
    swing, _ = lifted(4)
    a = swing[:, [R0, R2, L1]]
    b = swing[:, [R1, L0, L2]]
    assert np.all(a == a[:, :1]) and np.all(b == b[:, :1])  # each tripod moves as one
    assert not np.any(a[:, 0] & b[:, 0])  # never both tripods up
    # Antiphase: tripod B lifts half a cycle after tripod A.
    onset_a, onset_b = swing_onsets(swing)[R0], swing_onsets(swing)[R1]
    assert set((onset_b - onset_a[0]) % 36) == {18}


def test_period_5_tetrapod_never_lifts_more_than_two_legs():
    swing, _ = lifted(5)
    assert swing.sum(axis=1).max() == 2
    assert swing.sum(axis=1).min() >= 0


def test_period_9_slow_wave_runs_hind_to_front_on_each_side():
    swing, _ = lifted(9)
    assert swing.sum(axis=1).max() <= 2
    onsets = swing_onsets(swing)
    T = 9 * 19
    for hind, middle, front in ((R2, R1, R0), (L2, L1, L0)):
        # Within one cycle the hind leg lifts first, then the middle, then the front.
        t_hind = onsets[hind][0]
        lag_middle = (onsets[middle] - t_hind) % T
        lag_front = (onsets[front] - t_hind) % T
        assert lag_middle[0] == 18 and lag_front[0] == 36
        # ... one after the other: the next leg lifts as the previous one lands.
        assert not np.any(swing[:, hind] & swing[:, front])


@pytest.mark.parametrize("period", (4, 8))
def test_the_leg_swings_forward_and_backward_walking_reverses_it(period):
    for drive, sign in (("forward", +1), ("backward", -1)):
        swing, u = lifted(period, drive=drive)
        tc_velocity = np.diff(u[:, :6], axis=0)
        during_swing = tc_velocity[swing[1:]]
        # TC grows (leg forward, controller convention) while lifted when walking forward.
        assert np.sign(np.median(during_swing)) == sign


def test_turning_reverses_one_side():
    for drive, reversed_side in (("left", "L"), ("right", "R")):
        swing, u = lifted(4, drive=drive)
        tc_velocity = np.diff(u[:, :6], axis=0)
        for leg, name in enumerate(LEGS):
            median = np.median(tc_velocity[swing[1:, leg], leg])
            assert np.sign(median) == (-1 if name[0] == reversed_side else 1), (drive, name)

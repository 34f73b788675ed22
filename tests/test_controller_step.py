"""``LocomotionController.step()`` returns each update's commands as its own array."""

from __future__ import annotations

import timeit

import numpy as np

from controller import LocomotionController


def test_a_list_of_steps_keeps_every_update():
    ctrl = LocomotionController(n_cpgs=3)
    rows = [ctrl.step() for _ in range(60)]
    assert len({r.tobytes() for r in rows}) > 30  # a tripod cycle is 36 updates
    assert np.array_equal(rows[-1], ctrl.motors)
    rows[-1][:] = 5.0  # the caller's array is the caller's
    assert np.all(np.abs(ctrl.motors) <= 1.0)


def test_the_copy_is_a_small_part_of_an_update():
    ctrl = LocomotionController(n_cpgs=1)
    step = min(timeit.repeat(ctrl.step, number=200, repeat=5)) / 200
    copy = min(timeit.repeat(ctrl.motors.copy, number=200, repeat=5)) / 200
    assert copy < 0.1 * step

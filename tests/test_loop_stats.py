"""The loop's self-measurement (server.session.LoopStats): the rate over the last updates,
whatever the rate (a fixed time window read 0 below its own length); a reset, longer than a
period, starts the schedule again instead of counting as an overrun."""

from __future__ import annotations

import time

import pytest

from server.backends.base import Observation
from server.session import LoopStats, RobotSession
from server.settings import Settings


@pytest.mark.parametrize("hz", [0.2, 0.5, 20.0, 800.0])
def test_the_rate_is_measured_over_the_last_updates(hz):
    stats = LoopStats(target_hz=hz)
    for i in range(3 * LoopStats.RATE_UPDATES):
        start = 1000.0 + i / hz
        stats.record(start, scheduled=start, period=1.0 / hz)
    summary = stats.summary()
    assert summary["rate_hz"] == pytest.approx(hz)
    assert summary["updates"] == 3 * LoopStats.RATE_UPDATES and summary["overruns"] == 0


def test_a_rate_change_shows_within_the_last_updates():
    stats = LoopStats(target_hz=None)
    t = 0.0
    for dt in [0.001] * 500 + [0.5] * LoopStats.RATE_UPDATES:
        t += dt
        stats.record(t, None, None)
    assert stats.summary()["rate_hz"] == pytest.approx(2.0)


class SlowResetRobot:
    """A robot whose reset takes four periods at 20 Hz and whose updates take no time."""

    name = "slow reset"
    control_dt_s = 0.05
    needs_stream = False

    def reset(self, seed=None):
        time.sleep(0.2)
        self.t = 0.0
        return Observation(t=self.t)

    def apply(self, commands):
        self.t += self.control_dt_s
        return Observation(t=self.t)

    def set_damage(self, leg, mode):
        pass

    def close(self):
        pass


def test_a_reset_starts_the_schedule_again_rather_than_overrunning_it(tmp_path):
    session = RobotSession(Settings(data_dir=tmp_path, viser_port=None), robot=SlowResetRobot())
    session.start_loop()
    try:
        session.submit(session.cmd_start()).result(5)
        for _ in range(3):
            time.sleep(0.3)
            session.submit(session.cmd_reset()).result(5)
        time.sleep(0.3)
        summary = session.loop_summary()
    finally:
        session.stop_loop()
    assert summary["updates"] > 15 and summary["overruns"] == 0, summary

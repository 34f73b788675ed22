"""The loop's self-measurement (server.session.LoopStats): the rate over the last updates,
whatever the rate (a fixed time window read 0 below its own length)."""

from __future__ import annotations

import pytest

from server.session import LoopStats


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

"""MBoardRobot over real pseudo-terminals: exact bytes, resync, safety, unplug/replug.

Two kinds of far end: a bare ``os.openpty()`` pair the test reads and writes itself (for exact
bytes and hand-made replies), and the board emulator on a pty or loopback TCP.
"""

from __future__ import annotations

import concurrent.futures
import logging
import os
import select
import threading
import time
import tty

import numpy as np
import pytest

from controller import LocomotionController
from controller.layout import CTR, LEGS, N_MOTORS, TC, commands_to_joint_angles, standing_commands
from server.backends.base import LegDamage
from server.backends.mboard import MBoardRobot, UnsupportedDamage
from server.backends.mboard_emulator import BoardEmulator, EmulatorLink
from server.backends.mboard_protocol import MOTOR_CHANNELS, commands_from_channels, motor_frame, sensor_reply

from live_mboard import EmulatorProcess
from live_server import wait_for as poll
from test_mboard_protocol import SPEC_AT_MINUS_ONE, SPEC_CHANNEL

STANDING = standing_commands()
#: A posture far from standing: TCs swung, CTrs part lifted.
WALKING = STANDING.copy()
WALKING[TC] += 0.3
WALKING[CTR] = 0.8
#: Largest angle one servo byte step is (rad), per motor: joint range / byte span.
_RANGE_RAD = commands_to_joint_angles(np.full(N_MOTORS, -1.0)) - commands_to_joint_angles(np.full(N_MOTORS, 1.0))
BYTE_STEP_RAD = np.abs(_RANGE_RAD) / np.array([abs(hi - lo) for _, lo, hi in MOTOR_CHANNELS.values()])


# --- a bare pty the test plays the board on ----------------------------------------------

@pytest.fixture
def bare_pty():
    master, slave = os.openpty()
    tty.setraw(slave)
    yield master, os.ttyname(slave)
    for fd in (master, slave):
        try:
            os.close(fd)
        except OSError:
            pass


def read_exact(fd: int, n: int, timeout_s: float = 2.0) -> bytes:
    out = b""
    deadline = time.monotonic() + timeout_s
    while len(out) < n:
        left = deadline - time.monotonic()
        if left <= 0 or not select.select([fd], [], [], left)[0]:
            break
        out += os.read(fd, n - len(out))
    return out


def quiet(fd: int, window_s: float) -> bytes:
    """Everything that arrives on ``fd`` within ``window_s``."""
    return read_exact(fd, 1 << 16, window_s)


def reply_with(raw_by_channel: dict[int, int], fill: int = 50) -> bytes:
    raw = np.full(32, fill)
    for channel, value in raw_by_channel.items():
        raw[channel - 1] = value
    return sensor_reply(raw)


@pytest.fixture
def pool():
    with concurrent.futures.ThreadPoolExecutor(1) as ex:
        yield ex


def test_apply_writes_the_exact_frame_and_request_then_parses_the_reply(bare_pty, pool):
    master, path = bare_pty
    robot = MBoardRobot(path, start_ramp_s=0.0, read_timeout_s=0.5)
    try:
        u = np.linspace(-1.2, 1.2, N_MOTORS)
        pending = pool.submit(robot.apply, u)
        wire = read_exact(master, 36)
        assert wire == motor_frame(u) + b"\x02\x00"
        # RF (R0, channel 13) and LH (L2, channel 10) on the ground; the rest off it.
        os.write(master, reply_with({13: 90, 10: 110, 9: 30, 11: 60, 12: 30, 14: 40, 29: 77}))
        obs = pending.result(2)
        assert obs.connected
        assert obs.contacts.tolist() == [True, False, False, False, False, True]
        assert obs.foot_sensors.tolist() == [1.0, 0.0, 0.0, 0.0, 0.0, 1.0]
        assert obs.sensors["current_raw"] == 77.0 and obs.sensors["current"] == pytest.approx(77 / 255)
        assert obs.pose is None and obs.joints_measured is False
        assert np.allclose(obs.joints, commands_to_joint_angles(np.clip(u, -1, 1))[:18])
        # All at -1, on the wire: every motor's min byte on its channel, 128 elsewhere (§8).
        pending = pool.submit(robot.apply, np.full(N_MOTORS, -1.0))
        wire = read_exact(master, 36)
        os.write(master, reply_with({}))
        assert pending.result(2).connected
        expected = [128] * 32
        for motor, channel in SPEC_CHANNEL.items():
            expected[channel - 1] = SPEC_AT_MINUS_ONE[motor]
        assert wire == bytes([0x01, *expected, 0x00, 0x02, 0x00])
    finally:
        robot.close()


def test_garbage_before_a_reply_is_resynchronised(bare_pty, pool):
    master, path = bare_pty
    robot = MBoardRobot(path, start_ramp_s=0.0, read_timeout_s=0.3)
    try:
        pending = pool.submit(robot.apply, STANDING)
        read_exact(master, 36)
        os.write(master, bytes([7, 7, 7]) + reply_with({13: 90})[:30])  # 33 bytes, last not sync
        assert read_exact(master, 2) == b"\x02\x00"  # asked again after flushing
        os.write(master, reply_with({13: 90}))
        obs = pending.result(2)
        assert obs.connected and obs.contacts[0]
        assert robot.counters["resyncs"] == 1 and robot.counters["faults"] == 0
    finally:
        robot.close()


def test_short_replies_then_silence_mean_disconnected_not_an_exception(bare_pty, pool):
    master, path = bare_pty
    robot = MBoardRobot(path, start_ramp_s=0.0, read_timeout_s=0.05, sync_attempts=3)
    try:
        pending = pool.submit(robot.apply, STANDING)
        read_exact(master, 36)
        os.write(master, b"\x11" * 10)
        obs = pending.result(2)
        assert not obs.connected and obs.contacts is None and obs.sensors == {}
        assert "no valid sensor reply in 3 requests" in robot.last_error
        # Disconnected and backing off: apply returns at once without touching the port.
        start = time.monotonic()
        assert not robot.apply(STANDING).connected
        assert time.monotonic() - start < 0.05  # less than one read timeout
    finally:
        robot.close()


def test_non_finite_commands_hold_the_last_valid_frame(bare_pty, pool, caplog):
    master, path = bare_pty
    robot = MBoardRobot(path, start_ramp_s=0.0, read_timeout_s=0.5)
    try:
        sent = []
        bad = WALKING.copy()
        bad[3] = np.nan
        with caplog.at_level(logging.WARNING, logger="server.backends.mboard"):
            for u in (WALKING, bad, np.full(N_MOTORS, np.inf)):
                pending = pool.submit(robot.apply, u)
                sent.append(read_exact(master, 36))
                os.write(master, reply_with({}))
                assert pending.result(2).connected
        assert sent[0] == sent[1] == sent[2] == motor_frame(WALKING) + b"\x02\x00"
        assert robot.counters["refused_commands"] == 2
        assert len([r for r in caplog.records if "non-finite" in r.message]) == 1
        with pytest.raises(ValueError, match="19"):
            robot.apply(np.zeros(3))
    finally:
        robot.close()


# --- against the emulator ----------------------------------------------------------------

@pytest.fixture
def emulator(tmp_path):
    board = BoardEmulator(seed=3)
    link = EmulatorLink(board, link_path=tmp_path / "amosii-tty")
    link.start()
    yield board, link
    link.close()


def make_robot(url: str, **kw) -> MBoardRobot:
    options = dict(start_ramp_s=0.0, read_timeout_s=0.05, watchdog_timeout_s=5.0, retry_backoff_s=(0.05, 0.2))
    options.update(kw)
    return MBoardRobot(url, **options)


def wait_for(predicate, timeout_s: float, step=None, every_s: float = 0.02):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if step is not None:
            step()
        if predicate():
            return True
        time.sleep(every_s)
    return False


def test_start_ramps_from_standing_to_the_walking_posture(emulator):
    board, link = emulator
    ramp_s = 0.5
    robot = make_robot(link.url, start_ramp_s=ramp_s)
    try:
        assert robot.reset().connected
        assert board.frames == 0  # a reset sends no posture; the first frames ramp from standing
        seen, before, after = [], [], []
        while not after or after[-1] - before[0] < ramp_s + 0.3:
            before.append(time.monotonic())
            robot.apply(WALKING)
            after.append(time.monotonic())
            seen.append(board.commands.copy())
            time.sleep(0.02)
        # The ramp started inside the first apply; each frame's blend factor lies between
        # what the clock allows before and after its apply, whatever the machine's load.
        before, after = np.array(before), np.array(after)
        alpha_lo = np.clip((before - after[0]) / ramp_s, 0, 1)
        alpha_hi = np.clip((after - before[0]) / ramp_s, 0, 1)
        full = np.abs(STANDING - WALKING).max()
        distance = np.array([np.abs(c - WALKING).max() for c in seen])
        quantum = 0.01  # one servo byte
        assert np.all(distance <= full * (1 - alpha_lo) + quantum)
        assert np.all(distance >= full * (1 - alpha_hi) - quantum)
        assert distance[0] > 0.9 * full  # the first frame is (nearly) the standing posture
        assert np.any((distance > 0.2 * full) & (distance < 0.8 * full))  # passed through the middle
        assert distance[-1] < quantum  # there after the ramp
    finally:
        robot.close()


def ramp_distances(board, until, timeout_s: float = 5.0) -> list[float]:
    """Distance of the board's posture from standing, sampled until ``until()``."""
    seen, deadline = [], time.monotonic() + timeout_s
    while not until() and time.monotonic() < deadline:
        seen.append(float(np.abs(board.commands - STANDING).max()))
        time.sleep(0.005)
    return seen


def test_watchdog_ramps_to_standing_and_stops_streaming(emulator):
    board, link = emulator
    robot = make_robot(link.url, watchdog_timeout_s=0.3, start_ramp_s=0.4)
    try:
        robot.reset()
        for _ in range(40):
            robot.apply(WALKING)
            time.sleep(0.015)
        assert np.allclose(board.commands, WALKING, atol=0.01)
        frames = board.frames
        full = np.abs(WALKING - STANDING).max()
        seen = ramp_distances(board, lambda: np.allclose(board.commands, STANDING, atol=0.01))
        assert np.allclose(board.commands, STANDING, atol=0.01)
        # A ramp at the start ramp's rate (a frame per control period), not a jump.
        assert any(0.2 * full < d < 0.8 * full for d in seen)
        assert board.frames >= frames + 4
        assert robot.counters["watchdog_stops"] == 1
        assert wait_for(lambda: not robot.link_status()["streaming"] and not robot._standing_down, 2.0)
        frames = board.frames
        time.sleep(0.3)
        assert board.frames == frames  # then silence (sensor polls only)
        # Updates again: streaming resumes, ramping from standing instead of jumping.
        robot.apply(WALKING)
        assert np.abs(board.commands - STANDING).max() < 0.1
    finally:
        robot.close()


def test_reset_and_close_ramp_instead_of_jumping(emulator):
    board, link = emulator
    robot = make_robot(link.url, start_ramp_s=0.3)
    robot.reset()
    for _ in range(40):
        robot.apply(WALKING)
        time.sleep(0.01)
    assert np.allclose(board.commands, WALKING, atol=0.01)
    robot.reset()
    assert np.allclose(board.commands, WALKING, atol=0.01)  # a reset alone moves nothing
    full = np.abs(WALKING - STANDING).max()
    closing = threading.Thread(target=robot.close)
    closing.start()
    seen = ramp_distances(board, lambda: not closing.is_alive())
    closing.join()
    assert any(0.2 * full < d < 0.8 * full for d in seen)
    assert np.allclose(board.commands, STANDING, atol=0.01)


def test_close_sends_the_standing_posture(emulator):
    board, link = emulator
    robot = make_robot(link.url)
    robot.reset()
    robot.apply(WALKING)
    assert np.allclose(board.commands, WALKING, atol=0.01)
    frames = board.frames
    robot.close()
    time.sleep(0.1)
    assert board.frames == frames + 1
    assert np.allclose(board.commands, STANDING, atol=0.01)
    robot.close()  # idempotent
    with pytest.raises(RuntimeError, match="closed"):
        robot.apply(WALKING)


def test_held_commands_hold_the_posture(emulator):
    """E-stop: the session keeps sending its held commands; the board gets the same frame."""
    board, link = emulator
    robot = make_robot(link.url, start_ramp_s=0.1)
    ctrl = LocomotionController(n_cpgs=1)
    try:
        robot.reset()
        for _ in range(30):
            robot.apply(ctrl.step())
            time.sleep(0.01)
        held = ctrl.motors.copy()
        channels = []
        for _ in range(10):
            robot.apply(held)
            channels.append(board.channels.copy())
        assert all(np.array_equal(c, channels[0]) for c in channels)
        assert np.allclose(board.commands, held, atol=0.01)
    finally:
        robot.close()


def test_emulator_follows_the_controller_through_a_gait_cycle(emulator):
    board, link = emulator
    robot = make_robot(link.url)
    ctrl = LocomotionController(n_cpgs=1, period=4)
    try:
        for _ in range(400):  # let the chaos control settle on the period-4 orbit
            ctrl.step()
        robot.reset()
        angles, lifted_seen, ground_seen = [], np.zeros(6, bool), np.zeros(6, bool)
        for _ in range(2 * 36):  # two tripod cycles (T = 36 updates)
            u = ctrl.step().copy()
            obs = robot.apply(u)
            assert obs.connected
            error = np.abs(board.joint_angles - commands_to_joint_angles(u))
            assert np.all(error <= BYTE_STEP_RAD + 1e-9)
            angles.append(board.joint_angles.copy())
            # Feet: stance legs are on the ground, clearly lifted legs are not; the driver
            # reads the same back through the foot sensors.
            lift = u[CTR] - STANDING[CTR]
            assert np.all(board.feet_on_ground[~ctrl.swing])
            assert not np.any(board.feet_on_ground[ctrl.swing & (lift > 0.05)])
            assert obs.contacts.tolist() == board.feet_on_ground.tolist()
            lifted_seen |= ~obs.contacts
            ground_seen |= obs.contacts
        sweep = np.ptp(np.array(angles)[:, :18], axis=0)
        assert np.all(sweep > np.radians(3))  # every leg joint moved through the cycle
        assert lifted_seen.all() and ground_seen.all()
    finally:
        robot.close()


def test_damage_by_commands(emulator):
    board, link = emulator
    robot = make_robot(link.url)
    try:
        robot.reset()
        rf, lm = LEGS.index("RF"), LEGS.index("LM")
        robot.set_damage("RF", LegDamage.CTR_LOCKED)
        robot.set_damage("LM", "lifted")
        u = np.full(N_MOTORS, 0.95)
        obs = robot.apply(u)
        ctr = board.commands[CTR]
        assert ctr[rf] == pytest.approx(STANDING[CTR][rf], abs=0.01)
        assert ctr[lm] == pytest.approx(1.0, abs=0.01)
        assert board.commands[TC][lm] == pytest.approx(STANDING[TC][lm], abs=0.01)
        assert board.commands[TC][rf] == pytest.approx(0.95, abs=0.01)  # TC still driven
        assert obs.contacts[rf] and not obs.contacts[lm]
        with pytest.raises(UnsupportedDamage, match="unpowered"):
            robot.set_damage("RH", LegDamage.UNPOWERED)
        with pytest.raises(ValueError, match="leg"):
            robot.set_damage("XX", None)
        robot.set_damage("RF", None)
        robot.apply(u)
        assert board.commands[CTR][rf] == pytest.approx(0.95, abs=0.01)
    finally:
        robot.close()


def test_unplug_and_replug_recover_without_restart(emulator):
    board, link = emulator
    robot = make_robot(link.url, start_ramp_s=0.3)
    ctrl = LocomotionController(n_cpgs=3)
    try:
        robot.reset()
        for _ in range(20):
            assert robot.apply(ctrl.step()).connected
        link.unplug()
        before = board.frames
        durations, states = [], []
        for _ in range(20):
            start = time.monotonic()
            states.append(robot.apply(ctrl.step()).connected)
            durations.append(time.monotonic() - start)
            time.sleep(0.02)
        assert not any(states)
        # A vanished port fails fast (no read timeouts): the loop keeps its rate.
        assert np.median(durations) < 0.01 and max(durations) < 0.2
        assert "could not open port" in robot.last_error or "No such file" in robot.last_error
        posture = robot._board_posture.copy()
        link.replug()
        assert wait_for(lambda: robot.apply(ctrl.step()).connected, 2.0)
        assert board.frames > before
        # Streaming restarted with a ramp from the posture the board was left in.
        assert np.abs(board.commands - posture).max() < 0.2
        assert robot.counters["reconnects"] >= 2
    finally:
        robot.close()


@pytest.mark.parametrize("mode", ["silent", "garbage"])
def test_a_silent_or_garbling_board_disconnects_then_recovers(emulator, mode):
    board, link = emulator
    robot = make_robot(link.url)
    try:
        assert robot.reset().connected
        board.set_mode(mode)
        start = time.monotonic()
        assert not robot.apply(WALKING).connected
        assert time.monotonic() - start < 3 * 0.05 + 0.1  # bounded by the read timeouts
        board.set_mode("normal")
        assert wait_for(lambda: robot.apply(WALKING).connected, 2.0)
        assert robot.apply(WALKING).contacts is not None
    finally:
        robot.close()


def test_an_absent_port_at_start_is_a_fault_not_a_crash(tmp_path):
    robot = make_robot(str(tmp_path / "ttyUSB9"))
    try:
        obs = robot.reset()
        assert not obs.connected and obs.contacts is None
        assert not robot.apply(WALKING).connected
    finally:
        robot.close()
    with pytest.raises(ValueError, match="protocol"):
        MBoardRobot("nosuch://x")
    with pytest.raises(ValueError, match="watchdog_timeout_s"):
        MBoardRobot(str(tmp_path / "x"), watchdog_timeout_s=0)


def test_socket_url_and_tcp_link_drop():
    board = BoardEmulator()
    link = EmulatorLink(board, tcp_port=0)
    url = link.start()
    robot = make_robot(url)
    try:
        assert url.startswith("socket://127.0.0.1:")
        assert robot.reset().connected
        robot.apply(WALKING)
        assert np.allclose(board.commands, WALKING, atol=0.01)
        link.unplug()
        assert wait_for(lambda: not robot.apply(WALKING).connected, 1.0)
        link.replug()
        assert wait_for(lambda: robot.apply(WALKING).connected, 2.0)
    finally:
        robot.close()
        link.close()


def test_idle_link_is_polled_so_connected_follows_the_cable(emulator):
    """Paused (no apply): the board keeps its posture, but unplug/replug still show."""
    board, link = emulator
    robot = make_robot(link.url, watchdog_timeout_s=0.1)
    try:
        assert robot.reset().connected
        frames = board.frames
        assert wait_for(lambda: board.requests >= 3, 1.0)  # sensor polls only
        assert board.frames == frames
        link.unplug()
        assert wait_for(lambda: not robot.connected, 1.0)
        link.replug()
        assert wait_for(lambda: robot.connected, 2.0)
        assert board.frames == frames  # no motor frame sent while idle
    finally:
        robot.close()


# --- end to end: emulator process + real server process ----------------------------------

def test_server_on_the_emulator_survives_unplug_and_estops_and_stands_on_shutdown(server_on_emulator):
    server, emulator = server_on_emulator.server, server_on_emulator.emulator
    with server.client() as api:
        def health() -> dict:
            return api.get("/api/health").json()

        assert {k: health()[k] for k in ("status", "backend", "connected")} == {"status": "ok", "backend": "mboard", "connected": True}
        assert api.post("/api/start").status_code == 200
        first = emulator.state()
        time.sleep(1.5)
        walking = emulator.state()
        assert walking["frames"] > first["frames"] + 10
        assert walking["channels"] != first["channels"]

        emulator.pull_cable()
        assert wait_for(lambda: not health()["connected"], 3.0)
        assert health()["status"] == "degraded"
        assert api.get("/api/state").json()["connected"] is False
        time.sleep(1.0)
        assert server.process.poll() is None and not health()["connected"]

        # The lost link latched a pause: plugged back in, the robot holds its posture ...
        lost = api.get("/api/state").json()
        assert (lost["running"], lost["link_lost"]) == (False, True)
        emulator = server_on_emulator.replug()  # plugged back in
        assert wait_for(lambda: health()["connected"], 5.0)
        back = poll(lambda: api.get("/api/state").json(), lambda s: s["connected"], 5.0)
        assert (back["running"], back["link_lost"]) == (False, True)  # the reconnect shows
        time.sleep(1.3)  # the ramp (1 s) back to the held posture
        resumed = emulator.state()
        time.sleep(1.0)
        later = emulator.state()
        assert later["frames"] > resumed["frames"] + 5 and later["channels"] == resumed["channels"]
        # ... until someone starts it again.
        assert api.post("/api/start").status_code == 200
        walking = api.get("/api/state").json()
        assert (walking["running"], walking["link_lost"]) == (True, False)
        time.sleep(1.0)
        assert emulator.state()["channels"] != later["channels"]

        refused = api.put("/api/legs/RH/damage", json={"mode": "unpowered"})
        assert refused.status_code == 409 and "unpowered" in refused.text

        assert api.post("/api/estop").status_code == 200
        time.sleep(0.3)
        held = emulator.state()
        time.sleep(0.5)
        still = emulator.state()
        assert still["frames"] > held["frames"]  # still streaming ...
        assert still["channels"] == held["channels"]  # ... the same posture
    assert server.stop() == 0
    stood = emulator.state()
    assert np.allclose(commands_from_channels(bytes(stood["channels"])), STANDING, atol=0.01)


def test_emulator_cli_over_tcp_obeys_its_stdin_commands():
    emulator = EmulatorProcess("--tcp", "0")
    robot = make_robot(emulator.device)
    try:
        assert emulator.device.startswith("socket://127.0.0.1:")
        assert robot.reset().connected
        emulator.command("silent", "mode silent")
        assert wait_for(lambda: not robot.apply(WALKING).connected, 1.0)
        emulator.command("normal", "mode normal")
        assert wait_for(lambda: robot.apply(WALKING).connected, 2.0)
        emulator.command("unplug 0.5", "unplugged")
        assert wait_for(lambda: not robot.apply(WALKING).connected, 1.0)
        assert wait_for(lambda: robot.apply(WALKING).connected, 3.0)  # plugged back by itself
        assert emulator.command("glitch 5", "glitch")
        assert robot.apply(WALKING).connected and robot.counters["resyncs"] >= 1
        assert "unknown command" in emulator.command("wiggle", "error")
        assert "glitch" in emulator.command("glitch x", "error")
        assert emulator.state()["frames"] > 0
    finally:
        robot.close()
        emulator.quit()


def test_the_dashboard_says_the_link_was_lost_until_someone_starts_again(server_on_emulator, browser):
    """Unplugged, the header says the robot does not respond; plugged back, that the lost
    link paused it until Start; started, neither (docs/real-robot.md, link loss)."""
    server, emulator = server_on_emulator.server, server_on_emulator.emulator
    page = browser.new_page()
    label = page.locator("#connection .label")
    try:
        with server.client() as api:
            page.goto(server.url)
            page.wait_for_function("document.querySelector('#connection .label').textContent.startsWith('live · mboard')")
            assert api.post("/api/start").status_code == 200
            emulator.pull_cable()
            page.wait_for_function("document.querySelector('#connection .label').textContent.includes('robot not responding')",
                                   timeout=10_000)
            server_on_emulator.replug()  # plugged back in
            page.wait_for_function("document.querySelector('#connection .label').textContent.includes('link was lost')",
                                   timeout=10_000)
            assert page.locator("#connection").get_attribute("data-robot") == "latched"
            assert api.post("/api/start").status_code == 200
            page.wait_for_function("!document.querySelector('#connection .label').textContent.includes('link')",
                                   timeout=10_000)
            assert label.text_content() == "live · mboard"
    finally:
        page.close()

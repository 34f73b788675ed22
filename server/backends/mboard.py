"""The real AMOSII over its MBoard: a :class:`~server.backends.base.Robot` on pyserial.

amosii.md §8 for the wire protocol (see ``mboard_protocol``). Any pyserial URL works as the
device: a path (``/dev/ttyUSB0``, a pty), ``socket://host:port``, ``loop://``.

Each :meth:`MBoardRobot.apply` writes one motor frame plus a sensor request and reads the
33-byte reply, resynchronising (flush, ask again) when it is out of step. The board reports no
joint angles: observations carry the commanded angles with ``joints_measured=False``, the foot
sensors as contacts, ``pose=None``, and every other sensor raw and scaled in ``sensors``.

Safety: every posture change is a ramp, blended linearly over ``start_ramp_s`` from the
posture the board last received: when streaming (re)starts (after :meth:`reset`, a
reconnect, the watchdog), and when the driver stands the robot on its own: the watchdog,
when ``apply`` has not been called for ``watchdog_timeout_s``, ramps to the standing posture
and stops streaming; :meth:`close` ramps to it before releasing the port. :meth:`reset`
sends no posture: the next ``apply`` ramps from where the board is.

Faults (port vanished, read timeout, garbage or short replies) never raise out of ``apply``:
the observation says ``connected=False`` and the port is reopened with exponential backoff.
While nobody streams (before the first ``apply``, paused, after the watchdog) the watchdog
thread polls the sensors alone, so :attr:`MBoardRobot.connected` stays true to the link.
"""

from __future__ import annotations

import logging
import termios
import threading
import time

import numpy as np
import serial

from controller.layout import CTR, FTI, LEGS, N_MOTORS, TC, commands_to_joint_angles, standing_commands
from server.backends.base import LegDamage, Observation
from server.backends.mboard_protocol import (
    BAUD_RATE,
    SENSOR_REPLY_LEN,
    SENSOR_REQUEST,
    ReplyOutOfStep,
    SensorReading,
    motor_frame,
    parse_sensor_reply,
)

log = logging.getLogger(__name__)

#: What a vanished or broken port raises (termios.error: flushing a pty whose master is gone).
LINK_ERRORS = (serial.SerialException, OSError, termios.error)
#: CTr command of a leg held up ("lifted"): the top of the CTr walking range (75°, amosii.md §6).
CTR_LIFTED_COMMAND = 1.0


class UnsupportedDamage(ValueError):
    """A damage mode the board cannot produce by commands (the server answers 409)."""


class LinkFault(Exception):
    """The board did not answer properly; the link is treated as down."""


class MBoardRobot:
    """AMOSII on an MBoard (amosii.md §8) behind the ``Robot`` protocol."""

    name = "mboard"
    #: The watchdog stands the robot without ``apply``: a pause must keep streaming.
    needs_stream = True

    def __init__(
        self,
        device: str,
        *,
        control_dt_s: float = 0.05,
        read_timeout_s: float = 0.1,
        sync_attempts: int = 3,
        start_ramp_s: float = 1.0,
        watchdog_timeout_s: float = 0.5,
        retry_backoff_s: tuple[float, float] = (0.1, 2.0),
    ):
        if not device:
            raise ValueError("device: a serial port path or pyserial URL is required")
        for field_name, value in (("control_dt_s", control_dt_s), ("read_timeout_s", read_timeout_s),
                                  ("watchdog_timeout_s", watchdog_timeout_s)):
            if not value > 0:
                raise ValueError(f"{field_name}: must be > 0, got {value}")
        if start_ramp_s < 0:
            raise ValueError(f"start_ramp_s: must be >= 0, got {start_ramp_s}")
        if sync_attempts < 1:
            raise ValueError(f"sync_attempts: must be >= 1, got {sync_attempts}")
        if not 0 < retry_backoff_s[0] <= retry_backoff_s[1]:
            raise ValueError(f"retry_backoff_s: need 0 < min <= max, got {retry_backoff_s}")
        self.device = device
        self.control_dt_s = control_dt_s
        self.sync_attempts = sync_attempts
        self.start_ramp_s = start_ramp_s
        self.watchdog_timeout_s = watchdog_timeout_s
        self.retry_backoff_s = retry_backoff_s
        # do_not_open: a bad URL scheme raises ValueError here; an absent port is a fault
        # handled like any other (the server starts and reports connected: false).
        self._port = serial.serial_for_url(
            device, do_not_open=True, baudrate=BAUD_RATE, bytesize=serial.EIGHTBITS,
            parity=serial.PARITY_NONE, stopbits=serial.STOPBITS_ONE,
            timeout=read_timeout_s, write_timeout=read_timeout_s)
        self._lock = threading.Lock()
        self._standing = standing_commands()
        self._board_posture = self._standing.copy()
        """Commands in the last motor frame the board received: where its servos are headed."""
        self._last_valid = self._standing.copy()
        self._damage: dict[str, LegDamage | None] = {leg: None for leg in LEGS}
        self._connected = False
        self._streaming = False
        self._ramp_from = self._standing.copy()
        self._ramp_start = 0.0
        self._standing_down = False
        """The watchdog is ramping the robot to its standing posture."""
        self._last_apply = time.monotonic()
        self._last_exchange = time.monotonic()
        self._refusing = False
        self._backoff_s = retry_backoff_s[0]
        self._next_retry = 0.0
        self._t0 = time.monotonic()
        self._closed = threading.Event()
        self.last_error: str | None = None
        self.counters = {"frames": 0, "replies": 0, "resyncs": 0, "faults": 0, "reconnects": 0,
                         "refused_commands": 0, "watchdog_stops": 0}
        with self._lock:
            self._open_port(force=True)
        self._watchdog = threading.Thread(target=self._watch, name="mboard-watchdog", daemon=True)
        self._watchdog.start()

    # --- Robot protocol ------------------------------------------------------------------

    def reset(self, seed: int | None = None) -> Observation:
        """Restart the clock and read the sensors; no posture is sent (no jump): the next
        ``apply`` ramps from where the board is to what it is given.

        The seed is ignored: a real robot is not reproducible."""
        with self._lock:
            self._check_open()
            self._t0 = time.monotonic()
            self._streaming = False
            self._standing_down = False
            reading = None
            if self._open_port(force=True):
                reading = self._exchange(None)
            return self._observation(reading)

    def apply(self, commands: np.ndarray) -> Observation:
        """Send one update's commands and read the sensors.

        A non-finite vector is refused: the last valid commands are sent again and a warning
        logged. The posture sent is the commands with the damage overrides, blended in from
        the board's last posture while a start ramp runs."""
        target = self._accept(commands)
        with self._lock:
            self._check_open()
            now = time.monotonic()
            reading = None
            if self._open_port(force=False):
                if not self._streaming:
                    self._streaming = True
                    self._standing_down = False
                    self._start_ramp(now)
                reading = self._exchange(self._ramped(self._with_damage(target), now))
            self._last_apply = time.monotonic()
            return self._observation(reading)

    def set_damage(self, leg: str, mode: LegDamage | None) -> None:
        """Damage by commands: ``ctr_locked`` holds the leg's CTr at stance, ``lifted`` holds
        the whole leg up (TC and FTi at standing, CTr at the top of its range). ``unpowered``
        cannot be done: the MBoard has no way to make a servo limp."""
        if leg not in LEGS:
            raise ValueError(f"leg: unknown leg {leg!r}; legs are {', '.join(LEGS)}")
        mode = None if mode is None else LegDamage(mode)
        if mode is LegDamage.UNPOWERED:
            raise UnsupportedDamage("damage: 'unpowered' is not possible on the MBoard (its servos cannot be made limp)")
        with self._lock:
            self._damage[leg] = mode

    def close(self) -> None:
        """Ramp to the standing posture, stop the watchdog, release the port (idempotent)."""
        if self._closed.is_set():
            return
        self._closed.set()
        self._watchdog.join()
        with self._lock:
            if self._port.is_open:
                log.info("MBoard: standing up before the port is released")
                self._start_ramp(time.monotonic())
                while self._port.is_open and self._stand_step(time.monotonic()):
                    time.sleep(self.control_dt_s)
            self._close_port()

    # --- status --------------------------------------------------------------------------

    @property
    def connected(self) -> bool:
        """The board answered the last exchange (kept current while idle too)."""
        return self._connected

    def link_status(self) -> dict:
        """Link health for /api/health: connected, device, streaming, counters, last error."""
        return {"connected": self._connected, "device": self.device, "streaming": self._streaming,
                "last_error": self.last_error, **self.counters}

    # --- internals -----------------------------------------------------------------------

    def _check_open(self) -> None:
        if self._closed.is_set():
            raise RuntimeError("MBoardRobot is closed")

    def _accept(self, commands: np.ndarray) -> np.ndarray:
        u = np.asarray(commands, dtype=float)
        if u.shape != (N_MOTORS,):
            raise ValueError(f"commands: expected {N_MOTORS} values, got shape {u.shape}")
        if np.all(np.isfinite(u)):
            self._refusing = False
            self._last_valid = u.copy()
            return self._last_valid
        self.counters["refused_commands"] += 1
        if not self._refusing:  # one warning per run of bad vectors, not one per update
            log.warning("refused a non-finite command vector; holding the last valid frame")
        self._refusing = True
        return self._last_valid

    def _with_damage(self, commands: np.ndarray) -> np.ndarray:
        out = commands.copy()
        for i, leg in enumerate(LEGS):
            mode = self._damage[leg]
            if mode is LegDamage.CTR_LOCKED:
                out[CTR][i] = self._standing[CTR][i]
            elif mode is LegDamage.LIFTED:
                out[TC][i] = self._standing[TC][i]
                out[CTR][i] = CTR_LIFTED_COMMAND
                out[FTI][i] = self._standing[FTI][i]
        return out

    def _start_ramp(self, now: float) -> None:
        self._ramp_from = self._board_posture.copy()
        self._ramp_start = now

    def _stand_step(self, now: float) -> bool:
        """One frame of the ramp to standing; True while it has further to go."""
        self._exchange(self._ramped(self._standing, now))
        return now - self._ramp_start < self.start_ramp_s

    def _ramped(self, target: np.ndarray, now: float) -> np.ndarray:
        if self.start_ramp_s == 0:
            return target
        alpha = min(1.0, (now - self._ramp_start) / self.start_ramp_s)
        return self._ramp_from + alpha * (target - self._ramp_from)

    def _exchange(self, commands: np.ndarray | None) -> SensorReading | None:
        """Write the motor frame of ``commands`` (None: no frame, the board keeps its
        posture) and a sensor request, read the reply; None after a fault."""
        self._last_exchange = time.monotonic()
        try:
            if commands is None:
                self._port.write(SENSOR_REQUEST)
            else:
                self._port.write(motor_frame(commands) + SENSOR_REQUEST)
                self._board_posture = np.asarray(commands, dtype=float).copy()
                self.counters["frames"] += 1
            reading = self._read_reply()
        except (LinkFault, *LINK_ERRORS) as e:
            self._fault(e)
            return None
        self.counters["replies"] += 1
        if not self._connected:
            log.info("MBoard on %s answering", self.device)
        self._connected = True
        self._backoff_s = self.retry_backoff_s[0]
        return reading

    def _read_reply(self) -> SensorReading:
        error: ReplyOutOfStep | None = None
        for attempt in range(self.sync_attempts):
            if attempt:
                # Out of step: let the rest of a stray reply arrive (33 bytes take 5.7 ms at
                # 57600 baud), drop it, ask again (amosii.md §8).
                self.counters["resyncs"] += 1
                time.sleep(0.01)
                self._port.reset_input_buffer()
                self._port.write(SENSOR_REQUEST)
            try:
                return parse_sensor_reply(self._port.read(SENSOR_REPLY_LEN))
            except ReplyOutOfStep as e:
                error = e
        raise LinkFault(f"no valid sensor reply in {self.sync_attempts} requests ({error})")

    def _fault(self, error: Exception) -> None:
        self.last_error = f"{type(error).__name__}: {error}"
        self.counters["faults"] += 1
        if self._connected:
            log.warning("MBoard link on %s lost (%s); retrying with backoff", self.device, self.last_error)
        self._connected = False
        self._streaming = False
        self._close_port()
        self._next_retry = time.monotonic() + self._backoff_s
        self._backoff_s = min(2.0 * self._backoff_s, self.retry_backoff_s[1])

    def _open_port(self, force: bool) -> bool:
        """True when the port is open, opening it if it is not and a retry is due (or forced)."""
        if self._port.is_open:
            return True
        if not force and time.monotonic() < self._next_retry:
            return False
        try:
            self._port.open()
            self._port.reset_input_buffer()
        except LINK_ERRORS as e:
            self._fault(e)
            return False
        self.counters["reconnects"] += 1
        return True

    def _close_port(self) -> None:
        try:
            self._port.close()
        except LINK_ERRORS:
            pass  # the port is gone already; nothing left to release

    def _watch(self) -> None:
        # While it stands the robot up it sends a frame per control period, else it looks
        # five times per watchdog timeout.
        while not self._closed.wait(self.control_dt_s if self._standing_down else self.watchdog_timeout_s / 5):
            with self._lock:
                now = time.monotonic()
                if self._streaming and now - self._last_apply > self.watchdog_timeout_s:
                    self.counters["watchdog_stops"] += 1
                    log.warning("MBoard: no update for %.2f s; standing up and stopping the stream",
                                self.watchdog_timeout_s)
                    self._streaming = False
                    self._standing_down = True
                    self._start_ramp(now)
                if self._standing_down:
                    if self._open_port(force=False):
                        self._standing_down = self._stand_step(now)
                elif not self._streaming and now - self._last_exchange > self.watchdog_timeout_s:
                    # Not streaming (paused, stopped): poll the sensors only, so that
                    # ``connected`` stays true to the link and a replugged board is found.
                    if self._open_port(force=False):
                        self._exchange(None)

    def _observation(self, reading: SensorReading | None) -> Observation:
        return Observation(
            t=time.monotonic() - self._t0,
            connected=self._connected,
            joints=commands_to_joint_angles(self._board_posture)[:18],
            joints_measured=False,
            contacts=None if reading is None else reading.contacts,
            foot_sensors=None if reading is None else reading.foot,
            pose=None,
            sensors={} if reading is None else reading.named(),
        )

"""The robot session in a process of its own, and the web side's handle on it (design.md:
"if the GIL makes that impossible in one process, the loop gets a process of its own").

Measured with the robot walking at ``--speed max`` (benchmarks/bench_control_path.py): in
one interpreter the unpaced loop and the web side took the GIL from each other and the
e-stop waited for seconds. Here the :class:`~server.session.RobotSession` runs in the robot
process and nothing of the web side shares its interpreter.

- The web side sends commands as data (:class:`RemoteCommand`: the name of a ``cmd_*``
  factory of RobotSession and its arguments) down a pipe; a thread of the robot process
  submits them to the session, which applies them between two updates.
- Every update's :class:`~server.session.Snapshot` comes back up the pipe, in batches, with
  the commands' outcomes after the update that includes them (whoever is acknowledged reads
  a state that shows the change), the loop's self-measurement as of the batch's last update
  and, with every outcome and every :data:`STATUS_EVERY_S`, the link's health and the path
  since reset.
- The robot process ends with its pipe: if the server dies, the session stops as on a
  shutdown (the real robot stands, docs/real-robot.md).
"""

from __future__ import annotations

import collections
import concurrent.futures
import itertools
import logging
import multiprocessing
import os
import queue
import signal
import sys
import threading
import time
from dataclasses import dataclass
from multiprocessing.connection import Connection
from typing import Any, Callable

from server.schemas import SimConfig
from server.session import PACED_NICE, CommandError, RobotSession, Snapshot, Unavailable
from server.settings import Settings

log = logging.getLogger(__name__)

#: How often the robot process reports the link and the path besides the frames.
STATUS_EVERY_S = 0.1
#: Updates held for the web side if it falls behind; older ones are dropped (and counted).
MAX_PENDING_FRAMES = 2000
#: The robot process's GIL switch interval: its pipe threads wait at most this long for the loop.
SWITCH_INTERVAL_S = 0.001
#: The robot process's name in ps, top and /proc/<pid>/comm.
PROCESS_NAME = "hexapod-robot"
#: How long the robot process may take to open its robot (PyBullet load and settle, serial port).
START_TIMEOUT_S = 120.0


@dataclass(frozen=True)
class RemoteCommand:
    """``RobotSession.<name>(*args)``, built in the web process, run in the robot process."""

    name: str
    args: tuple = ()

    def build(self, session: RobotSession) -> Callable[[], str]:
        args = [a.build(session) if isinstance(a, RemoteCommand) else a for a in self.args]
        return getattr(session, self.name)(*args)


class RobotProcess:
    """The web side's handle on the session in the robot process, with the interface the
    routers use: ``cmd_*`` and :meth:`submit`, :attr:`latest`, :meth:`loop_summary`,
    :meth:`link_status`, :meth:`trajectory`, :meth:`sim_config`, taps."""

    def __init__(self, settings: Settings):
        self.settings = settings
        context = multiprocessing.get_context("spawn")
        self._conn, child = context.Pipe()
        self._process = context.Process(target=_serve, args=(settings, child, logging.getLogger().level),
                                        name="robot", daemon=True)
        self._process.start()
        child.close()
        try:
            if not self._conn.poll(START_TIMEOUT_S):
                raise EOFError
            kind, info = self._conn.recv()
        except EOFError:
            self._process.kill()
            raise RuntimeError("the robot process did not start (its output says why)") from None
        if kind != "ready":
            self._process.join(5.0)
            raise RuntimeError(f"the robot process could not open the robot: {info}")
        self.robot_name: str = info["robot_name"]
        self._sim_config: SimConfig | None = info["sim_config"]
        self._latest: Snapshot = info["latest"]
        self._status: dict[str, Any] = info["status"]
        self._taps: list[Callable[[Snapshot], None]] = []
        self._futures: dict[int, concurrent.futures.Future] = {}
        self._ids = itertools.count()
        self._send_lock = threading.Lock()
        self._thread: threading.Thread | None = None

    # --- lifecycle -------------------------------------------------------------------------

    def start_loop(self) -> None:
        """Start the session's loop; returns once the robot process reports it running."""
        self._thread = threading.Thread(target=self._receive, name="robot-link", daemon=True)
        self._thread.start()
        self._request("start").result(START_TIMEOUT_S)

    def stop_loop(self, timeout_s: float = 10.0) -> None:
        """Stop the session (the robot stands or holds, as on any shutdown) and its process."""
        try:
            self._send(("stop",))
        except OSError:
            pass  # already gone
        self._process.join(timeout_s)
        if self._process.is_alive():
            log.error("the robot process did not stop in %.0f s: killed", timeout_s)
            self._process.kill()
            self._process.join()
        if self._thread is not None:
            self._thread.join(timeout_s)
        self._conn.close()
        self._fail_pending()

    # --- what the routers use --------------------------------------------------------------

    def __getattr__(self, name: str) -> Callable[..., RemoteCommand]:
        """``cmd_*``: the session's command factories, as data for the robot process."""
        if name.startswith("cmd_") and callable(getattr(RobotSession, name, None)):
            return lambda *args: RemoteCommand(name, args)
        raise AttributeError(name)

    def submit(self, command: RemoteCommand) -> concurrent.futures.Future:
        """Send ``command`` to the session; the future resolves to its detail string or
        raises its CommandError, once an update that includes it has come back."""
        if not self.loop_alive:
            future: concurrent.futures.Future = concurrent.futures.Future()
            future.set_exception(Unavailable("the control loop has stopped"))
            return future
        return self._request("cmd", command)

    @property
    def latest(self) -> Snapshot:
        return self._latest

    @property
    def loop_alive(self) -> bool:
        return self._process.is_alive() and bool(self._status["alive"])

    @property
    def speed(self) -> float | None:
        return self._status["speed"]

    def sim_config(self) -> SimConfig | None:
        return self._sim_config

    def loop_summary(self) -> dict[str, Any]:
        return self._status["loop"]

    def link_status(self) -> dict[str, Any] | None:
        return self._status["link"]

    def trajectory(self) -> tuple[int, list[tuple[float, float]], int]:
        return self._status["path"]

    def add_tap(self, tap: Callable[[Snapshot], None]) -> None:
        """Call ``tap(snapshot)`` for every update, in order (on this process's pipe thread)."""
        self._taps = [*self._taps, tap]

    def remove_tap(self, tap: Callable[[Snapshot], None]) -> None:
        self._taps = [t for t in self._taps if t is not tap]

    # --- internals ---------------------------------------------------------------------------

    def _send(self, message: tuple) -> None:
        with self._send_lock:
            self._conn.send(message)

    def _request(self, kind: str, *payload: Any) -> concurrent.futures.Future:
        future: concurrent.futures.Future = concurrent.futures.Future()
        ident = next(self._ids)
        self._futures[ident] = future
        try:
            self._send((kind, ident, *payload))
        except OSError:
            self._futures.pop(ident, None)
            future.set_exception(Unavailable("the control loop has stopped"))
        return future

    def _receive(self) -> None:
        try:
            while True:
                _, frames, outcomes, status = self._conn.recv()
                self._status = {**self._status, **status}
                for snapshot in frames:
                    self._latest = snapshot
                    for tap in self._taps:
                        tap(snapshot)
                for ident, ok, value in outcomes:
                    future = self._futures.pop(ident, None)
                    if future is not None and not future.done():
                        try:
                            future.set_result(value) if ok else future.set_exception(value)
                        except concurrent.futures.InvalidStateError:
                            pass  # cancelled meanwhile: its caller gave up waiting
        except (EOFError, OSError):
            pass
        finally:
            self._status = {**self._status, "alive": False}
            self._fail_pending()

    def _fail_pending(self) -> None:
        while self._futures:
            _, future = self._futures.popitem()
            if not future.done():
                future.set_exception(Unavailable("the control loop has stopped"))


# --- the robot process --------------------------------------------------------------------


class _Pipe:
    """The robot process's end: frames queued by the loop's tap, sent in batches."""

    def __init__(self, session: RobotSession, conn: Connection):
        self.session = session
        self.conn = conn
        self.frames: collections.deque[Snapshot] = collections.deque()
        self.dropped = 0
        self.outcomes: queue.SimpleQueue[tuple[int, bool, Any]] = queue.SimpleQueue()
        self.wake = threading.Event()
        self.closed = threading.Event()
        self.sender = threading.Thread(target=self._send_forever, name="robot-pipe-out", daemon=True)

    def tap(self, snapshot: Snapshot) -> None:
        """Session tap (loop thread): queue, never block."""
        if len(self.frames) >= MAX_PENDING_FRAMES:
            self.frames.popleft()
            self.dropped += 1
        self.frames.append(snapshot)
        self.wake.set()

    def status(self, full: bool = True) -> dict[str, Any]:
        """What the web side reads besides the frames; ``full`` with the link and the path."""
        s = self.session
        status = {"alive": s.loop_alive, "speed": s.speed, "loop": {**s.loop_summary(), "frames_dropped": self.dropped}}
        if full:
            status |= {"link": s.link_status(), "path": s.trajectory()}
        return status

    def read_commands(self) -> None:
        """Until the web side says stop or goes away."""
        while True:
            try:
                message = self.conn.recv()
            except (EOFError, OSError):
                log.warning("the server went away: stopping the robot")
                return
            if message[0] == "stop":
                return
            if message[0] == "start":
                self.session.start_loop()
                self._outcome(message[1], True, "started")
                continue
            _, ident, command = message
            try:
                future = self.session.submit(command.build(self.session))
            except Exception as e:  # noqa: BLE001 - a malformed command is refused, not fatal
                self._outcome(ident, False, CommandError(f"command failed: {e}"))
                continue
            future.add_done_callback(lambda f, ident=ident: self._outcome(
                ident, f.exception() is None, f.exception() or f.result()))

    def _outcome(self, ident: int, ok: bool, value: Any) -> None:
        self.outcomes.put((ident, ok, value))
        self.wake.set()

    def _send_forever(self) -> None:
        last_status = 0.0
        while not self.closed.is_set():
            self.wake.wait(STATUS_EVERY_S)
            self.wake.clear()
            # Outcomes first, frames second: every outcome taken here follows an update
            # already queued, so it goes out after the frames that include it.
            outcomes = []
            while True:
                try:
                    outcomes.append(self.outcomes.get_nowait())
                except queue.Empty:
                    break
            frames = [self.frames.popleft() for _ in range(len(self.frames))]
            # With an outcome, all of it: a reset's acknowledgement comes with the new path.
            full = bool(outcomes) or time.monotonic() - last_status >= STATUS_EVERY_S
            status = self.status(full)
            if full:
                last_status = time.monotonic()
            try:
                self.conn.send(("batch", frames, outcomes, status))
            except (OSError, ValueError):
                return


def _serve(settings: Settings, conn: Connection, log_level: int) -> None:
    """Main function of the robot process."""
    logging.basicConfig(level=log_level, format="%(asctime)s %(levelname)s %(name)s [robot]: %(message)s")
    # Ctrl-C in a terminal reaches the whole process group: the server stops this process
    # through the pipe, after the web side, and its pipe closing stops it if the server dies.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    sys.setswitchinterval(SWITCH_INTERVAL_S)
    _set_process_name(PROCESS_NAME)
    # Every thread of this process is on the control path: the pipe threads share the loop's
    # interpreter, and one of them waiting for a core while the GIL is its turn delays the
    # loop. They inherit this priority, and while the loop is paced they run real-time just
    # below it (server.session._set_priority).
    try:
        os.setpriority(os.PRIO_PROCESS, 0, PACED_NICE)
    except (AttributeError, OSError) as e:
        log.info("robot process at normal priority (%s)", e)
    try:
        session = RobotSession(settings)
    except Exception as e:  # noqa: BLE001 - reported to the server, which refuses to start
        log.exception("could not open the robot")
        conn.send(("failed", f"{type(e).__name__}: {e}"))
        return
    pipe = _Pipe(session, conn)
    session.add_tap(pipe.tap)
    conn.send(("ready", {"robot_name": session.robot_name, "sim_config": session.sim_config(),
                         "latest": session.latest, "status": pipe.status()}))
    pipe.sender.start()
    session.add_companion_thread(threading.get_native_id())  # this thread reads the commands
    session.add_companion_thread(pipe.sender.native_id)
    try:
        pipe.read_commands()
    finally:
        session.stop_loop()
        pipe.closed.set()
        pipe.wake.set()
        pipe.sender.join(5.0)
        conn.close()


def _set_process_name(name: str) -> None:
    """Linux: prctl(PR_SET_NAME); elsewhere the process keeps the interpreter's name."""
    try:
        import ctypes

        ctypes.CDLL(None).prctl(15, name.encode(), 0, 0, 0)
    except (OSError, AttributeError):
        pass

"""The robot session: the one object that owns controller + backend (design.md).

A single loop thread runs the controller at a fixed rate paced against the clock; every
other thread sends commands through :meth:`RobotSession.submit` and reads the latest
:class:`Snapshot`. Commands are applied between updates, so the controller and the physics
are only ever touched by the loop thread. The server runs the session in a process of its
own (server.robot_process), so the web side cannot take the loop's interpreter from it.
"""

from __future__ import annotations

import collections
import concurrent.futures
import dataclasses
import logging
import os
import queue
import threading
import time
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from controller import LocomotionController
from controller.layout import LEGS, commands_to_joint_angles, standing_commands
from server.backends.base import LegDamage, Observation, Robot
from server.schemas import GAIT_PERIODS, CpgState, Direction, Frame, Gait, LegState, Pose, SimConfig, State
from server.settings import Settings
from server.trajectory import Odometry
from server.warmup import warm_up

log = logging.getLogger(__name__)


class CommandError(Exception):
    """A command the session refuses; ``status`` is the HTTP status it maps to."""

    status = 409

    def __init__(self, detail: str):
        super().__init__(detail)
        self.detail = detail


class NotFound(CommandError):
    status = 404


class Conflict(CommandError):
    status = 409


class Unavailable(CommandError):
    """No loop to run the command (it stopped, or its process died)."""

    status = 503


def open_robot(settings: Settings) -> Robot:
    """The backend named by the settings (the one place that picks one)."""
    if settings.backend == "sim":
        from server.backends.simulation import open_sim_robot

        numerics = {k: v for k, v in (("physics_dt_s", settings.physics_dt_s),
                                      ("solver_iterations", settings.solver_iterations)) if v is not None}
        return open_sim_robot(settings.engine, seed=settings.seed, control_dt_s=1.0 / settings.rate_hz, **numerics)
    from server.backends.mboard import MBoardRobot

    return MBoardRobot(device=settings.device, control_dt_s=1.0 / settings.rate_hz)


@dataclass(frozen=True)
class Snapshot:
    """What one update left: read by every consumer, never mutated after publishing."""

    t: float
    step: int
    running: bool
    estop: bool
    connected: bool
    link_lost: bool
    network: int
    drive: Direction
    cpgs: list[dict[str, Any]]
    motors: np.ndarray
    joints: np.ndarray | None
    joints_measured: bool
    contacts: np.ndarray | None
    swing: np.ndarray
    damage: dict[str, LegDamage | None]
    pose: np.ndarray | None
    odometry: dict[str, Any] | None
    reset_pose: np.ndarray | None
    """Pose at the last reset: the start of the straight reference line."""
    foot_sensors: np.ndarray | None
    sensors: dict[str, float]

    def pose_model(self) -> Pose | None:
        if self.pose is None:
            return None
        return Pose(**dict(zip(("x", "y", "z", "roll", "pitch", "yaw"), map(float, self.pose))))

    def frame(self, loop: dict[str, Any]) -> Frame:
        """The telemetry frame of this update (server.schemas.Frame); ``loop``: LoopStats.summary()."""
        return Frame(
            t=self.t,
            step=self.step,
            running=self.running,
            estop=self.estop,
            connected=self.connected,
            link_lost=self.link_lost,
            cpgs=[{k: c[k] for k in ("id", "period", "synchronized", "effective_period", "output", "mu", "converged")}
                  for c in self.cpgs],
            motors=self.motors.tolist(),
            joints=None if self.joints is None else self.joints.tolist(),
            joints_measured=self.joints_measured,
            contacts=None if self.contacts is None else self.contacts.tolist(),
            swing=self.swing.tolist(),
            legs=self.damage,
            pose=self.pose_model(),
            odometry=self.odometry,
            network=self.network,
            drive=self.drive,
            foot_sensors=self._foot_sensors_list(),
            sensors=self.sensors,
            loop=loop,
        )

    def state(self, backend: str, loop: dict[str, Any]) -> State:
        """``GET /api/state`` of this update."""
        return State(
            t=self.t,
            step=self.step,
            running=self.running,
            estop=self.estop,
            connected=self.connected,
            link_lost=self.link_lost,
            backend=backend,
            network=self.network,
            drive=self.drive,
            cpgs=[CpgState(**{k: c[k] for k in CpgState.model_fields}) for c in self.cpgs],
            legs={leg: LegState(damage=self.damage[leg],
                                contact=None if self.contacts is None else bool(self.contacts[i]))
                  for i, leg in enumerate(LEGS)},
            pose=self.pose_model(),
            odometry=self.odometry,
            loop=loop,
            foot_sensors=self._foot_sensors_list(),
            sensors=self.sensors,
        )

    def _foot_sensors_list(self) -> list[float] | None:
        return None if self.foot_sensors is None else self.foot_sensors.tolist()


class LoopStats:
    """Self-measurement of the loop: achieved rate (over the last :attr:`RATE_UPDATES`
    updates, so a slow loop reads its true rate too), start jitter, overruns."""

    RATE_UPDATES = 50

    def __init__(self, target_hz: float | None, samples: int = 2000):
        self.target_hz = target_hz
        self._starts: collections.deque[float] = collections.deque(maxlen=self.RATE_UPDATES)
        self._jitter_s: collections.deque[float] = collections.deque(maxlen=samples)
        self.overruns = 0
        self.updates = 0
        self.errors = 0
        self._lock = threading.Lock()

    def record(self, start: float, scheduled: float | None, period: float | None) -> None:
        """One update started at ``start``; it was due at ``scheduled`` (None = unpaced)."""
        with self._lock:
            self.updates += 1
            self._starts.append(start)
            if scheduled is not None:
                late = max(0.0, start - scheduled)
                self._jitter_s.append(late)
                if late > period:
                    self.overruns += 1

    def summary(self) -> dict[str, Any]:
        with self._lock:
            starts = list(self._starts)
            jitter = np.array(self._jitter_s) * 1e3 if self._jitter_s else np.zeros(1)
        span = starts[-1] - starts[0] if len(starts) > 1 else 0.0
        return {
            "target_hz": self.target_hz,
            "rate_hz": (len(starts) - 1) / span if span > 0 else 0.0,
            "jitter_ms_p50": float(np.percentile(jitter, 50)),
            "jitter_ms_p99": float(np.percentile(jitter, 99)),
            "overruns": self.overruns,
            "updates": self.updates,
            "errors": self.errors,
        }


class PathTrace:
    """World [x, y] positions since reset, bounded in memory: one kept every ``every_updates``;
    when ``max_points`` are kept, every other one is dropped and the spacing doubles, so the
    whole walk stays, evenly thinned. Appended by the loop thread, read by any thread."""

    def __init__(self, max_points: int = 2000):
        self.max_points = max_points
        self.every_updates = 1
        self.points: list[tuple[float, float]] = []
        self._updates = 0

    def add(self, x: float, y: float) -> None:
        if self._updates % self.every_updates == 0:
            self.points.append((x, y))
            if len(self.points) > self.max_points:
                # A new list, not an edit in place: a reader copying the old one is not disturbed.
                self.points = self.points[::2]
                self.every_updates *= 2
        self._updates += 1


class RobotSession:
    """Controller + backend + settings, driven by one paced loop thread."""

    def __init__(self, settings: Settings, robot: Robot | None = None):
        self.settings = settings
        self.robot = robot if robot is not None else open_robot(settings)
        self.ctrl = LocomotionController(n_cpgs=settings.n_cpgs)
        self.speed = settings.speed if settings.backend == "sim" else 1.0
        """Wall-clock speed factor (None = as fast as possible); the real robot runs at 1."""
        self.stats = LoopStats(settings.target_wall_hz)
        self._commands: queue.SimpleQueue[tuple[Callable[[], str], concurrent.futures.Future]] = queue.SimpleQueue()
        self._taps: list[Callable[[Snapshot], None]] = []
        self._stop = threading.Event()
        self._wake = threading.Event()
        """Set by a new command (and by stop): a waiting loop applies it at once."""
        self._thread: threading.Thread | None = None
        self._companions: list[int] = []
        self._resets = 0
        self.running = False
        self.estop = False
        self.link_lost = False
        """The link went down while walking and the loop paused itself; cleared by start."""
        self.drive = Direction.FORWARD
        self.damage: dict[str, LegDamage | None] = {leg: None for leg in LEGS}
        self._odometry = Odometry()
        self.path = PathTrace()
        self._held = standing_commands()
        self._reset_robot()

    # --- lifecycle (any thread) ---------------------------------------------------------

    def start_loop(self) -> None:
        self._thread = threading.Thread(target=self._run, name="robot-loop", daemon=True)
        self._thread.start()

    def stop_loop(self, timeout_s: float = 5.0) -> None:
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout_s)
        self._fail_pending(CommandError("the server is shutting down"))
        self.robot.close()

    def add_companion_thread(self, native_id: int) -> None:
        """Thread ``native_id`` runs Python in the loop's interpreter (the robot process's
        pipe threads): it is scheduled with the loop (:func:`_set_priority`). Before
        :meth:`start_loop`."""
        self._companions.append(native_id)

    def add_tap(self, tap: Callable[[Snapshot], None]) -> None:
        """Call ``tap(snapshot)`` in the loop thread after every update; it must not block."""
        self._taps = [*self._taps, tap]

    def remove_tap(self, tap: Callable[[Snapshot], None]) -> None:
        self._taps = [t for t in self._taps if t is not tap]

    def sim_config(self) -> SimConfig | None:
        """The simulated robot's engine and numerics (None on the real robot)."""
        engine = getattr(self.robot, "engine", None)
        if engine is None:
            return None
        return SimConfig(engine=engine, physics_dt_s=self.robot.physics_dt_s, solver_iterations=self.robot.solver_iterations)

    @property
    def loop_alive(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    @property
    def robot_name(self) -> str:
        return self.robot.name

    def loop_summary(self) -> dict[str, Any]:
        """The loop's self-measurement (server.schemas.LoopStats)."""
        return self.stats.summary()

    def link_status(self) -> dict[str, Any] | None:
        """The backend's own view of its link, current even when no update runs; None
        for a backend without a link."""
        link_status = getattr(self.robot, "link_status", None)
        return None if link_status is None else link_status()

    def trajectory(self) -> tuple[int, list[tuple[float, float]], int]:
        """The path since the last reset: (updates per point, [x, y] points, step)."""
        path = self.path
        return path.every_updates, list(path.points), self.latest.step

    @property
    def latest(self) -> Snapshot:
        return self._latest

    def submit(self, command: Callable[[], str]) -> concurrent.futures.Future:
        """Queue ``command`` to run in the loop thread between updates.

        The future resolves to the command's detail string or raises its CommandError."""
        future: concurrent.futures.Future = concurrent.futures.Future()
        if self._stop.is_set():
            future.set_exception(CommandError("the server is shutting down"))
        else:
            self._commands.put((command, future))
            self._wake.set()
        return future

    # --- commands (built anywhere, executed in the loop thread) --------------------------

    def cmd_set_cpg(self, cpg_id: int, period: int | None, set_period: bool, synchronized: bool | None) -> Callable[[], str]:
        def run() -> str:
            self._check_cpg(cpg_id)
            if synchronized is not None and cpg_id == 0:
                raise Conflict("the master CPG (id 0) cannot be synchronized")
            done = []
            if set_period:
                self.ctrl.set_period(cpg_id, period)
                done.append(f"period {period if period is not None else 'chaos'}")
            if synchronized is not None:
                self.ctrl.set_synchronized(cpg_id, synchronized)
                done.append("synchronized" if synchronized else "desynchronized")
            if set_period and cpg_id > 0 and self.ctrl.modules[cpg_id].synchronized:
                # A synchronized client follows the master (amosii.md §5): say so, not silently.
                done.append("applies when desynchronized")
            return f"CPG {cpg_id}: " + ", ".join(done)

        return run

    def cmd_set_network(self, n_cpgs: int) -> Callable[[], str]:
        def run() -> str:
            self.ctrl.set_network(n_cpgs)
            return f"network of {n_cpgs} CPGs"

        return run

    def cmd_set_gait(self, gait: Gait) -> Callable[[], str]:
        def run() -> str:
            period = GAIT_PERIODS[gait]
            self.ctrl.set_gait(period)
            return f"gait {gait.value}: every CPG at period {period if period is not None else 'chaos'}, synchronized"

        return run

    def cmd_set_damage(self, leg: str, mode: LegDamage | None) -> Callable[[], str]:
        def run() -> str:
            if leg not in LEGS:
                raise NotFound(f"unknown leg {leg!r}; legs are {', '.join(LEGS)}")
            self.robot.set_damage(leg, mode)
            self.damage[leg] = mode
            return f"{leg} repaired" if mode is None else f"{leg} {mode.value}"

        return run

    def cmd_set_drive(self, direction: Direction) -> Callable[[], str]:
        def run() -> str:
            self.ctrl.set_drive(direction.value)
            self.drive = direction
            return f"drive {direction.value}"

        return run

    def cmd_set_speed(self, speed: float | None) -> Callable[[], str]:
        def run() -> str:
            if self.settings.backend != "sim":
                raise Conflict("the real robot runs in real time: its speed cannot change")
            self.speed = speed
            self.stats.target_hz = None if speed is None else self.settings.rate_hz * speed
            return f"speed {'max' if speed is None else f'{speed:g}x'}"

        return run

    def cmd_start(self) -> Callable[[], str]:
        def run() -> str:
            if self.estop:
                raise Conflict("emergency stop is latched; clear it first (DELETE /api/estop)")
            if not self._latest.connected:
                raise Conflict("the robot does not answer (link down); start again once it is back")
            self.running = True
            self.link_lost = False
            return "running"

        return run

    def cmd_pause(self) -> Callable[[], str]:
        def run() -> str:
            self.running = False
            return "paused"

        return run

    def cmd_reset(self) -> Callable[[], str]:
        def run() -> str:
            self._reset_robot()
            return "reset to the origin"

        return run

    def cmd_sequence(self, *commands: Callable[[], str]) -> Callable[[], str]:
        """The commands one after the other, between the same two updates."""

        def run() -> str:
            return "; ".join(command() for command in commands)

        return run

    def cmd_estop(self) -> Callable[[], str]:
        def run() -> str:
            self.estop = True
            self.running = False
            return "emergency stop latched: holding posture"

        return run

    def cmd_clear_estop(self) -> Callable[[], str]:
        def run() -> str:
            self.estop = False
            return "emergency stop cleared (paused; start to walk)"

        return run

    # --- loop thread ---------------------------------------------------------------------

    def _check_cpg(self, cpg_id: int) -> None:
        n = len(self.ctrl.cpg_status())
        if not 0 <= cpg_id < n:
            raise NotFound(f"unknown CPG {cpg_id}; the network has CPGs 0..{n - 1}")

    def _reset_robot(self) -> None:
        """Back to the origin with odometry cleared; periods, network, drive, damage kept.

        The controller is warmed up offline first (server.warmup, amosii.md §10), so the
        robot starts walking with every leg in a consistent phase; ``step`` counts from 0
        again at the end of the warm-up."""
        self._resets += 1  # the loop starts its schedule again after it (_run)
        status = self.ctrl.cpg_status()
        # reset() goes back to the constructor's network and periods; keep the user's.
        self.ctrl.reset()
        self.ctrl.set_network(len(status))
        for cpg in status:
            self.ctrl.set_period(cpg["id"], cpg["period"])
            if cpg["role"] == "client":
                self.ctrl.set_synchronized(cpg["id"], cpg["synchronized"])
        self.ctrl.set_drive(self.drive.value)
        warm_up(self.ctrl)
        self._step0 = self.ctrl.t
        obs = self.robot.reset(self.settings.seed)
        for leg, mode in self.damage.items():
            self.robot.set_damage(leg, mode)
        self._odometry = Odometry()
        self.path = PathTrace()
        if obs.pose is not None:
            self._odometry.reset(obs.pose, obs.t)
        self._reset_pose = None if obs.pose is None else np.array(obs.pose, dtype=float)
        self._held = standing_commands()
        self._publish(obs, self._held, np.zeros(len(LEGS), dtype=bool))

    def _drain_commands(self) -> list[tuple[concurrent.futures.Future, str | BaseException]]:
        """Apply the queued commands; their outcomes are reported after the update that
        follows is published, so whoever was acked reads a state that includes the change."""
        outcomes = []
        while True:
            try:
                command, future = self._commands.get_nowait()
            except queue.Empty:
                return outcomes
            if not future.set_running_or_notify_cancel():
                continue
            try:
                outcomes.append((future, command()))
            except CommandError as e:
                outcomes.append((future, e))
            except ValueError as e:
                # The controller's own refusal of a combination (e.g. a period it cannot run).
                outcomes.append((future, Conflict(str(e))))
            except Exception as e:  # noqa: BLE001 - a bad command must not stop the loop
                log.exception("command failed")
                outcomes.append((future, CommandError(f"command failed: {e}")))

    @staticmethod
    def _report(outcomes: list[tuple[concurrent.futures.Future, str | BaseException]]) -> None:
        for future, outcome in outcomes:
            if isinstance(outcome, BaseException):
                future.set_exception(outcome)
            else:
                future.set_result(outcome)

    def _fail_pending(self, error: CommandError) -> None:
        while True:
            try:
                _, future = self._commands.get_nowait()
            except queue.Empty:
                return
            if future.set_running_or_notify_cancel():
                future.set_exception(error)

    def _update(self) -> None:
        outcomes = self._drain_commands()
        try:
            if self.running:
                commands = self.ctrl.step()
                self._held = commands.copy()
                obs = self.robot.apply(commands)
                swing = np.asarray(self.ctrl.swing, dtype=bool)
                if not obs.connected:
                    # Lost link: pause, latched. When the link is back the robot holds its
                    # posture until someone starts it again (docs/real-robot.md).
                    log.warning("the robot's link is down: paused (start again once it is back)")
                    self.running = False
                    self.link_lost = True
            elif self.robot.needs_stream:
                # Paused or e-stopped on a robot that stands itself without a stream (MBoard):
                # keep its servos on their last targets, so it holds the posture and its link
                # stays observed.
                obs = self.robot.apply(self._held)
                swing = self._latest.swing
            else:
                # Paused or e-stopped (simulator): the world does not step, posture and robot
                # time included (docs/api.md, "Control server API"); the unchanged state.
                self._publish_settings()
                return
            self._publish(obs, self._held, swing)
        finally:
            self._report(outcomes)

    def _apply_commands_between_updates(self) -> None:
        """Commands that arrive while the loop waits for its next update are applied at
        once, so a slow rate never delays a command (nor an e-stop) by a whole period."""
        outcomes = self._drain_commands()
        if outcomes:
            try:
                self._publish_settings()
            finally:
                self._report(outcomes)

    def _publish_settings(self) -> None:
        """The last update again, with the current settings (no robot update)."""
        cpgs = self.ctrl.cpg_status()
        self._latest = dataclasses.replace(
            self._latest, running=self.running, estop=self.estop, link_lost=self.link_lost, drive=self.drive,
            network=len(cpgs), cpgs=cpgs, damage=dict(self.damage))
        for tap in self._taps:
            tap(self._latest)

    def _publish(self, obs: Observation, commands: np.ndarray, swing: np.ndarray) -> None:
        joints = obs.joints
        joints_measured = obs.joints_measured and joints is not None
        if joints is None:
            # The backend reports nothing; otherwise its angles are kept even unmeasured:
            # they are what it sent (start ramp and damage overrides included).
            joints = commands_to_joint_angles(commands)[:18]
        odometry = None
        if obs.pose is not None:
            self._odometry.update(obs.t, obs.pose)
            self.path.add(float(obs.pose[0]), float(obs.pose[1]))
            o = self._odometry
            odometry = {"distance_m": o.distance_m, "lateral_deviation_m": o.lateral_deviation_m,
                        "heading_change_deg": o.heading_change_deg, "arrived": o.arrived,
                        "deviation_at_target_m": o.deviation_at_target_m, "fallen": o.fallen, "stalled": o.stalled}
        cpgs = self.ctrl.cpg_status()
        self._latest = Snapshot(
            t=float(obs.t),
            step=int(self.ctrl.t - self._step0),
            running=self.running,
            estop=self.estop,
            connected=bool(obs.connected),
            link_lost=self.link_lost,
            network=len(cpgs),
            drive=self.drive,
            cpgs=cpgs,
            motors=np.array(commands, dtype=float),
            joints=np.array(joints, dtype=float),
            joints_measured=joints_measured,
            contacts=None if obs.contacts is None else np.asarray(obs.contacts, dtype=bool),
            swing=np.array(swing, dtype=bool),
            damage=dict(self.damage),
            pose=None if obs.pose is None else np.array(obs.pose, dtype=float),
            odometry=odometry,
            reset_pose=self._reset_pose,
            foot_sensors=None if obs.foot_sensors is None else np.array(obs.foot_sensors, dtype=float),
            sensors=dict(obs.sensors),
        )
        for tap in self._taps:
            tap(self._latest)

    def _run(self) -> None:
        # Unpaced and idle (paused), tick at the telemetry rate rather than spin.
        idle_s = 1.0 / self.settings.telemetry_hz
        scheduled = time.monotonic()
        paced_hz = self.stats.target_hz
        _set_priority(paced_hz is not None, self._companions)
        while not self._stop.is_set():
            if self.stats.target_hz != paced_hz:  # the speed changed: a new schedule from now
                paced_hz, scheduled = self.stats.target_hz, time.monotonic()
                _set_priority(paced_hz is not None, self._companions)
            period = None if paced_hz is None else 1.0 / paced_hz
            start = time.monotonic()
            self.stats.record(start, None if period is None else scheduled, period)
            resets = self._resets
            try:
                self._update()
            except Exception:  # noqa: BLE001 - log, count (loop.errors), keep the state, go on
                self.stats.errors += 1
                # A broken robot fails every update: log the first ones, then every 100th.
                if self.stats.errors <= 10 or self.stats.errors % 100 == 0:
                    log.exception("control update failed (%d so far)", self.stats.errors)
            if period is None:
                if not (self.running or self.robot.needs_stream):
                    self._wait(idle_s)  # nothing steps the robot: no update to run at once
                continue
            scheduled += period
            now = time.monotonic()
            if now - scheduled > MAX_CATCH_UP_S:
                # Far behind (the process was stalled): give up the lost updates and
                # re-anchor, rather than burst through them.
                scheduled = now
            # A little late: no wait, the next update runs at once to catch up.
            while now < scheduled and not self._wait(min(scheduled - now, idle_s)):
                try:
                    self._apply_commands_between_updates()
                except Exception:  # noqa: BLE001 - as for an update
                    self.stats.errors += 1
                    log.exception("applying commands failed")
                if self.stats.target_hz != paced_hz:
                    break  # a new speed: re-pace now
                now = time.monotonic()
            if self._resets != resets:
                # A reset (warm-up and all, longer than a period) starts the walk again and
                # robot time from 0 (docs/api.md, "Control server API"): the schedule goes on
                # from its end, with no updates to catch up and no overrun.
                scheduled = max(scheduled, time.monotonic())

    def _wait(self, timeout_s: float) -> bool:
        """Sleep until ``timeout_s`` passed or a command arrived; True when stopping."""
        self._wake.wait(timeout_s)
        self._wake.clear()
        return self._stop.is_set()


#: How far behind schedule the loop still catches up by running updates back to back.
MAX_CATCH_UP_S = 0.25
#: Nice value of the paced loop thread (lower = more CPU when the machine is busy).
PACED_NICE = -10
#: Real-time (SCHED_FIFO) priority of the paced loop thread where the system allows it.
PACED_RT_PRIORITY = 10


def _set_priority(paced: bool, companions: list[int]) -> None:
    """A paced loop runs real-time (SCHED_FIFO, as ros2_control's control thread does) or,
    without the privilege, at a raised nice value, so it keeps its rate on a busy machine;
    it sleeps between updates, so it takes a core only for an update's length. Unpaced
    (speed max) it has no rate to keep and runs at normal priority: raised, it would take a
    core from the web side and everyone else for as long as it runs (Linux; elsewhere the
    loop runs at normal priority).

    The ``companions`` (threads sharing the loop's interpreter) follow it, real-time one
    level below it while it is paced: the loop cannot run without the GIL, and when it hands
    the GIL to a companion, CPython waits until that thread has taken it, so a companion left
    queued behind other processes stops the loop as long (docs/api.md, "Control server API")."""
    for tid, rt_priority in ((0, PACED_RT_PRIORITY), *((c, PACED_RT_PRIORITY - 1) for c in companions)):
        try:
            policy, priority = (os.SCHED_FIFO, rt_priority) if paced else (os.SCHED_OTHER, 0)
            os.sched_setscheduler(tid, policy, os.sched_param(priority))  # 0: this thread
        except (AttributeError, OSError) as e:
            if paced and tid == 0:
                log.info("control loop not real-time (%s): raised nice value instead", e)
    try:
        os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), PACED_NICE if paced else 0)
    except (AttributeError, OSError) as e:
        log.info("control loop at normal priority (%s)", e)

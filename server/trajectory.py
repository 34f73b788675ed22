"""Trajectory measurement as in the paper's experiments (amosii.md §9; paper §IV).

The robot walks along a straight line (the paper's tape), the heading it had at reset
unless told otherwise; what counts is the lateral deviation when it has advanced a given
distance along that line (200 cm in the paper). A trial that falls over or stops making
progress before the distance "did not arrive" (Fig. 12, S1).

Signs (REP 103): lateral deviation positive = to the left of the line, heading change
positive = turned left (counter-clockwise).

:class:`Odometry` measures incrementally (the live server feeds it every pose);
:func:`evaluate_path` measures a whole recorded path with the same rules.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

DEFAULT_DISTANCE_M = 2.0
#: A trial has stalled when it advanced less than this along the line in the last window.
STALL_WINDOW_S = 20.0
STALL_MIN_PROGRESS_M = 0.05
#: Roll or pitch beyond this means the robot fell over.
FALL_TILT_RAD = math.radians(60.0)


def to_line_frame(xy: np.ndarray, origin_xy, heading_rad: float) -> tuple[np.ndarray, np.ndarray]:
    """(along, lateral) coordinates of points relative to a line through ``origin_xy``
    pointing at ``heading_rad``; lateral positive to the left."""
    d = np.asarray(xy, dtype=float).reshape(-1, 2) - np.asarray(origin_xy, dtype=float)
    c, s = math.cos(heading_rad), math.sin(heading_rad)
    return d[:, 0] * c + d[:, 1] * s, -d[:, 0] * s + d[:, 1] * c


def deviation_at_distance(along: np.ndarray, lateral: np.ndarray, distance_m: float = DEFAULT_DISTANCE_M) -> float | None:
    """Lateral deviation (m) where the path first reaches ``distance_m`` along the line,
    interpolated between samples; None if it never does."""
    along = np.asarray(along, dtype=float)
    hits = np.flatnonzero(along >= distance_m)
    if hits.size == 0:
        return None
    k = int(hits[0])
    if k == 0:
        return float(lateral[0])
    a0, a1 = along[k - 1], along[k]
    w = (distance_m - a0) / (a1 - a0)
    return float(lateral[k - 1] + w * (lateral[k] - lateral[k - 1]))


def heading_change_deg(yaw_rad: np.ndarray) -> float:
    """Total turn (deg, positive = left) of a sequence of yaw angles, unwrapped."""
    yaw = np.unwrap(np.asarray(yaw_rad, dtype=float))
    return float(math.degrees(yaw[-1] - yaw[0])) if yaw.size else 0.0


def mean_speed_m_s(t_s: np.ndarray, along: np.ndarray) -> float:
    """Mean speed along the line (m/s) over the samples given."""
    t_s, along = np.asarray(t_s, dtype=float), np.asarray(along, dtype=float)
    if t_s.size < 2 or t_s[-1] <= t_s[0]:
        return 0.0
    return float((along[-1] - along[0]) / (t_s[-1] - t_s[0]))


@dataclass
class PathResult:
    """The measured outcome of one walk. ``outcome``: arrived, fell, stalled or timeout."""

    outcome: str
    arrived: bool
    lateral_deviation_m: float | None
    """At ``target_distance_m`` along the line; None when it did not arrive."""
    distance_m: float
    """Along the line at the end of the measurement (arrival or last sample)."""
    final_lateral_m: float
    heading_change_deg: float
    mean_speed_m_s: float
    time_s: float
    target_distance_m: float = DEFAULT_DISTANCE_M

    def to_dict(self) -> dict:
        return asdict(self)


def evaluate_path(
    t_s, poses, *, distance_m: float = DEFAULT_DISTANCE_M, heading_rad: float | None = None,
    origin_xy=None, stall_window_s: float = STALL_WINDOW_S, stall_min_progress_m: float = STALL_MIN_PROGRESS_M,
    fall_tilt_rad: float = FALL_TILT_RAD,
) -> PathResult:
    """Measure a whole path: ``poses`` rows are (x, y, z, roll, pitch, yaw) at times ``t_s``.

    The line starts at ``origin_xy`` (default: the first pose) and points at ``heading_rad``
    (default: the first pose's yaw). The measurement ends at arrival, a fall or a stall,
    whichever comes first, with the same rules as :class:`Odometry`.
    """
    poses = np.asarray(poses, dtype=float).reshape(-1, 6)
    t_s = np.asarray(t_s, dtype=float)
    odo = Odometry(distance_m, stall_window_s=stall_window_s, stall_min_progress_m=stall_min_progress_m,
                   fall_tilt_rad=fall_tilt_rad)
    odo.reset(poses[0], t_s[0], heading_rad=heading_rad, origin_xy=origin_xy)
    for t, pose in zip(t_s[1:], poses[1:]):
        if odo.finished:
            break
        odo.update(t, pose)
    return odo.result(timed_out=not odo.finished)


@dataclass
class Odometry:
    """Incremental trajectory measurement against a straight line (see module doc).

    ``reset(pose, t)`` fixes the line; each ``update(t, pose)`` advances it. Fields:
    ``distance_m`` along the line, ``lateral_deviation_m`` (now, + left),
    ``heading_change_deg`` (+ left), ``arrived`` (reached ``target_distance_m``),
    ``deviation_at_target_m`` (the paper's measure, set on arrival), ``fallen``, ``stalled``.
    """

    target_distance_m: float = DEFAULT_DISTANCE_M
    stall_window_s: float = STALL_WINDOW_S
    stall_min_progress_m: float = STALL_MIN_PROGRESS_M
    fall_tilt_rad: float = FALL_TILT_RAD
    distance_m: float = 0.0
    lateral_deviation_m: float = 0.0
    heading_change_deg: float = 0.0
    arrived: bool = False
    deviation_at_target_m: float | None = None
    fallen: bool = False
    stalled: bool = False
    time_s: float = 0.0
    arrival_time_s: float | None = None
    _origin: tuple[float, float] = (0.0, 0.0)
    _heading: float = 0.0
    _yaw: float = 0.0
    _t0: float = 0.0
    _last: tuple[float, float] = (0.0, 0.0)
    _window: list[tuple[float, float]] = field(default_factory=list)

    def reset(self, pose, t: float = 0.0, *, heading_rad: float | None = None, origin_xy=None) -> None:
        pose = np.asarray(pose, dtype=float)
        self._origin = tuple(pose[:2]) if origin_xy is None else (float(origin_xy[0]), float(origin_xy[1]))
        self._heading = float(pose[5]) if heading_rad is None else float(heading_rad)
        self._yaw = self._heading
        self._t0 = float(t)
        self.arrived = self.fallen = self.stalled = False
        self.deviation_at_target_m = self.arrival_time_s = None
        self.heading_change_deg = 0.0
        self._window = []
        self.distance_m = self.lateral_deviation_m = 0.0
        self.time_s = 0.0
        self._set_position(pose)
        self._last = (self.distance_m, self.lateral_deviation_m)
        self._window.append((float(t), self.distance_m))

    def _set_position(self, pose: np.ndarray) -> None:
        along, lateral = to_line_frame(pose[:2], self._origin, self._heading)
        self.distance_m, self.lateral_deviation_m = float(along[0]), float(lateral[0])

    @property
    def finished(self) -> bool:
        return self.arrived or self.fallen or self.stalled

    def update(self, t: float, pose) -> None:
        pose = np.asarray(pose, dtype=float)
        if pose.shape != (6,) or not np.all(np.isfinite(pose)):
            return  # a backend without a pose (or a broken one) leaves the odometry as it was
        t = float(t)
        self.time_s = t - self._t0
        previous = self._last
        self._set_position(pose)
        # Unwrapped heading: add the shortest turn since the last pose.
        step = (pose[5] - self._yaw + math.pi) % (2 * math.pi) - math.pi
        self._yaw += step
        self.heading_change_deg = math.degrees(self._yaw - self._heading)
        self._last = (self.distance_m, self.lateral_deviation_m)
        if self.finished:
            return
        if self.distance_m >= self.target_distance_m:
            self.arrived = True
            self.arrival_time_s = self.time_s
            self.deviation_at_target_m = deviation_at_distance(
                [previous[0], self.distance_m], [previous[1], self.lateral_deviation_m], self.target_distance_m
            )
            return
        if max(abs(pose[3]), abs(pose[4])) > self.fall_tilt_rad:
            self.fallen = True
            return
        self._window.append((t, self.distance_m))
        while len(self._window) > 1 and self._window[1][0] <= t - self.stall_window_s:
            self._window.pop(0)
        t_first, d_first = self._window[0]
        if t - t_first >= self.stall_window_s and self.distance_m - d_first < self.stall_min_progress_m:
            self.stalled = True

    @property
    def outcome(self) -> str:
        if self.arrived:
            return "arrived"
        if self.fallen:
            return "fell"
        return "stalled" if self.stalled else "walking"

    def result(self, timed_out: bool = False) -> PathResult:
        """The outcome so far; ``timed_out`` marks a walk cut off before it finished."""
        time_s = self.arrival_time_s if self.arrived else self.time_s
        distance = self.target_distance_m if self.arrived else self.distance_m
        return PathResult(
            outcome="timeout" if timed_out and not self.finished else self.outcome,
            arrived=self.arrived,
            lateral_deviation_m=self.deviation_at_target_m,
            distance_m=distance,
            final_lateral_m=self.lateral_deviation_m,
            heading_change_deg=self.heading_change_deg,
            mean_speed_m_s=distance / time_s if time_s else 0.0,
            time_s=time_s,
            target_distance_m=self.target_distance_m,
        )

    def to_dict(self) -> dict:
        """JSON-ready public fields for telemetry frames."""
        return {
            "distance_m": self.distance_m,
            "lateral_deviation_m": self.lateral_deviation_m,
            "heading_change_deg": self.heading_change_deg,
            "arrived": self.arrived,
            "deviation_at_target_m": self.deviation_at_target_m,
            "target_distance_m": self.target_distance_m,
            "outcome": self.outcome,
            "time_s": self.time_s,
        }

"""One walking trial: controller + simulator, no server (amosii.md §9; paper §IV).

A trial warms the controller up offline until its CPGs, sawtooth and delay lines are
periodic (server.warmup, amosii.md §10), stands the seeded robot at the
origin, lets it walk ``settle_s`` so the jump from standing into the gait is over, then
measures its path against the tape line: the nominal +x direction through the point where
the measurement starts. The robot's own heading error (the seeded perturbation) is part of
what is measured, as it was on the paper's tape.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields

from controller import DRIVES, LEGS, LocomotionController
from controller.cpg import validate_period
from server.backends.base import LegDamage
from server.backends.physical_spec import AMOSII
from server.backends.simulation import ENGINES, PerturbationSpec, open_sim_robot, resolve_timing
from server.trajectory import Odometry
from server.warmup import WARMUP_UPDATES, warm_up

#: Numerics of the simulated robot a trial may override (the physics itself: ``physics``).
SIM_OPTIONS = ("control_dt_s", "physics_dt_s", "solver_iterations")
#: The range of every numeric setting (docs/api.md, "Trial settings"): wide enough for any
#: real experiment, narrow enough that every trial ends in bounded time and memory.
RANGES: dict[str, tuple[float, float]] = {
    "distance_m": (0.001, 100.0),
    "max_time_s": (0.1, 3600.0),
    "warmup_updates": (0, 100_000),
    "settle_s": (0.0, 60.0),
    "tau_l": (0, 1000),
    "path_every": (1, 10_000),
    "control_dt_s": (0.001, 1.0),
    "physics_dt_s": (0.0001, 0.05),
    "solver_iterations": (1, 10_000),
}
WHOLE_NUMBERS = ("warmup_updates", "tau_l", "path_every", "solver_iterations")


@dataclass(frozen=True)
class TrialSettings:
    """What one trial runs. ``periods`` per CPG (None = chaos); ``synchronized`` per client
    (CPG 1..n-1; a synchronized client follows the master whatever its own period);
    ``damage`` maps legs to a :class:`LegDamage` mode."""

    n_cpgs: int = 3
    periods: tuple[int | None, ...] = (4, 4, 4)
    synchronized: tuple[bool, ...] = (True, True)
    damage: tuple[tuple[str, str], ...] = ()
    distance_m: float = 2.0
    max_time_s: float = 300.0
    drive: str = "forward"
    warmup_updates: int = WARMUP_UPDATES
    settle_s: float = 2.0
    perturbation: PerturbationSpec | None = PerturbationSpec()
    sim: tuple[tuple[str, float], ...] = ()
    """Numerics (``SIM_OPTIONS``): physics step, solver iterations; the engine's defaults otherwise."""
    engine: str = ENGINES[0]
    """The physics engine (server.backends.simulation.ENGINES)."""
    physics: tuple[tuple[str, float | str], ...] = ()
    """Overrides of the physical model, dotted names of ``PhysicalSpec`` (``servo.torque_cap_nm``)."""
    tau_l: int | None = None
    """Contralateral delay τL (updates) for the controller; None = the controller's default (90)."""
    path_every: int = 10
    """Keep every n-th pose of the path (the measurement itself uses every update)."""

    def __post_init__(self) -> None:
        _check(self.n_cpgs in (1, 3, 6), "n_cpgs", "must be 1, 3 or 6")
        _check(len(self.periods) == self.n_cpgs, "periods", f"needs {self.n_cpgs} values (one per CPG)")
        for p in self.periods:
            try:
                validate_period(p)
            except (ValueError, TypeError) as exc:
                raise ValueError(f"periods: {exc}") from None
        _check(len(self.synchronized) == self.n_cpgs - 1, "synchronized", f"needs {self.n_cpgs - 1} values (one per client)")
        _check(all(isinstance(s, bool) for s in self.synchronized), "synchronized", "values must be true or false")
        for leg, mode in self.damage:
            _check(leg in LEGS, "damage", f"unknown leg {leg!r} (legs: {', '.join(LEGS)})")
            _check(mode in {m.value for m in LegDamage}, "damage", f"unknown mode {mode!r} for {leg}")
        _check(self.drive in DRIVES, "drive", f"must be one of {', '.join(DRIVES)}")
        numbers = {name: getattr(self, name) for name in RANGES if name in self.__dataclass_fields__}
        for key, value in self.sim:
            _check(key in SIM_OPTIONS, "sim", f"unknown option {key!r} (options: {', '.join(SIM_OPTIONS)})")
            numbers[key] = value
        for name, value in numbers.items():
            if name == "tau_l" and value is None:
                continue
            lo, hi = RANGES[name]
            whole = name in WHOLE_NUMBERS
            label = name if name in self.__dataclass_fields__ else f"sim: {name}"
            _check(isinstance(value, int if whole else (int, float)) and not isinstance(value, bool)
                   and math.isfinite(value) and lo <= value <= hi,
                   label, f"must be a {'whole ' if whole else ''}number from {lo:g} to {hi:g}, got {value!r}")
        sim = dict(self.sim)
        if "physics_dt_s" in sim:
            try:
                resolve_timing(sim.get("control_dt_s", 0.05), sim["physics_dt_s"], sim["physics_dt_s"])
            except ValueError as exc:
                raise ValueError(f"sim: {exc}") from None
        _check(self.engine in ENGINES, "engine", f"must be one of {', '.join(ENGINES)}")
        self.physical_spec()  # ValueError naming the physics field

    def physical_spec(self):
        """The :class:`PhysicalSpec` this trial runs (the default with ``physics`` applied)."""
        return AMOSII.with_overrides(dict(self.physics))

    @classmethod
    def from_dict(cls, data: dict) -> "TrialSettings":
        """Settings from plain JSON-like values; ValueError naming the bad field."""
        if not isinstance(data, dict):
            raise ValueError("settings: must be an object")
        known = {f.name for f in fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise ValueError(f"settings: unknown field(s) {', '.join(sorted(unknown))}")
        kw = dict(data)
        n = kw.get("n_cpgs", 3)
        _check(isinstance(n, int) and not isinstance(n, bool), "n_cpgs", "must be 1, 3 or 6")
        if "periods" in kw:
            _check(isinstance(kw["periods"], (list, tuple)), "periods", "must be a list")
            kw["periods"] = tuple(kw["periods"])
        else:
            kw["periods"] = (4,) * n
        if "synchronized" in kw:
            _check(isinstance(kw["synchronized"], (list, tuple)), "synchronized", "must be a list")
            kw["synchronized"] = tuple(kw["synchronized"])
        else:
            kw["synchronized"] = (True,) * max(n - 1, 0)
        if "damage" in kw:
            damage = kw["damage"] or {}
            _check(isinstance(damage, dict), "damage", "must be an object {leg: mode}")
            kw["damage"] = tuple(sorted(damage.items()))
        for name in ("sim", "physics"):
            if name in kw:
                _check(isinstance(kw[name], dict), name, "must be an object")
                kw[name] = tuple(sorted(kw[name].items()))
        if "perturbation" in kw and kw["perturbation"] is not None:
            _check(isinstance(kw["perturbation"], dict), "perturbation", "must be an object or null")
            try:
                kw["perturbation"] = PerturbationSpec(**kw["perturbation"])
            except TypeError as exc:
                raise ValueError(f"perturbation: {exc}") from None
        return cls(**kw)

    def to_dict(self) -> dict:
        out = asdict(self)
        out["periods"] = list(self.periods)
        out["synchronized"] = list(self.synchronized)
        out["damage"] = dict(self.damage)
        out["sim"] = dict(self.sim)
        out["physics"] = dict(self.physics)
        return out


def _check(ok: bool, name: str, message: str) -> None:
    if not ok:
        raise ValueError(f"{name}: {message}")


@dataclass
class TrialResult:
    """What one trial measured (server.trajectory.PathResult plus the path)."""

    seed: int
    outcome: str
    arrived: bool
    lateral_deviation_m: float | None
    distance_m: float
    heading_change_deg: float
    mean_speed_m_s: float
    time_s: float
    final_lateral_m: float
    path: list[list[float]] = field(default_factory=list)
    """[along, lateral] in m, in the tape frame (x along the line, y to its left)."""

    def to_dict(self) -> dict:
        return asdict(self)


def build_controller(settings: TrialSettings) -> LocomotionController:
    extra = {} if settings.tau_l is None else {"tau_l": settings.tau_l}
    ctrl = LocomotionController(n_cpgs=settings.n_cpgs, period=settings.periods[0], **extra)
    for i, period in enumerate(settings.periods):
        ctrl.set_period(i, period)
    for i, sync in enumerate(settings.synchronized, start=1):
        ctrl.set_synchronized(i, sync)
    ctrl.set_drive(settings.drive)
    return ctrl


def run_trial(settings: TrialSettings, seed: int) -> TrialResult:
    """Run one seeded trial (see module doc); deterministic for (settings, seed)."""
    ctrl = build_controller(settings)
    warm_up(ctrl, settings.warmup_updates)
    robot = open_sim_robot(settings.engine, seed=seed, perturbation=settings.perturbation,
                           physics=settings.physical_spec(), **dict(settings.sim))
    try:
        for leg, mode in settings.damage:
            robot.set_damage(leg, LegDamage(mode))
        obs = robot.reset(seed)
        for _ in range(int(round(settings.settle_s / robot.control_dt_s))):
            obs = robot.apply(ctrl.step())
        odo = Odometry(settings.distance_m)
        odo.reset(obs.pose, obs.t, heading_rad=0.0)
        path = [[0.0, 0.0]]
        t_end = obs.t + settings.max_time_s
        k = 0
        while not odo.finished and obs.t < t_end - 1e-9:
            obs = robot.apply(ctrl.step())
            odo.update(obs.t, obs.pose)
            k += 1
            if k % settings.path_every == 0 or odo.finished:
                path.append([round(odo.distance_m, 4), round(odo.lateral_deviation_m, 4)])
        res = odo.result(timed_out=not odo.finished)
    finally:
        robot.close()
    return TrialResult(
        seed=seed, outcome=res.outcome, arrived=res.arrived, lateral_deviation_m=res.lateral_deviation_m,
        distance_m=res.distance_m, heading_change_deg=res.heading_change_deg, mean_speed_m_s=res.mean_speed_m_s,
        time_s=res.time_s, final_lateral_m=res.final_lateral_m, path=path,
    )

"""What every physics engine backend shares: trial perturbations, damage, settling, sensing.

The engines (``sim_pybullet``, ``sim_mujoco``) differ only in how they integrate the one
physical model (``physical_spec``); the commands → servo targets mapping (amosii.md §6), the
three damage modes, the seeded perturbations and the foot-sensor scaling are defined here
once, so the same seed means the same robot in every engine.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from controller.layout import CTR, FTI, LEGS, N_MOTORS, TC, commands_to_joint_angles, standing_commands
from server.backends.base import LegDamage
from server.backends.physical_spec import AMOSII, PhysicalSpec

#: The engines a simulated robot can run on; the first is the default everywhere.
ENGINES: tuple[str, ...] = ("pybullet", "mujoco")
#: Pose a ``lifted`` leg is held in: TC centred, femur fully raised, tibia about
#: horizontal, so the foot is about 0.1 m above the ground in every gait.
LIFTED_POSE_RAD = (0.0, math.radians(-75.0), math.radians(80.0))
#: Time the robot stands still in ``reset`` to settle onto its feet.
SETTLE_S = 0.5


@dataclass(frozen=True)
class PerturbationSpec:
    """How much seeded trial-to-trial variation a simulated robot's ``reset`` draws.

    Each trial's robot starts with a small heading error against the nominal +x direction
    (the paper's tape line), walks on a floor whose friction differs by up to
    ``friction_rel`` (uniform), and has servo calibration errors (a fixed angle offset per
    leg joint, normal with ``joint_offset_std_deg``) that make it slightly asymmetric.
    """

    yaw_std_deg: float = 1.0
    friction_rel: float = 0.1
    joint_offset_std_deg: float = 0.5


@dataclass(frozen=True)
class Perturbation:
    """One drawn perturbation (see :class:`PerturbationSpec`)."""

    yaw_rad: float = 0.0
    friction_scale: float = 1.0
    joint_offset_rad: tuple[float, ...] = field(default=(0.0,) * 18)

    @classmethod
    def draw(cls, spec: PerturbationSpec | None, seed: int) -> "Perturbation":
        if spec is None:
            return cls()
        rng = np.random.default_rng(seed)
        return cls(
            yaw_rad=math.radians(float(rng.normal(0.0, spec.yaw_std_deg))),
            friction_scale=float(1.0 + rng.uniform(-spec.friction_rel, spec.friction_rel)),
            joint_offset_rad=tuple(np.radians(rng.normal(0.0, spec.joint_offset_std_deg, 18)).tolist()),
        )

    @property
    def offsets(self) -> np.ndarray:
        """The 19 servo offsets (the backbone has none), rad."""
        return np.concatenate([np.asarray(self.joint_offset_rad), [0.0]])


def resolve_timing(control_dt_s: float, physics_dt_s: float | None, default_dt_s: float) -> tuple[float, int]:
    """(physics step, steps per controller update). None picks the largest step up to the
    engine's default that divides the control period, so any control rate works; a given
    step must divide it. ValueError naming the field otherwise."""
    if not (isinstance(control_dt_s, int | float) and math.isfinite(control_dt_s) and control_dt_s > 0):
        raise ValueError("control_dt_s: must be positive")
    if physics_dt_s is None:
        physics_dt_s = control_dt_s / math.ceil(control_dt_s / default_dt_s - 1e-9)
    if not (isinstance(physics_dt_s, int | float) and math.isfinite(physics_dt_s) and physics_dt_s > 0):
        raise ValueError("physics_dt_s: must be positive")
    substeps = control_dt_s / physics_dt_s
    if abs(substeps - round(substeps)) > 1e-6 or round(substeps) < 1:
        raise ValueError("physics_dt_s: control_dt_s must be a whole multiple of it")
    return float(physics_dt_s), int(round(substeps))


def check_solver_iterations(value: int) -> int:
    if not (isinstance(value, int) and not isinstance(value, bool) and value >= 1):
        raise ValueError("solver_iterations: must be a whole number >= 1")
    return value


class ServoTargets:
    """The servo side every engine shares: commands → 19 targets, damage, offsets.

    ``update(commands)`` returns the targets and which joints are powered for one controller
    update; ``damage`` is changed live with :meth:`set_damage`.
    """

    def __init__(self) -> None:
        self.damage: dict[str, LegDamage] = {}
        self.stance_rad = commands_to_joint_angles(standing_commands())
        self.offsets = np.zeros(N_MOTORS)
        self.targets = self.stance_rad.copy()

    def set_damage(self, leg: str, mode: LegDamage | str | None) -> None:
        if leg not in LEGS:
            raise ValueError(f"leg must be one of {', '.join(LEGS)}, got {leg!r}")
        if mode is None:
            self.damage.pop(leg, None)
        else:
            self.damage[leg] = LegDamage(mode)

    def update(self, commands: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Targets (rad, clipped to the joint ranges, never NaN) and the powered mask."""
        u = np.asarray(commands, dtype=float)
        if u.shape != (N_MOTORS,):
            raise ValueError(f"commands must have {N_MOTORS} values, got shape {u.shape}")
        targets = commands_to_joint_angles(u) + self.offsets
        powered = np.ones(N_MOTORS, dtype=bool)
        for leg, mode in self.damage.items():
            i = LEGS.index(leg)
            tc, ctr, fti = TC.start + i, CTR.start + i, FTI.start + i
            if mode is LegDamage.CTR_LOCKED:
                targets[ctr] = self.stance_rad[ctr] + self.offsets[ctr]
            elif mode is LegDamage.LIFTED:
                targets[[tc, ctr, fti]] = LIFTED_POSE_RAD
            else:
                powered[[tc, ctr, fti]] = False
        self.targets = targets
        return targets, powered


def servo_arrays(spec: PhysicalSpec) -> dict[str, np.ndarray]:
    """Per-motor servo constants (19, controller order; the backbone last) from the spec."""
    leg, bb = spec.servo, spec.backbone_servo
    pick = lambda a, b: np.array([a] * 18 + [b], dtype=float)  # noqa: E731
    return {
        "stiffness": pick(leg.stiffness_nm_per_rad, bb.stiffness_nm_per_rad),
        "torque_cap": pick(leg.torque_cap_nm, bb.torque_cap_nm),
        "damping": pick(leg.damping_nm_s_per_rad, bb.damping_nm_s_per_rad),
        "armature": pick(leg.armature_kg_m2, bb.armature_kg_m2),
        "backlash": pick(leg.backlash_rad, bb.backlash_rad),
    }


def foot_sensor_values(forces_n: np.ndarray, mass_kg: float, gravity_m_s2: float) -> np.ndarray:
    """Foot sensors read 1 at a sixth of the body weight (one foot of six in stance)."""
    return np.clip(forces_n / (mass_kg * gravity_m_s2 / 6.0), 0.0, 1.0)


class SimulatedRobot:
    """What every engine's robot shares: the :class:`server.backends.base.Robot` protocol
    around an engine's physics, the settle after a reset, the servo targets and damage.

    A subclass names its ``engine`` and default numerics (``DEFAULT_PHYSICS_DT_S``,
    ``DEFAULT_SOLVER_ITERATIONS``, the cheapest converged), lists what of the spec it cannot
    model (``UNMODELLED_PHYSICS``, refused when set), builds its world in ``__init__`` after
    this one's, then calls :meth:`reset`; it implements ``_restart`` (the world back to the
    standing posture with ``self.perturbation``), ``_step(commands)``, ``_observe()``,
    ``close()``, ``pose()``, ``foot_compression_m()`` and ``joint_velocities()``.
    """

    name = "sim"
    engine: str
    DEFAULT_PHYSICS_DT_S: float
    DEFAULT_SOLVER_ITERATIONS: int
    UNMODELLED_PHYSICS: tuple[str, ...] = ()
    #: Paused, the simulated world simply does not step: the posture holds by itself.
    needs_stream = False

    def __init__(
        self,
        *,
        control_dt_s: float = 0.05,
        physics_dt_s: float | None = None,
        solver_iterations: int | None = None,
        physics: PhysicalSpec = AMOSII,
        perturbation: PerturbationSpec | None = None,
    ) -> None:
        self.physics_dt_s, self.substeps = resolve_timing(control_dt_s, physics_dt_s, self.DEFAULT_PHYSICS_DT_S)
        self.solver_iterations = check_solver_iterations(
            self.DEFAULT_SOLVER_ITERATIONS if solver_iterations is None else solver_iterations)
        values = physics.to_dict()
        for name in self.UNMODELLED_PHYSICS:
            if values[name]:
                raise ValueError(f"physics: {name} is not modelled by the {self.engine} engine")
        self.control_dt_s = float(control_dt_s)
        self.physics = physics
        self.perturbation_spec = perturbation
        self.perturbation = Perturbation()
        self._servo = servo_arrays(physics)
        self._servos = ServoTargets()

    def reset(self, seed: int | None = None):
        """Back to the origin, standing, with this seed's perturbation; let it settle."""
        if seed is not None:
            self.seed = int(seed)
        self.perturbation = Perturbation.draw(self.perturbation_spec, self.seed)
        self._servos.offsets = self.perturbation.offsets
        self._restart()
        self.t = 0.0
        for _ in range(int(round(SETTLE_S / self.control_dt_s))):
            self._step(standing_commands())
        self.t = 0.0
        return self._observe()

    def apply(self, commands: np.ndarray):
        """One controller update: servo targets from ``commands`` (clipped, NaN → 0)."""
        self._step(commands)
        self.t += self.control_dt_s
        return self._observe()

    def set_damage(self, leg: str, mode: LegDamage | str | None) -> None:
        """Break a leg (``ctr_locked``, ``lifted``, ``unpowered``) or repair it (None), live."""
        self._servos.set_damage(leg, mode)

    @property
    def damage(self) -> dict[str, LegDamage]:
        return dict(self._servos.damage)

    @property
    def joint_targets(self) -> np.ndarray:
        """The 19 servo targets of the last update, rad (after damage and offsets)."""
        return self._servos.targets.copy()

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def engine_class(engine: str) -> type:
    """The robot class of the named engine (the one place that picks an engine)."""
    if engine == "pybullet":
        from server.backends.sim_pybullet import PyBulletRobot

        return PyBulletRobot
    if engine == "mujoco":
        from server.backends.sim_mujoco import MuJoCoRobot

        return MuJoCoRobot
    raise ValueError(f"engine: must be one of {', '.join(ENGINES)}, got {engine!r}")


def open_sim_robot(engine: str = ENGINES[0], **kwargs: Any):
    """A simulated AMOSII on the named engine."""
    return engine_class(engine)(**kwargs)


def default_numerics(engine: str) -> dict[str, float | int]:
    """The engine's default (cheapest converged) physics step and solver iterations."""
    cls = engine_class(engine)
    return {"physics_dt_s": cls.DEFAULT_PHYSICS_DT_S, "solver_iterations": cls.DEFAULT_SOLVER_ITERATIONS}


__all__ = [
    "AMOSII", "ENGINES", "LIFTED_POSE_RAD", "SETTLE_S", "Perturbation", "PerturbationSpec", "PhysicalSpec",
    "SimulatedRobot",
    "ServoTargets", "check_solver_iterations", "resolve_timing", "default_numerics", "engine_class", "foot_sensor_values", "open_sim_robot",
    "servo_arrays",
]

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
        self.powered = np.ones(N_MOTORS, dtype=bool)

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
        self.targets, self.powered = targets, powered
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
    "ServoTargets", "check_solver_iterations", "resolve_timing", "default_numerics", "engine_class", "foot_sensor_values", "open_sim_robot",
    "servo_arrays",
]

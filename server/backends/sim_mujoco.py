"""AMOSII in MuJoCo (amosii.md §6–7): the ``mujoco`` engine of the ``sim`` backend.

The same URDF (``urdf/amosii.urdf``) and the same :class:`PhysicalSpec` as the PyBullet
engine, and the same trial protocol (``simulation``: servo targets and damage, seeded
perturbations, the settle in :meth:`MuJoCoRobot.reset`). This module only says how MuJoCo
integrates the model (physics.md §2, the converged MuJoCo prototype):

- **Servo** τ = clip(k·(q* − q), ±τ_max) − b·q̇: a position actuator (gain k, force range
  ±τ_max) for the saturating part; the back-EMF b·q̇ is the joint's ``damping``, outside
  the saturation, integrated implicitly, so the no-load speed tops out at τ_max / b by
  itself. The armature (reflected rotor inertia) is the joint's ``armature``, which MuJoCo
  models exactly (it adds to the joint's own diagonal of the mass matrix only).
- **Backlash** (when the spec has any) a free hinge after the servo joint on the same axis,
  limited to ± half the play: the servo drives its own side, the link swings freely within
  the play; the measured joint angle is the link's (servo + play).
- **Foot spring** the URDF's slide joint along the tibia with the spec's stiffness and
  damping (spring length 0, fully extended), stopped by its joint range at the travel. The
  slide gets an armature (``FOOT_SLIDE_ARMATURE_KG``), a numerical device rather than a
  physical part: the 29.6 g foot between its spring and the nearly hard floor is the
  model's fastest mode, and without it the walk depends on the step down to fractions of a
  millisecond (physics.md §3.1). It is not free: it slows the foot's own mode (29 → 8 Hz),
  which moves the damaged walks by a few cm.
- **Contact** elliptic friction cone (isotropic for sliding feet, physics.md §3.2) with
  impratio 10 (§3.3), nearly hard (solimp 0.99, 0.99, 0.001; solref 0.02, 1: the compliance
  is the foot spring's, not the contact's), sliding friction only (condim 3, as PyBullet's
  lateral friction). Robot geoms touch the floor only, as in the PyBullet engine (no
  self-collision).
- **Solver** Newton with MuJoCo's tolerance, ``implicitfast`` integrator.

``mujoco`` is an optional dependency (``pip install -e '.[mujoco]'``, 3.3 or later for the
model-editing API used here, tested on 4.1): only this module imports it, and
``simulation.open_sim_robot`` imports this module only for engine "mujoco".
"""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np

from controller.layout import LEGS, MOTOR_NAMES, N_MOTORS
from server.backends.base import Observation
from server.backends.physical_spec import AMOSII, PhysicalSpec
from server.backends.simulation import PerturbationSpec, SimulatedRobot, foot_sensor_values, servo_arrays

URDF_PATH = Path(__file__).resolve().parents[2] / "urdf" / "amosii.urdf"
#: Inertia of each foot's slide joint beyond the foot's mass (not its weight), kg. With the
#: bare foot Fig. 13 S1 moves from −72 cm at 2 ms to −51 cm at 0.5 ms; with 0.2 kg the
#: headline conditions converge at 2.5 ms except the slow healthy P8 (3.0 cm), with 0.4 kg
#: all of them (within 2.6 cm and 2.8°). 0.2 → 0.4 moves Fig. 10 all at 8 by 7 cm
#: (docs/simulation.md, "Convergence").
FOOT_SLIDE_ARMATURE_KG = 0.4
#: Friction impedance ratio of the elliptic cone (physics.md §3.3).
IMPRATIO = 10.0
#: Nearly hard contact: the compliance is the foot spring's, not the floor's (physics.md §2).
HARD_SOLIMP = (0.99, 0.99, 0.001, 0.5, 2.0)
HARD_SOLREF = (0.02, 1.0)
#: The backlash stops harder still: the light links loading them would push 0.99 0.3° past
#: a 0.5° stop while standing; at 0.999, 0.03°.
PLAY_SOLIMP = (0.999, 0.999, 0.001, 0.5, 2.0)
#: Collision bits: robot geoms collide with the floor only.
_ROBOT_BITS, _FLOOR_BITS = 1, 2


def _set_linear(joint, attr: str, value: float) -> None:
    """A joint's linear spring or damper coefficient (a scalar up to MuJoCo 3, the first
    coefficient of a polynomial since)."""
    current = getattr(joint, attr)
    setattr(joint, attr, value if np.ndim(current) == 0 else np.r_[value, np.zeros(np.size(current) - 1)])


def _build_spec(physics: PhysicalSpec, urdf_path: Path, physics_dt_s: float, iterations: int) -> mujoco.MjSpec:
    """The URDF plus what URDF cannot say: free trunk, floor, servos, feet, contact, solver."""
    spec = mujoco.MjSpec.from_file(str(urdf_path))
    spec.compiler.discardvisual = True
    opt = spec.option
    opt.timestep = physics_dt_s
    opt.gravity = (0.0, 0.0, -physics.gravity_m_s2)
    opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    opt.solver = mujoco.mjtSolver.mjSOL_NEWTON
    opt.iterations = iterations
    opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC if physics.contact.cone == "elliptic" else mujoco.mjtCone.mjCONE_PYRAMIDAL
    opt.impratio = IMPRATIO if physics.contact.cone == "elliptic" else 1.0
    spec.worldbody.first_body().add_freejoint(name="trunk_free")
    for geom in spec.geoms:
        geom.contype, geom.conaffinity, geom.condim = _ROBOT_BITS, _FLOOR_BITS, 3
        geom.solimp, geom.solref = HARD_SOLIMP, HARD_SOLREF
    spec.worldbody.add_geom(
        name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=(0, 0, 1), contype=_FLOOR_BITS, conaffinity=_ROBOT_BITS,
        condim=3, solimp=HARD_SOLIMP, solref=HARD_SOLREF,
    )
    servo = servo_arrays(physics)
    for k, name in enumerate(MOTOR_NAMES):
        joint = spec.joint(name)
        _set_linear(joint, "damping", servo["damping"][k])
        joint.armature = servo["armature"][k]
        joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_FALSE  # the actuator's force range is the cap
        if servo["backlash"][k] > 0:
            half = servo["backlash"][k] / 2
            joint.parent.add_joint(name=f"{name}_play", type=mujoco.mjtJoint.mjJNT_HINGE, pos=joint.pos,
                                   axis=joint.axis, range=(-half, half), limited=mujoco.mjtLimited.mjLIMITED_TRUE,
                                   solimp_limit=PLAY_SOLIMP, solref_limit=HARD_SOLREF)
        act = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_position(kp=servo["stiffness"][k])
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = (-servo["torque_cap"][k], servo["torque_cap"][k])
    foot = physics.foot
    for leg in LEGS:
        joint = spec.joint(f"foot_joint_{leg}")
        _set_linear(joint, "stiffness", foot.stiffness_n_per_m)
        _set_linear(joint, "damping", foot.damping_n_s_per_m)
        joint.springref, joint.armature = 0.0, FOOT_SLIDE_ARMATURE_KG
        joint.range = (0.0, foot.travel_m)
    return spec


class MuJoCoRobot(SimulatedRobot):
    """AMOSII in MuJoCo, implementing :class:`server.backends.base.Robot`.

    Keyword arguments (defaults in parentheses), as :class:`~server.backends.sim_pybullet.PyBulletRobot`:

    - ``seed`` (0): seed of the first :meth:`reset`; it only matters with a perturbation.
    - ``control_dt_s`` (0.05): robot time per controller update (20 Hz, amosii.md §10).
    - ``physics_dt_s`` (None): fixed physics step, which must divide ``control_dt_s``; None
      picks the largest that does up to ``DEFAULT_PHYSICS_DT_S``.
    - ``solver_iterations`` (None = ``DEFAULT_SOLVER_ITERATIONS``): Newton iterations per
      step at most.
    - ``physics`` (``AMOSII``): the :class:`PhysicalSpec` to build the robot from.
    - ``perturbation`` (None): a :class:`PerturbationSpec` to draw one per seed, or None.
    """

    engine = "mujoco"
    #: Physics step: the cheapest converged; 5 ms moves Fig. 13 S1 and the healthy P8 walk by
    #: 4 cm against 2.5 ms (docs/simulation.md, "Convergence").
    DEFAULT_PHYSICS_DT_S = 0.0025
    #: Newton iterations per step at most, MuJoCo's default: it stops at MuJoCo's tolerance,
    #: usually after 2–4. Capping it at 3 moved results by up to 42 cm (physics.md §2).
    DEFAULT_SOLVER_ITERATIONS = 100

    def __init__(
        self,
        *,
        seed: int = 0,
        control_dt_s: float = 0.05,
        physics_dt_s: float | None = None,
        solver_iterations: int | None = None,
        physics: PhysicalSpec = AMOSII,
        perturbation: PerturbationSpec | None = None,
        urdf_path: Path = URDF_PATH,
    ) -> None:
        super().__init__(control_dt_s=control_dt_s, physics_dt_s=physics_dt_s, solver_iterations=solver_iterations,
                         physics=physics, perturbation=perturbation)
        self.urdf_path = Path(urdf_path)
        self.model = _build_spec(physics, self.urdf_path, self.physics_dt_s, self.solver_iterations).compile()
        self.data = mujoco.MjData(self.model)
        self._index_model()
        self.reset(seed)

    # --- Robot protocol -------------------------------------------------------------
    def _restart(self) -> None:
        """Back to the origin with this seed's perturbation, standing (§7 posture)."""
        m, d = self.model, self.data
        m.geom_friction[:, 0] = self.physics.contact.friction * self.perturbation.friction_scale
        mujoco.mj_resetData(m, d)
        d.qpos[self._qpos] = self._servos.stance_rad
        yaw = self.perturbation.yaw_rad
        d.qpos[0:7] = (0.0, 0.0, 0.5, math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
        self._place_on_ground()

    def close(self) -> None:
        """Nothing to release (the model lives in this process); kept for the protocol."""

    # --- model --------------------------------------------------------------------------
    def _index_model(self) -> None:
        m = self.model
        joint = lambda name: m.joint(name).id  # noqa: E731
        servo = [joint(n) for n in MOTOR_NAMES]
        self._qpos = m.jnt_qposadr[servo]
        self._dof = m.jnt_dofadr[servo]
        self._actuators = np.array([m.actuator(n).id for n in MOTOR_NAMES])
        # The link's angle is the servo's plus its play, where the spec has backlash.
        self._play_qpos = np.array([m.jnt_qposadr[joint(f"{n}_play")] if self._servo["backlash"][k] > 0 else -1
                                    for k, n in enumerate(MOTOR_NAMES)])
        self._foot_qpos = m.jnt_qposadr[[joint(f"foot_joint_{leg}") for leg in LEGS]]
        self._foot_bodies = np.array([m.body(f"foot_{leg}").id for leg in LEGS])
        self._foot_slot = {int(g): i for i, b in enumerate(self._foot_bodies) for g in np.flatnonzero(m.geom_bodyid == b)}
        self._foot_radius = float(m.geom_size[next(iter(self._foot_slot)), 0])
        self._floor = m.geom("floor").id
        self._trunk = m.body("trunk_centre").id
        self.mass_kg = float(m.body_mass.sum())
        self._unpowered = np.zeros(N_MOTORS, dtype=bool)
        self._wrench = np.zeros(6)

    def _place_on_ground(self) -> None:
        m, d = self.model, self.data
        mujoco.mj_kinematics(m, d)
        lowest = d.xpos[self._foot_bodies, 2].min()
        d.qpos[2] += -lowest + self._foot_radius + 1e-3
        mujoco.mj_forward(m, d)

    # --- stepping -----------------------------------------------------------------------
    def _step(self, commands: np.ndarray) -> None:
        targets, powered = self._servos.update(commands)
        m, d = self.model, self.data
        if not np.array_equal(~powered, self._unpowered):
            # An unpowered servo is limp: no drive and, with the motor open, no back-EMF braking.
            cap = np.where(powered, self._servo["torque_cap"], 0.0)
            m.actuator_forcerange[self._actuators] = np.stack([-cap, cap], axis=1)
            m.dof_damping[self._dof] = np.where(powered, self._servo["damping"], 0.0)
            self._unpowered = ~powered
        d.ctrl[self._actuators] = targets
        mujoco.mj_step(m, d, nstep=self.substeps)

    # --- sensing ------------------------------------------------------------------------
    def pose(self) -> np.ndarray:
        """x, y, z, roll, pitch, yaw of the trunk frame (m, rad, world frame)."""
        d = self.data
        r = d.xmat[self._trunk].reshape(3, 3)
        roll = math.atan2(r[2, 1], r[2, 2])
        pitch = math.asin(max(-1.0, min(1.0, -r[2, 0])))
        yaw = math.atan2(r[1, 0], r[0, 0])
        return np.array([*d.xpos[self._trunk], roll, pitch, yaw])

    def foot_compression_m(self) -> np.ndarray:
        """How far each foot spring is compressed (LEGS order), m."""
        return self.data.qpos[self._foot_qpos].copy()

    def joint_velocities(self) -> np.ndarray:
        """The 19 servo joint speeds, rad/s (the servo side where there is backlash)."""
        return self.data.qvel[self._dof].copy()

    def _joint_angles(self) -> np.ndarray:
        q = self.data.qpos[self._qpos].copy()
        play = self._play_qpos >= 0
        q[play] += self.data.qpos[self._play_qpos[play]]
        return q

    def _observe(self) -> Observation:
        m, d = self.model, self.data
        forces = np.zeros(6)
        for i in range(d.ncon):
            g1, g2 = d.contact.geom[i]
            other = g2 if g1 == self._floor else g1 if g2 == self._floor else None
            slot = self._foot_slot.get(int(other)) if other is not None else None
            if slot is not None:
                mujoco.mj_contactForce(m, d, i, self._wrench)
                forces[slot] += self._wrench[0]
        q = self._joint_angles()
        return Observation(
            t=self.t,
            joints=q[:18],
            joints_measured=True,
            contacts=forces > 0.0,
            contact_forces_n=forces,
            foot_sensors=foot_sensor_values(forces, self.mass_kg, self.physics.gravity_m_s2),
            pose=self.pose(),
            sensors={"BJ_rad": float(q[18])},
        )

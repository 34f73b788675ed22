"""PyBullet simulation of AMOSII version 2 (amosii.md §6–7), the ``sim`` backend.

One :meth:`SimRobot.apply` is one controller update: the 19 commands become servo target
angles (``controller.layout.commands_to_joint_angles``, §6), then the physics runs
``control_dt_s / physics_dt_s`` fixed steps. The servos are PyBullet position motors used
as the original simulator's velocity servos (§7): joint speed = gain × angle error, capped at
6.16 rad/s, torque capped at 19.6 N·m (backbone 3×). (PyBullet's motor is a pure velocity
servo only with ``velocityGain = 1``; with 0 it integrates the error and the legs chatter.)

Default control rate 20 Hz (``control_dt_s = 0.05``). The original simulator ran 10 Hz and
the real robot 20–50 Hz (§7). The gaits come from delays and sawtooth ramps counted in
controller updates (§2, §4), so the rate sets the walking frequency: at 20 Hz a tripod cycle
(36 updates) lasts 1.8 s, close to the real robot's, and the fastest ramp (9 updates ≈ 50° of
TC swing) stays well below the servos' speed limit, so the legs follow their commands.

Importable without the web app: it needs numpy, pybullet and ``controller.layout`` only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pybullet

from controller.layout import (
    CTR,
    FTI,
    LEGS,
    MOTOR_NAMES,
    N_MOTORS,
    TC,
    commands_to_joint_angles,
    standing_commands,
)
from server.backends.base import LegDamage, Observation

URDF_PATH = Path(__file__).resolve().parents[2] / "urdf" / "amosii.urdf"
GRAVITY_M_S2 = 9.81
#: Pose a ``lifted`` leg is held in: TC centred, femur fully raised, tibia about
#: horizontal, so the foot is about 0.1 m above the ground in every gait.
LIFTED_POSE_RAD = (0.0, math.radians(-75.0), math.radians(80.0))
#: Longest physics step chosen automatically: the original simulator's (§7).
MAX_PHYSICS_DT_S = 0.01
#: Time the robot stands still in :meth:`SimRobot.reset` to settle onto its feet.
SETTLE_S = 0.5


@dataclass(frozen=True)
class PerturbationSpec:
    """How much seeded trial-to-trial variation :meth:`SimRobot.reset` draws (issue 3).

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
    def draw(cls, spec: PerturbationSpec, seed: int) -> "Perturbation":
        rng = np.random.default_rng(seed)
        return cls(
            yaw_rad=math.radians(float(rng.normal(0.0, spec.yaw_std_deg))),
            friction_scale=float(1.0 + rng.uniform(-spec.friction_rel, spec.friction_rel)),
            joint_offset_rad=tuple(np.radians(rng.normal(0.0, spec.joint_offset_std_deg, 18)).tolist()),
        )


class SimRobot:
    """AMOSII in PyBullet, implementing :class:`server.backends.base.Robot`.

    Keyword arguments (defaults in parentheses):

    - ``seed`` (0): seed of the first :meth:`reset`; it only matters with a perturbation.
    - ``control_dt_s`` (0.05): robot time per controller update (20 Hz, see module doc).
    - ``physics_dt_s`` (None): fixed physics step; None picks the largest step up to the
      original simulator's 0.01 s (§7) that divides ``control_dt_s`` (0.01 s at 20 Hz).
      Gait speeds agree with 1/240 s within 5 % (docs/simulation.md).
    - ``gui`` (False): open the PyBullet GUI instead of DIRECT.
    - ``friction`` (1.0): Coulomb friction of foot and floor (PyBullet multiplies the two;
      the floor is 1.0, so this is the effective coefficient).
    - ``servo_gain_per_s`` (10.0): servo speed per rad of angle error, 1/s (a 0.1 s time
      constant; calibrated, docs/simulation.md).
    - ``foot_stiffness_n_m`` (1000), ``foot_damping_n_s_m`` (40): the compliant foot
      contact that stands in for the foot spring (docs/simulation.md).
    - ``solver_iterations`` (50), ``joint_solver_iterations`` (1): PyBullet's constraint
      solver (its defaults): iterations per physics step, and inner iterations over the joint
      (servo and limit) rows in each (``numNonContactInnerIterations``). Six stiff servoed
      legs on anchored feet are statically indeterminate, the solver converges slowly, and
      the headings under damage change with these until about 200 × 4 (docs/simulation.md,
      "Solver convergence").
    - ``perturbation`` (None): a :class:`PerturbationSpec` to draw one per seed, or None.
    """

    name = "sim"
    #: Paused, the simulated world simply does not step: the posture holds by itself.
    needs_stream = False

    def __init__(
        self,
        *,
        seed: int = 0,
        control_dt_s: float = 0.05,
        physics_dt_s: float | None = None,
        gui: bool = False,
        friction: float = 1.0,
        servo_gain_per_s: float = 10.0,
        foot_stiffness_n_m: float = 1000.0,
        foot_damping_n_s_m: float = 40.0,
        solver_iterations: int = 50,
        joint_solver_iterations: int = 1,
        perturbation: PerturbationSpec | None = None,
        urdf_path: Path = URDF_PATH,
    ) -> None:
        if not control_dt_s > 0:
            raise ValueError("control_dt_s must be positive")
        if physics_dt_s is None:
            physics_dt_s = control_dt_s / math.ceil(control_dt_s / MAX_PHYSICS_DT_S - 1e-9)
        substeps = control_dt_s / physics_dt_s
        if not physics_dt_s > 0 or abs(substeps - round(substeps)) > 1e-6:
            raise ValueError("control_dt_s must be a positive whole multiple of physics_dt_s")
        if not friction > 0:
            raise ValueError("friction must be positive")
        for name, value in (("solver_iterations", solver_iterations), ("joint_solver_iterations", joint_solver_iterations)):
            if not (isinstance(value, int) and not isinstance(value, bool) and value >= 1):
                raise ValueError(f"{name} must be a whole number >= 1")
        self.control_dt_s = float(control_dt_s)
        self.physics_dt_s = float(physics_dt_s)
        self.substeps = int(round(substeps))
        self.friction = float(friction)
        self.servo_gain_per_s = float(servo_gain_per_s)
        self.foot_stiffness_n_m = float(foot_stiffness_n_m)
        self.foot_damping_n_s_m = float(foot_damping_n_s_m)
        self.solver_iterations = solver_iterations
        self.joint_solver_iterations = joint_solver_iterations
        self.perturbation_spec = perturbation
        self.perturbation = Perturbation()
        self.urdf_path = Path(urdf_path)
        self._client = pybullet.connect(pybullet.GUI if gui else pybullet.DIRECT)
        self._damage: dict[str, LegDamage] = {}
        self.reset(seed)

    # --- Robot protocol -------------------------------------------------------------
    def reset(self, seed: int | None = None) -> Observation:
        """Rebuild the world, stand the robot at the origin and let it settle (§7 posture)."""
        if seed is not None:
            self.seed = int(seed)
        spec = self.perturbation_spec
        self.perturbation = Perturbation.draw(spec, self.seed) if spec is not None else Perturbation()
        c = self._client
        pybullet.resetSimulation(physicsClientId=c)
        pybullet.setGravity(0, 0, -GRAVITY_M_S2, physicsClientId=c)
        pybullet.setPhysicsEngineParameter(
            fixedTimeStep=self.physics_dt_s, numSolverIterations=self.solver_iterations,
            numNonContactInnerIterations=self.joint_solver_iterations,
            deterministicOverlappingPairs=1, physicsClientId=c,
        )
        plane_shape = pybullet.createCollisionShape(pybullet.GEOM_PLANE, physicsClientId=c)
        self._plane = pybullet.createMultiBody(0, plane_shape, physicsClientId=c)
        self._robot = pybullet.loadURDF(
            str(self.urdf_path), [0, 0, 0.5], pybullet.getQuaternionFromEuler([0, 0, self.perturbation.yaw_rad]),
            flags=pybullet.URDF_USE_INERTIA_FROM_FILE, physicsClientId=c,
        )
        self._index_model()
        friction = self.friction * self.perturbation.friction_scale
        pybullet.changeDynamics(self._plane, -1, lateralFriction=1.0, physicsClientId=c)
        for link in range(-1, pybullet.getNumJoints(self._robot, physicsClientId=c)):
            # Friction anchors stop the slow creep of resting contacts (PyBullet's default
            # lets a standing robot slide centimetres and turn degrees in 10 s).
            pybullet.changeDynamics(
                self._robot, link, lateralFriction=friction, frictionAnchor=1, physicsClientId=c
            )
        for link in self._foot_links:
            # The foot spring (§7) as a compliant contact: stiff servos on six legs are
            # statically indeterminate, and without compliance millimetre differences in
            # foot height leave feet hanging in the air during stance. 1000 N/m: as soft
            # as the foot allows (about 2 cm under a tripod) without the tibia touching.
            pybullet.changeDynamics(
                self._robot, link, contactStiffness=self.foot_stiffness_n_m,
                contactDamping=self.foot_damping_n_s_m, physicsClientId=c,
            )
        self._offsets = np.concatenate([np.asarray(self.perturbation.joint_offset_rad), [0.0]])
        self._stance_rad = commands_to_joint_angles(standing_commands())
        for j, q in zip(self._joint_ids, self._stance_rad):
            pybullet.resetJointState(self._robot, j, float(q), physicsClientId=c)
        self._place_on_ground()
        self.t = 0.0
        self._targets = self._stance_rad.copy()
        for _ in range(int(round(SETTLE_S / self.control_dt_s))):
            self._step(standing_commands())
        self.t = 0.0
        return self._observe()

    def apply(self, commands: np.ndarray) -> Observation:
        """One controller update: servo targets from ``commands`` (clipped, NaN → 0)."""
        self._step(commands)
        self.t += self.control_dt_s
        return self._observe()

    def set_damage(self, leg: str, mode: LegDamage | str | None) -> None:
        """Break a leg (``ctr_locked``, ``lifted``, ``unpowered``) or repair it (None), live."""
        if leg not in LEGS:
            raise ValueError(f"leg must be one of {', '.join(LEGS)}, got {leg!r}")
        if mode is None:
            self._damage.pop(leg, None)
        else:
            self._damage[leg] = LegDamage(mode)

    @property
    def damage(self) -> dict[str, LegDamage]:
        return dict(self._damage)

    def close(self) -> None:
        if self._client is not None and pybullet.isConnected(self._client):
            pybullet.disconnect(self._client)
        self._client = None

    # --- model --------------------------------------------------------------------------
    def _index_model(self) -> None:
        c = self._client
        by_name = {}
        links = {}
        for j in range(pybullet.getNumJoints(self._robot, physicsClientId=c)):
            info = pybullet.getJointInfo(self._robot, j, physicsClientId=c)
            by_name[info[1].decode()] = j
            links[info[12].decode()] = j  # a link's index is the index of its parent joint
        self._joint_ids = [by_name[n] for n in MOTOR_NAMES]
        # Servo limits (amosii.md §7) from the URDF: torque here, speed applied by PyBullet.
        self._torque_nm = np.array([pybullet.getJointInfo(self._robot, j, physicsClientId=c)[10] for j in self._joint_ids])
        self._foot_links = [links[f"foot_{leg}"] for leg in LEGS]
        self._foot_slot = {link: i for i, link in enumerate(self._foot_links)}
        total_mass = sum(
            pybullet.getDynamicsInfo(self._robot, link, physicsClientId=c)[0]
            for link in range(-1, pybullet.getNumJoints(self._robot, physicsClientId=c))
        )
        self.mass_kg = total_mass
        # A foot sensor reads 1 at a sixth of the body weight (one foot of six in stance).
        self._foot_full_load_n = total_mass * GRAVITY_M_S2 / 6.0
        inertial = pybullet.getDynamicsInfo(self._robot, -1, physicsClientId=c)
        # PyBullet reports the base's centre-of-mass frame; the pose is the URDF trunk frame.
        self._com_to_link = pybullet.invertTransform(inertial[3], inertial[4])

    def _place_on_ground(self) -> None:
        c = self._client
        lowest = min(
            pybullet.getLinkState(self._robot, link, physicsClientId=c)[0][2] for link in self._foot_links
        )
        pos, orn = pybullet.getBasePositionAndOrientation(self._robot, physicsClientId=c)
        foot_radius = pybullet.getCollisionShapeData(self._robot, self._foot_links[0], physicsClientId=c)[0][3][0]
        pybullet.resetBasePositionAndOrientation(
            self._robot, [pos[0], pos[1], pos[2] - lowest + foot_radius + 1e-3], orn, physicsClientId=c
        )

    # --- stepping -----------------------------------------------------------------------
    def _step(self, commands: np.ndarray) -> None:
        u = np.asarray(commands, dtype=float)
        if u.shape != (N_MOTORS,):
            raise ValueError(f"commands must have {N_MOTORS} values, got shape {u.shape}")
        targets = commands_to_joint_angles(u) + self._offsets
        powered = np.ones(N_MOTORS, dtype=bool)
        for leg, mode in self._damage.items():
            i = LEGS.index(leg)
            tc, ctr, fti = TC.start + i, CTR.start + i, FTI.start + i
            if mode is LegDamage.CTR_LOCKED:
                targets[ctr] = self._stance_rad[ctr] + self._offsets[ctr]
            elif mode is LegDamage.LIFTED:
                targets[[tc, ctr, fti]] = LIFTED_POSE_RAD
            else:
                powered[[tc, ctr, fti]] = False
        self._targets = targets
        c = self._client
        on = np.flatnonzero(powered)
        off = np.flatnonzero(~powered)
        # PyBullet's gain is per physics step; the speed cap is the URDF joints' velocity limit.
        gain = self.servo_gain_per_s * self.physics_dt_s
        pybullet.setJointMotorControlArray(
            self._robot, [self._joint_ids[k] for k in on], pybullet.POSITION_CONTROL,
            targetPositions=targets[on].tolist(), positionGains=[gain] * on.size, velocityGains=[1.0] * on.size,
            forces=self._torque_nm[on].tolist(), physicsClientId=c,
        )
        if off.size:
            pybullet.setJointMotorControlArray(
                self._robot, [self._joint_ids[k] for k in off], pybullet.VELOCITY_CONTROL,
                targetVelocities=[0.0] * off.size, forces=[0.0] * off.size, physicsClientId=c,
            )
        for _ in range(self.substeps):
            pybullet.stepSimulation(physicsClientId=c)

    # --- sensing ------------------------------------------------------------------------
    def pose(self) -> np.ndarray:
        """x, y, z, roll, pitch, yaw of the trunk frame (m, rad, world frame)."""
        c = self._client
        pos, orn = pybullet.getBasePositionAndOrientation(self._robot, physicsClientId=c)
        pos, orn = pybullet.multiplyTransforms(pos, orn, *self._com_to_link)
        return np.array([*pos, *pybullet.getEulerFromQuaternion(orn)])

    def _observe(self) -> Observation:
        c = self._client
        states = pybullet.getJointStates(self._robot, self._joint_ids, physicsClientId=c)
        q = np.array([s[0] for s in states])
        forces = np.zeros(6)
        for point in pybullet.getContactPoints(self._robot, self._plane, physicsClientId=c):
            slot = self._foot_slot.get(point[3])
            if slot is not None:
                forces[slot] += point[9]
        return Observation(
            t=self.t,
            joints=q[:18],
            joints_measured=True,
            contacts=forces > 0.0,
            contact_forces_n=forces,
            foot_sensors=np.clip(forces / self._foot_full_load_n, 0.0, 1.0),
            pose=self.pose(),
            sensors={"BJ_rad": float(q[18])},
        )

    @property
    def physics_client(self) -> int:
        """The PyBullet client id (for benchmarks and debugging views)."""
        return self._client

    @property
    def joint_targets(self) -> np.ndarray:
        """The 19 servo targets of the last update, rad (after damage and offsets)."""
        return self._targets.copy()

    def __enter__(self) -> "SimRobot":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

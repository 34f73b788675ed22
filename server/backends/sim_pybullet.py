"""AMOSII in PyBullet (amosii.md §6–7): the ``pybullet`` engine of the ``sim`` backend.

One :meth:`PyBulletRobot.apply` is one controller update: the 19 commands become servo
targets (``simulation.ServoTargets``, §6), then the physics runs ``control_dt_s /
physics_dt_s`` fixed steps. The physical model is ``physical_spec`` (docs/simulation.md,
"The physical model"); this module only says how PyBullet integrates it:

- **Servo** τ = clip(k·(q* − q), ±τ_max) − b·q̇: the proportional, saturating part is
  PyBullet's explicit PD (``PD_CONTROL`` through its built-in ``pdControlPlugin``, evaluated
  in C++ before every physics step, so no Python runs per step); the back-EMF part b·q̇ is
  the joint's damping (also explicit, applied outside the saturation). PyBullet's own
  constraint-based motors are switched off: stiff velocity constraints on six
  friction-anchored feet made every stance statically indeterminate and the walk depend on
  where the solver stopped (docs/simulation.md, "Why compliant servos").
- **Armature** (rotor inertia reflected through the gears) as extra inertia of the servo's
  child link about the joint axis: PyBullet has no armature. Explicit damping on the light
  leg links is stable only while step · b / inertia stays below about 2; this is what it is
  for (physics.md §6). Unlike true rotor inertia it also resists when the parent turns.
- **Foot spring** a prismatic joint along the tibia driven by the same explicit PD, k and c
  of the spec, against a stiff contact.

Importable without the web app: it needs numpy, pybullet and ``controller.layout`` only.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pybullet

from controller.layout import LEGS, MOTOR_NAMES, N_MOTORS
from server.backends.base import Observation
from server.backends.physical_spec import AMOSII, PhysicalSpec
from server.backends.simulation import PerturbationSpec, SimulatedRobot, foot_sensor_values

URDF_PATH = Path(__file__).resolve().parents[2] / "urdf" / "amosii.urdf"
#: Joint axis in the child link's frame, as generated (urdf/generate.py): TC about z,
#: CTr and FTi about x, the backbone about y. Index into the inertia diagonal.
_AXIS_BY_PREFIX = {"T": 2, "C": 0, "F": 0, "B": 1}


class PyBulletRobot(SimulatedRobot):
    """AMOSII in PyBullet, implementing :class:`server.backends.base.Robot`.

    Keyword arguments (defaults in parentheses):

    - ``seed`` (0): seed of the first :meth:`reset`; it only matters with a perturbation.
    - ``control_dt_s`` (0.05): robot time per controller update (20 Hz, amosii.md §10).
    - ``physics_dt_s`` (None): fixed physics step, which must divide ``control_dt_s``; None
      picks the largest that does up to ``DEFAULT_PHYSICS_DT_S``.
    - ``solver_iterations`` (None = ``DEFAULT_SOLVER_ITERATIONS``): constraint solver
      iterations per step.
    - ``physics`` (``AMOSII``): the :class:`PhysicalSpec` to build the robot from.
    - ``perturbation`` (None): a :class:`PerturbationSpec` to draw one per seed, or None.
    - ``gui`` (False): open the PyBullet GUI instead of DIRECT.
    """

    engine = "pybullet"
    #: The largest physics step at which the walk is converged: 2.5 ms is stable and
    #: converged but for Fig. 13 S2 (5/4/6), which moved 14 cm when the step halved; 5 ms
    #: blows up (docs/simulation.md, "Convergence").
    DEFAULT_PHYSICS_DT_S = 0.002
    #: Constraint solver iterations per step (contacts and joint limits only: the servos
    #: and the foot springs are forces, not constraints).
    DEFAULT_SOLVER_ITERATIONS = 20
    #: Parts of the physical spec this engine cannot model (it refuses them when set).
    UNMODELLED_PHYSICS = ("servo.backlash_rad",)

    def __init__(
        self,
        *,
        seed: int = 0,
        control_dt_s: float = 0.05,
        physics_dt_s: float | None = None,
        solver_iterations: int | None = None,
        physics: PhysicalSpec = AMOSII,
        perturbation: PerturbationSpec | None = None,
        gui: bool = False,
        urdf_path: Path = URDF_PATH,
    ) -> None:
        super().__init__(control_dt_s=control_dt_s, physics_dt_s=physics_dt_s, solver_iterations=solver_iterations,
                         physics=physics, perturbation=perturbation)
        self.urdf_path = Path(urdf_path)
        self._client = pybullet.connect(pybullet.GUI if gui else pybullet.DIRECT)
        if pybullet.loadPlugin("pdControlPlugin", physicsClientId=self._client) < 0:
            raise RuntimeError("PyBullet's pdControlPlugin is missing: the servo model needs it")
        self.reset(seed)

    # --- Robot protocol -------------------------------------------------------------
    def _restart(self) -> None:
        """Rebuild the world and stand the robot at the origin (§7 posture)."""
        c = self._client
        pybullet.resetSimulation(physicsClientId=c)
        pybullet.setGravity(0, 0, -self.physics.gravity_m_s2, physicsClientId=c)
        pybullet.setPhysicsEngineParameter(
            fixedTimeStep=self.physics_dt_s, numSolverIterations=self.solver_iterations,
            # Bullet's implicit cone couples the two friction rows of a contact (a circular
            # cone); without it each row is clipped alone, a box that is 41 % wider diagonally.
            enableConeFriction=int(self.physics.contact.cone == "elliptic"),
            deterministicOverlappingPairs=1, physicsClientId=c,
        )
        plane_shape = pybullet.createCollisionShape(pybullet.GEOM_PLANE, physicsClientId=c)
        self._plane = pybullet.createMultiBody(0, plane_shape, physicsClientId=c)
        self._robot = pybullet.loadURDF(
            str(self.urdf_path), [0, 0, 0.5], pybullet.getQuaternionFromEuler([0, 0, self.perturbation.yaw_rad]),
            flags=pybullet.URDF_USE_INERTIA_FROM_FILE, physicsClientId=c,
        )
        self._index_model()
        self._build_actuators()
        friction = self.physics.contact.friction * self.perturbation.friction_scale
        pybullet.changeDynamics(self._plane, -1, lateralFriction=1.0, physicsClientId=c)
        for link in range(-1, pybullet.getNumJoints(self._robot, physicsClientId=c)):
            # PyBullet multiplies the two frictions: the floor is 1, so this is the coefficient.
            # No friction anchors: their per-step position springs made the damaged walk
            # depend on the physics step (docs/simulation.md, "Convergence").
            pybullet.changeDynamics(self._robot, link, lateralFriction=friction, physicsClientId=c)
        for j, q in zip(self._joint_ids, self._servos.stance_rad):
            pybullet.resetJointState(self._robot, j, float(q), physicsClientId=c)
        self._place_on_ground()

    def close(self) -> None:
        if self._client is not None and pybullet.isConnected(self._client):
            pybullet.disconnect(self._client)
        self._client = None

    # --- model --------------------------------------------------------------------------
    def _index_model(self) -> None:
        c = self._client
        by_name, links = {}, {}
        for j in range(pybullet.getNumJoints(self._robot, physicsClientId=c)):
            info = pybullet.getJointInfo(self._robot, j, physicsClientId=c)
            by_name[info[1].decode()] = j
            links[info[12].decode()] = j  # a link's index is the index of its parent joint
        self._joint_ids = [by_name[n] for n in MOTOR_NAMES]
        self._foot_joint_ids = [by_name[f"foot_joint_{leg}"] for leg in LEGS]
        self._foot_links = [links[f"foot_{leg}"] for leg in LEGS]
        self._foot_slot = {link: i for i, link in enumerate(self._foot_links)}
        self.mass_kg = sum(
            pybullet.getDynamicsInfo(self._robot, link, physicsClientId=c)[0]
            for link in range(-1, pybullet.getNumJoints(self._robot, physicsClientId=c))
        )
        inertial = pybullet.getDynamicsInfo(self._robot, -1, physicsClientId=c)
        # PyBullet reports the base's centre-of-mass frame; the pose is the URDF trunk frame.
        self._com_to_link = pybullet.invertTransform(inertial[3], inertial[4])

    def _build_actuators(self) -> None:
        """Motors off, armature and back-EMF damping on the servos, spring PD on the feet."""
        c, r = self._client, self._robot
        every = self._joint_ids + self._foot_joint_ids
        pybullet.setJointMotorControlArray(
            r, every, pybullet.VELOCITY_CONTROL, targetVelocities=[0.0] * len(every), forces=[0.0] * len(every),
            physicsClientId=c,
        )
        for k in range(N_MOTORS):
            self._build_rotor(k)
        foot = self.physics.foot
        for j in self._foot_joint_ids:
            pybullet.changeDynamics(r, j, jointDamping=0.0, linearDamping=0.0, angularDamping=0.0, physicsClientId=c)
        n = len(self._foot_joint_ids)
        pybullet.setJointMotorControlArray(
            r, self._foot_joint_ids, pybullet.PD_CONTROL, targetPositions=[0.0] * n, targetVelocities=[0.0] * n,
            positionGains=[foot.stiffness_n_per_m] * n, velocityGains=[foot.damping_n_s_per_m] * n,
            forces=[1e6] * n, physicsClientId=c,
        )
        pybullet.changeDynamics(r, -1, linearDamping=0.0, angularDamping=0.0, physicsClientId=c)
        self._unpowered = np.zeros(N_MOTORS, dtype=bool)

    def _build_rotor(self, k: int) -> None:
        """Servo k's rotor, its armature (reflected inertia) and back-EMF damping: here extra
        inertia of the child link about the joint axis and the joint's damping (module doc)."""
        c, r, j = self._client, self._robot, self._joint_ids[k]
        inertia = list(pybullet.getDynamicsInfo(r, j, physicsClientId=c)[2])
        inertia[_AXIS_BY_PREFIX[MOTOR_NAMES[k][0]]] += self._servo["armature"][k]
        pybullet.changeDynamics(r, j, localInertiaDiagonal=inertia, jointDamping=self._servo["damping"][k],
                                linearDamping=0.0, angularDamping=0.0, physicsClientId=c)

    def _set_back_emf(self, k: int, on: bool) -> None:
        """Servo k's back-EMF braking on (powered) or off (limp)."""
        pybullet.changeDynamics(self._robot, self._joint_ids[k], jointDamping=self._servo["damping"][k] if on else 0.0,
                                physicsClientId=self._client)

    def _place_on_ground(self) -> None:
        c = self._client
        lowest = min(pybullet.getLinkState(self._robot, link, physicsClientId=c)[0][2] for link in self._foot_links)
        pos, orn = pybullet.getBasePositionAndOrientation(self._robot, physicsClientId=c)
        foot_radius = pybullet.getCollisionShapeData(self._robot, self._foot_links[0], physicsClientId=c)[0][3][0]
        pybullet.resetBasePositionAndOrientation(
            self._robot, [pos[0], pos[1], pos[2] - lowest + foot_radius + 1e-3], orn, physicsClientId=c
        )

    # --- stepping -----------------------------------------------------------------------
    def _step(self, commands: np.ndarray) -> None:
        targets, powered = self._servos.update(commands)
        c, r = self._client, self._robot
        if not np.array_equal(~powered, self._unpowered):
            # An unpowered servo is limp: no drive and, with the motor open, no back-EMF braking.
            for k in np.flatnonzero(~powered != self._unpowered):
                self._set_back_emf(k, bool(powered[k]))
            self._unpowered = ~powered
        pybullet.setJointMotorControlArray(
            r, self._joint_ids, pybullet.PD_CONTROL, targetPositions=targets.tolist(),
            targetVelocities=[0.0] * N_MOTORS, positionGains=self._servo["stiffness"].tolist(),
            velocityGains=[0.0] * N_MOTORS, forces=np.where(powered, self._servo["torque_cap"], 0.0).tolist(),
            physicsClientId=c,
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

    def foot_compression_m(self) -> np.ndarray:
        """How far each foot spring is compressed (LEGS order), m."""
        states = pybullet.getJointStates(self._robot, self._foot_joint_ids, physicsClientId=self._client)
        return np.array([s[0] for s in states])

    def joint_velocities(self) -> np.ndarray:
        """The 19 servo joint speeds, rad/s."""
        states = pybullet.getJointStates(self._robot, self._joint_ids, physicsClientId=self._client)
        return np.array([s[1] for s in states])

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
            foot_sensors=foot_sensor_values(forces, self.mass_kg, self.physics.gravity_m_s2),
            pose=self.pose(),
            sensors={"BJ_rad": float(q[18])},
        )

    @property
    def physics_client(self) -> int:
        """The PyBullet client id (for benchmarks and debugging views)."""
        return self._client

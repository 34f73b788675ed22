"""True rotor inertia in PyBullet, probed against the engine's stand-in (docs/simulation.md,
"The two engines side by side").

PyBullet has no joint armature, so its backend adds the spec's armature to each servo's
child link about the joint axis; that also resists when the parent turns (the six coxae add
0.12 kg·m² to the body's yaw). Here the armature is what it is in MuJoCo, joint-space
inertia only: each servo gets a rotor link on its parent, on the joint's axis, with inertia
armature / N² and a gear constraint (PyBullet ``JOINT_GEAR``) turning it N times as fast as
the joint, so it reflects the armature onto the joint and adds only armature / N² to the
parent's rotation. The servo's proportional part stays on the output joint (its
potentiometer is on the output shaft), the back-EMF damping acts on the rotor (b / N² at N
times the speed: b on the joint). The gear rows are constraints the solver iterates with
the contacts, so the solver iterations matter again: run ``--iterations 20,100,200``.
``--foot-armature 0.4`` also gives each foot's slide joint a rotor reflecting that much mass
(what MuJoCo's foot slide has, ``sim_mujoco.FOOT_SLIDE_ARMATURE_KG``).

Prints, per numerics and model, the mean lateral deviation at 2 m and heading over
``--trials`` seeded trials of the damaged conditions (and healthy P4).

    python benchmarks/probe_rotor_armature.py [--trials 3] [--iterations 20,100] [--foot-armature 0.4]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
import xml.etree.ElementTree as ET

import numpy as np
import pybullet

import server.experiments.trial as trial_module
from controller.layout import LEGS, MOTOR_NAMES
from server.backends import sim_pybullet
from server.experiments.runner import conditions_for, run_trials, summarize

#: Rotor turns per joint turn: the rotor's own inertia (armature / N², 2e-6 kg·m²) is all it
#: adds to its parent's rotation.
GEAR_RATIO = 100.0
ROTOR_MASS_KG = 1e-3
CONDITIONS = (("gaits", "P4"), ("fig10", "middle P8"), ("fig13", "S1"), ("fig13", "S2"))


#: The joints that get a rotor: the servos, and the foot slides (used with --foot-armature).
GEARED_JOINTS = (*MOTOR_NAMES, *(f"foot_joint_{leg}" for leg in LEGS))


def rotor_urdf(source) -> str:
    """The URDF with a rotor link and joint beside every geared joint (a temporary file); a
    slide's rotor turns about x (any axis serves: the gear couples angle to travel)."""
    tree = ET.parse(source)
    root = tree.getroot()
    joints = {j.get("name"): j for j in root.findall("joint")}
    for name in GEARED_JOINTS:
        joint = joints[name]
        link = ET.SubElement(root, "link", name=f"rotor_{name}")
        inertial = ET.SubElement(link, "inertial")
        ET.SubElement(inertial, "mass", value=str(ROTOR_MASS_KG))
        ET.SubElement(inertial, "inertia", ixx="1e-6", iyy="1e-6", izz="1e-6", ixy="0", ixz="0", iyz="0")
        rotor = ET.SubElement(root, "joint", name=f"rotor_{name}", type="continuous")
        ET.SubElement(rotor, "parent", link=joint.find("parent").get("link"))
        ET.SubElement(rotor, "child", link=f"rotor_{name}")
        origin = joint.find("origin")
        ET.SubElement(rotor, "origin", xyz=origin.get("xyz"), rpy=origin.get("rpy"))
        ET.SubElement(rotor, "axis", xyz="1 0 0" if joint.get("type") == "prismatic" else joint.find("axis").get("xyz"))
    fd, path = tempfile.mkstemp(prefix="amosii-rotors-", suffix=".urdf")
    os.close(fd)
    tree.write(path)
    return path


class RotorArmatureRobot(sim_pybullet.PyBulletRobot):
    """The PyBullet engine with geared rotors for the armature instead of added link inertia."""

    _urdf: str | None = None
    #: Mass the foot slides' rotors reflect, kg (0: no foot rotors).
    foot_armature_kg = 0.0

    def __init__(self, **kwargs) -> None:
        if RotorArmatureRobot._urdf is None:
            RotorArmatureRobot._urdf = rotor_urdf(sim_pybullet.URDF_PATH)
        super().__init__(urdf_path=RotorArmatureRobot._urdf, **kwargs)

    def _index_model(self) -> None:
        super()._index_model()
        c, r = self._client, self._robot
        names = {pybullet.getJointInfo(r, j, physicsClientId=c)[1].decode(): j
                 for j in range(pybullet.getNumJoints(r, physicsClientId=c))}
        self._rotor_ids = [names[f"rotor_{n}"] for n in MOTOR_NAMES]
        self._foot_rotor_ids = [names[f"rotor_foot_joint_{leg}"] for leg in LEGS]

    def _build_rotor(self, k: int) -> None:
        """Servo k's armature as a geared rotor on the parent, its back-EMF on the rotor."""
        c, r, n = self._client, self._robot, GEAR_RATIO
        joint, rotor = self._joint_ids[k], self._rotor_ids[k]
        pybullet.setJointMotorControl2(r, rotor, pybullet.VELOCITY_CONTROL, targetVelocity=0.0, force=0.0,
                                       physicsClientId=c)
        axis = pybullet.getJointInfo(r, joint, physicsClientId=c)[13]
        inertia = [self._servo["armature"][k] / n**2 / 2] * 3
        inertia[int(np.argmax(np.abs(axis)))] *= 2
        pybullet.changeDynamics(r, joint, linearDamping=0.0, angularDamping=0.0, physicsClientId=c)
        # Separate calls: with maxJointVelocity in the same call PyBullet drops the others.
        pybullet.changeDynamics(r, rotor, localInertiaDiagonal=inertia, linearDamping=0.0, angularDamping=0.0,
                                physicsClientId=c)
        pybullet.changeDynamics(r, rotor, maxJointVelocity=10 * n * self.physics.servo.no_load_speed_rad_s,
                                physicsClientId=c)
        self._set_back_emf(k, True)
        self._gear(rotor, joint, axis)

    def _set_back_emf(self, k: int, on: bool) -> None:
        # b / N² on the rotor turning N times as fast: b on the joint.
        damping = self._servo["damping"][k] / GEAR_RATIO**2 if on else 0.0
        pybullet.changeDynamics(self._robot, self._rotor_ids[k], jointDamping=damping, physicsClientId=self._client)

    def _gear(self, rotor: int, joint: int, axis) -> None:
        """The rotor turns GEAR_RATIO times as far as the joint (rad, or rad per m of a slide)."""
        c = self._client
        gear = pybullet.createConstraint(self._robot, rotor, self._robot, joint, pybullet.JOINT_GEAR, axis, [0, 0, 0],
                                         [0, 0, 0], physicsClientId=c)
        pybullet.changeConstraint(gear, gearRatio=-GEAR_RATIO, maxForce=1e9, erp=0.2, physicsClientId=c)

    def _build_actuators(self) -> None:
        super()._build_actuators()
        c, r = self._client, self._robot
        pybullet.setJointMotorControlArray(r, self._foot_rotor_ids, pybullet.VELOCITY_CONTROL,
                                           targetVelocities=[0.0] * len(LEGS), forces=[0.0] * len(LEGS),
                                           physicsClientId=c)
        if self.foot_armature_kg > 0:
            inertia = self.foot_armature_kg / GEAR_RATIO**2
            for foot, rotor in zip(self._foot_joint_ids, self._foot_rotor_ids):
                pybullet.changeDynamics(r, rotor, localInertiaDiagonal=[inertia, inertia / 2, inertia / 2],
                                        linearDamping=0.0, angularDamping=0.0, physicsClientId=c)
                self._gear(rotor, foot, [1, 0, 0])

    def _restart(self) -> None:
        super()._restart()
        c, r = self._client, self._robot
        for joint, rotor in zip(self._joint_ids + self._foot_joint_ids, self._rotor_ids + self._foot_rotor_ids):
            pybullet.resetJointState(r, rotor, GEAR_RATIO * pybullet.getJointState(r, joint, physicsClientId=c)[0],
                                     physicsClientId=c)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--trials", type=int, default=3)
    parser.add_argument("--iterations", default="20,100", help="solver iterations to run the rotor model at")
    parser.add_argument("--foot-armature", type=float, default=0.0, help="mass the foot slides' rotors reflect, kg")
    args = parser.parse_args()
    RotorArmatureRobot.foot_armature_kg = args.foot_armature
    stock = trial_module.open_sim_robot
    rows = {}
    for model, iterations in [("link inertia", 20)] + [("geared rotor", int(i)) for i in args.iterations.split(",")]:
        trial_module.open_sim_robot = (stock if model == "link inertia"
                                       else lambda engine, **kw: RotorArmatureRobot(**kw))
        conditions = {f"{e} {c}": conditions_for(e, overrides={"sim": {"solver_iterations": iterations}})[c]
                      for e, c in CONDITIONS}
        t0 = time.perf_counter()
        rows[(model, iterations)] = (summarize(run_trials(conditions, args.trials, 0, workers=1)),
                                     time.perf_counter() - t0)
    trial_module.open_sim_robot = stock
    print(f"PyBullet, 2 ms, {args.trials} trials from seed 0, foot armature {args.foot_armature:g} kg in the rotor "
          "model; deviation at 2 m (cm, + left) / heading (°)")
    print("| armature as | solver iterations | " + " | ".join(f"{e} {c}" for e, c in CONDITIONS) + " | wall (s) |")
    print("|---" * (3 + len(CONDITIONS)) + "|")
    for (model, iterations), (summary, wall) in rows.items():
        cells = []
        for e, c in CONDITIONS:
            s = summary[f"{e} {c}"]
            cells.append("did not arrive" if s["deviation_mean_m"] is None else
                         f"{100 * s['deviation_mean_m']:+.1f} / {s['heading_change_mean_deg']:+.0f}")
        print(f"| {model} | {iterations} | " + " | ".join(cells) + f" | {wall:.0f} |")


if __name__ == "__main__":
    main()

"""urdf/amosii.urdf against amosii.md §7: loads in PyBullet and yourdfpy, names, limits,
masses, leg geometry and the joint sign conventions the controller relies on (§6)."""

from __future__ import annotations

import importlib.util
import math
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pybullet
import pytest
import yourdfpy

from controller.layout import LEGS, MOTOR_NAMES, leg_joint_names
from server.backends.physical_spec import AMOSII

ROOT = Path(__file__).resolve().parents[1]
URDF = ROOT / "urdf" / "amosii.urdf"


@pytest.fixture(scope="module")
def model() -> yourdfpy.URDF:
    return yourdfpy.URDF.load(str(URDF))


@pytest.fixture(scope="module")
def bullet():
    client = pybullet.connect(pybullet.DIRECT)
    body = pybullet.loadURDF(str(URDF), flags=pybullet.URDF_USE_INERTIA_FROM_FILE, physicsClientId=client)
    yield client, body
    pybullet.disconnect(client)


def test_committed_urdf_is_the_generators_output():
    spec = importlib.util.spec_from_file_location("urdf_generate", ROOT / "urdf" / "generate.py")
    generate = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = generate  # dataclasses look their module up there
    spec.loader.exec_module(generate)
    assert URDF.read_text() == generate.build_urdf()


def test_the_joints_are_the_motors_and_the_foot_springs(model, bullet):
    feet = {f"foot_joint_{leg}" for leg in LEGS}
    assert set(model.actuated_joint_names) == set(MOTOR_NAMES) | feet
    client, body = bullet
    kinds = {
        pybullet.getJointInfo(body, j, physicsClientId=client)[1].decode(): pybullet.getJointInfo(body, j, physicsClientId=client)
        for j in range(pybullet.getNumJoints(body, physicsClientId=client))
    }
    assert {n for n, info in kinds.items() if info[2] == pybullet.JOINT_REVOLUTE} == set(MOTOR_NAMES)
    assert {n for n, info in kinds.items() if info[2] == pybullet.JOINT_PRISMATIC} == feet
    for name in feet:  # from extended (0) to compressed by the spring's travel
        assert kinds[name][8:10] == pytest.approx((0.0, AMOSII.foot.travel_m))


# Joint limits (deg), torque (N·m) and speed (rad/s) as amosii.md §7 states them.
EXPECTED_LIMITS_DEG = {
    **{f"T{s}{i}": (-70, 70) if i != 1 else (-60, 60) for s in "RL" for i in range(3)},
    **{f"C{s}{i}": (-75, 75) for s in "RL" for i in range(3)},
    **{f"F{s}{i}": (20, 130) for s in "RL" for i in range(3)},
    "BJ": (-45, 45),
}


def test_limits_efforts_and_speeds(bullet):
    client, body = bullet
    seen = set()
    for j in range(pybullet.getNumJoints(body, physicsClientId=client)):
        info = pybullet.getJointInfo(body, j, physicsClientId=client)
        name = info[1].decode()
        if name not in EXPECTED_LIMITS_DEG:
            continue
        seen.add(name)
        lo, hi = EXPECTED_LIMITS_DEG[name]
        assert math.degrees(info[8]) == pytest.approx(lo) and math.degrees(info[9]) == pytest.approx(hi), name
        assert info[10] == pytest.approx(58.8 if name == "BJ" else 19.6), name
        assert info[11] == pytest.approx(6.16), name
    assert seen == set(EXPECTED_LIMITS_DEG)


def test_masses(bullet):
    client, body = bullet
    masses = {
        (pybullet.getJointInfo(body, j, physicsClientId=client)[12].decode() if j >= 0 else "trunk_centre"):
            pybullet.getDynamicsInfo(body, j, physicsClientId=client)[0]
        for j in range(-1, pybullet.getNumJoints(body, physicsClientId=client))
    }
    assert masses["trunk_centre"] + masses["trunk_front"] == pytest.approx(2.2)
    for leg in LEGS:
        for part in ("shoulder", "coxa", "femur", "tibia"):
            assert masses[f"{part}_{leg}"] == pytest.approx(0.141)
        assert masses[f"foot_{leg}"] == pytest.approx(0.0296)
    # amosii.md §7 gives 5.758 kg in total; its part masses add up to 5.7616 kg.
    assert sum(masses.values()) == pytest.approx(5.758, abs=0.005)


def _foot(model: yourdfpy.URDF, leg: str, angles: dict[str, float]) -> np.ndarray:
    cfg = {name: 0.0 for name in model.actuated_joint_names}
    cfg.update(angles)
    model.update_cfg(cfg)
    return model.get_transform(f"foot_{leg}", "trunk_centre")[:3, 3]


def test_zero_pose_and_leg_roots(model):
    """§7: legs straight out sideways in the zero pose; roots at x = 0.175, 0.025, −0.165."""
    reach = 0.035 + 0.045 + 0.035 + 0.06 + 0.100  # root y, shoulder, coxa, femur, tibia to the foot centre
    for leg, x in zip(LEGS, (0.175, 0.025, -0.165) * 2):
        foot = _foot(model, leg, {})
        assert foot == pytest.approx([x, reach if leg[0] == "L" else -reach, 0.0], abs=1e-9)


@pytest.mark.parametrize("leg", LEGS)
def test_joint_signs_match_the_controller(model, leg):
    """§6 via controller.layout: −TC swings forward, −CTr lifts, +FTi flexes the tibia down."""
    tc, ctr, fti = leg_joint_names(leg)
    zero = _foot(model, leg, {})
    assert _foot(model, leg, {tc: -0.3})[0] > zero[0] + 0.05
    assert _foot(model, leg, {ctr: -0.3})[2] > zero[2] + 0.04
    assert _foot(model, leg, {fti: 0.5})[2] < zero[2] - 0.04
    # Mirror symmetry: the same angles put left and right feet at mirrored places.
    angles = {tc: -0.4, ctr: -0.8, fti: 2.2}
    foot = _foot(model, leg, angles)
    twin = "LR"[leg[0] == "L"] + leg[1]
    twin_joints = leg_joint_names(twin)
    mirrored = _foot(model, twin, dict(zip(twin_joints, angles.values())))
    assert foot == pytest.approx(mirrored * np.array([1, -1, 1]), abs=1e-9)


def test_collision_shapes_are_spheres_cylinders_and_boxes():
    tree = ET.parse(URDF)
    kinds = {g.tag for c in tree.iter("collision") for g in c.find("geometry")}
    assert kinds == {"sphere", "cylinder", "box"}

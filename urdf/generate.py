"""Generate ``urdf/amosii.urdf``: AMOSII version 2 as in amosii.md §7, from parameters.

This file is the one place the model is defined; run ``python -m urdf.generate`` after a
change and commit the output. Joint names are the motor names of ``controller.layout``.

Frames (REP 103): x forward, y left, z up, origin at the middle of the trunk. In the zero
pose every leg points straight out sideways, horizontal; the TC axis is vertical, the CTr
and FTi axes are parallel to the body's long axis (§7). The axis signs are chosen so that
``controller.layout.commands_to_joint_angles`` moves the legs the way the controller means
(§6): a negative TC angle swings a leg forward, a negative CTr angle lifts the femur, a
positive FTi angle flexes the tibia down. So, with side s = -1 (right) or +1 (left):
TC axis (0, 0, s), CTr and FTi axes (-s, 0, 0).

Collision shapes are capsules built from a cylinder and two end spheres, because yourdfpy
(used by the viser scene) does not parse ``<capsule>``. The foot spring of the original
simulator is a prismatic joint along the tibia (``foot_joint_<leg>``, 0 = extended, positive
= compressed, up to the spring's travel); its stiffness and damping, like the servos' and the
contact's, are not URDF properties: they live in ``server.backends.physical_spec``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from controller.layout import JOINT_MAX_RAD, JOINT_MIN_RAD, LEGS, MOTOR_NAMES, leg_joint_names, pair_index
from server.backends.physical_spec import AMOSII

OUTPUT = Path(__file__).with_name("amosii.urdf")


@dataclass(frozen=True)
class Segment:
    length_m: float
    radius_m: float
    mass_kg: float


# --- amosii.md §7, AMOSII version 2 at the time of the paper ---------------------------
TRUNK_SIZE_M = (0.43, 0.07, 0.065)
TRUNK_FRONT_LENGTH_M = 0.12  # front part carries the front legs; the rest is the centre part
TRUNK_MASS_KG = 2.2  # split between the two parts by length
#: Leg root x per pair (front, middle, hind) and |y|; roots sit at the trunk's mid-plane.
LEG_ROOT_X_M = (0.175, 0.025, -0.165)
LEG_ROOT_Y_M = 0.035
SHOULDER = Segment(0.045, 0.0172, 0.141)  # fixed to the trunk; radius as the coxa (§7 gives none)
COXA = Segment(0.035, 0.0172, 0.141)
FEMUR = Segment(0.06, 0.0129, 0.141)
TIBIA_LENGTH_M = 0.115  # FTi axis to the bottom of the foot, foot included (§7)
TIBIA = Segment(TIBIA_LENGTH_M - 0.015, 0.013, 0.141)  # up to the foot centre
FOOT_RADIUS_M = 0.015
FOOT_MASS_KG = 0.0296
#: Servo limits as the URDF states them, from the one physical spec (the engines apply the
#: servo model itself; §7's FTi damping of 0.01 is superseded by the servo's back-EMF damping).
LEG_TORQUE_NM = AMOSII.servo.torque_cap_nm
BACKBONE_TORQUE_NM = AMOSII.backbone_servo.torque_cap_nm
SERVO_SPEED_RAD_S = AMOSII.servo.no_load_speed_rad_s
#: The foot spring's stop: travel along the tibia (the spring force needs no effort limit).
FOOT_TRAVEL_M = AMOSII.foot.travel_m
FOOT_JOINT_EFFORT_N = 1000.0
FOOT_JOINT_SPEED_M_S = 10.0

COLOURS = {
    "trunk": (0.20, 0.35, 0.60, 1.0),
    "front": (0.25, 0.45, 0.75, 1.0),
    "shoulder": (0.30, 0.30, 0.30, 1.0),
    "coxa": (0.85, 0.55, 0.10, 1.0),
    "femur": (0.90, 0.75, 0.20, 1.0),
    "tibia": (0.80, 0.80, 0.80, 1.0),
    "foot": (0.10, 0.10, 0.10, 1.0),
}


def _f(x: float) -> str:
    return f"{x:.10g}"


def _vec(*xs: float) -> str:
    return " ".join(_f(x) for x in xs)


def _box_inertia(m: float, sx: float, sy: float, sz: float) -> tuple[float, float, float]:
    return m * (sy**2 + sz**2) / 12, m * (sx**2 + sz**2) / 12, m * (sx**2 + sy**2) / 12


def _inertial(m: float, xyz: tuple[float, float, float], ixx: float, iyy: float, izz: float) -> str:
    return (
        f'    <inertial><origin xyz="{_vec(*xyz)}" rpy="0 0 0"/><mass value="{_f(m)}"/>'
        f'<inertia ixx="{_f(ixx)}" iyy="{_f(iyy)}" izz="{_f(izz)}" ixy="0" ixz="0" iyz="0"/></inertial>\n'
    )


def _material(colour: str) -> str:
    return f'<material name="{colour}"><color rgba="{_vec(*COLOURS[colour])}"/></material>'


def _box_link(name: str, colour: str, centre_x: float, length: float, mass: float) -> str:
    _, sy, sz = TRUNK_SIZE_M
    size = _vec(length, sy, sz)
    xyz = (centre_x, 0.0, 0.0)
    return (
        f'  <link name="{name}">\n'
        + _inertial(mass, xyz, *_box_inertia(mass, length, sy, sz))
        + f'    <visual><origin xyz="{_vec(*xyz)}" rpy="0 0 0"/><geometry><box size="{size}"/></geometry>{_material(colour)}</visual>\n'
        + f'    <collision><origin xyz="{_vec(*xyz)}" rpy="0 0 0"/><geometry><box size="{size}"/></geometry></collision>\n'
        + "  </link>\n"
    )


def _cylinder(radius: float, length: float, side: int) -> str:
    """A cylinder from the link origin ``length`` outwards along y on side ``side``."""
    return (
        f'<origin xyz="{_vec(0, side * length / 2, 0)}" rpy="{_vec(math.pi / 2, 0, 0)}"/>'
        f'<geometry><cylinder radius="{_f(radius)}" length="{_f(length)}"/></geometry>'
    )


def _segment_link(name: str, colour: str, seg: Segment, side: int, foot_radius: float = 0.0) -> str:
    """A segment along the link's y axis (outwards on side ``side``), as a capsule.

    With ``foot_radius`` the segment ends in a foot (a separate link): its collision
    cylinder stops at the foot's surface and has no distal cap, so only the compliant foot
    touches the ground under load, not a stiff end of the tibia.
    """
    m, r, length = seg.mass_kg, seg.radius_m, seg.length_m
    # Solid cylinder about its own axis (here y) and across it.
    i_axis, i_across = m * r**2 / 2, m * (3 * r**2 + length**2) / 12
    caps = (0.0,) if foot_radius else (0.0, side * length)
    spheres = "".join(
        f'    <collision><origin xyz="{_vec(0, y, 0)}" rpy="0 0 0"/><geometry><sphere radius="{_f(r)}"/></geometry></collision>\n'
        for y in caps
    )
    return (
        f'  <link name="{name}">\n'
        + _inertial(m, (0.0, side * length / 2, 0.0), i_across, i_axis, i_across)
        + f"    <visual>{_cylinder(r, length, side)}{_material(colour)}</visual>\n"
        + f"    <collision>{_cylinder(r, length - foot_radius, side)}</collision>\n"
        + spheres
        + "  </link>\n"
    )


def _foot_link(name: str) -> str:
    m, r = FOOT_MASS_KG, FOOT_RADIUS_M
    i = 2 * m * r**2 / 5
    sphere = f'<origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="{_f(r)}"/></geometry>'
    return (
        f'  <link name="{name}">\n'
        + _inertial(m, (0.0, 0.0, 0.0), i, i, i)
        + f"    <visual>{sphere}{_material('foot')}</visual>\n"
        + f"    <collision>{sphere}</collision>\n"
        + "  </link>\n"
    )


def _joint(name: str, kind: str, parent: str, child: str, xyz: tuple[float, float, float],
           axis: tuple[float, float, float] | None = None, limits: tuple[float, float, float] | None = None,
           velocity: float = SERVO_SPEED_RAD_S) -> str:
    out = f'  <joint name="{name}" type="{kind}">\n    <parent link="{parent}"/><child link="{child}"/>\n'
    out += f'    <origin xyz="{_vec(*xyz)}" rpy="0 0 0"/>\n'
    if axis is not None:
        out += f'    <axis xyz="{_vec(*axis)}"/>\n'
    if limits is not None:
        lo, hi, effort = limits
        out += f'    <limit lower="{_f(lo)}" upper="{_f(hi)}" effort="{_f(effort)}" velocity="{_f(velocity)}"/>\n'
        out += '    <dynamics damping="0" friction="0"/>\n'
    return out + "  </joint>\n"


def _limits(joint: str, effort: float) -> tuple[float, float, float]:
    i = MOTOR_NAMES.index(joint)
    return float(JOINT_MIN_RAD[i]), float(JOINT_MAX_RAD[i]), effort


def leg_link_names(leg: str) -> dict[str, str]:
    """Link names of one leg: shoulder, coxa, femur, tibia, foot."""
    return {part: f"{part}_{leg}" for part in ("shoulder", "coxa", "femur", "tibia", "foot")}


def build_urdf() -> str:
    length, _, _ = TRUNK_SIZE_M
    backbone_x = length / 2 - TRUNK_FRONT_LENGTH_M
    centre_length = length - TRUNK_FRONT_LENGTH_M
    front_mass = TRUNK_MASS_KG * TRUNK_FRONT_LENGTH_M / length
    parts = [
        '<?xml version="1.0"?>\n',
        "<!-- Generated by urdf/generate.py from amosii.md §7; edit the generator, not this file. -->\n",
        '<robot name="amosii">\n',
        _box_link("trunk_centre", "trunk", -length / 2 + centre_length / 2, centre_length, TRUNK_MASS_KG - front_mass),
        _box_link("trunk_front", "front", TRUNK_FRONT_LENGTH_M / 2, TRUNK_FRONT_LENGTH_M, front_mass),
        _joint("BJ", "revolute", "trunk_centre", "trunk_front", (backbone_x, 0.0, 0.0), (0, 1, 0),
               _limits("BJ", BACKBONE_TORQUE_NM)),
    ]
    for leg in LEGS:
        side = -1 if leg[0] == "R" else 1
        pair = pair_index(leg)
        parent, root_x = ("trunk_front", LEG_ROOT_X_M[0] - backbone_x) if pair == 0 else ("trunk_centre", LEG_ROOT_X_M[pair])
        tc, ctr, fti = leg_joint_names(leg)
        links = leg_link_names(leg)
        parts += [
            _segment_link(links["shoulder"], "shoulder", SHOULDER, side),
            _joint(f"shoulder_joint_{leg}", "fixed", parent, links["shoulder"], (root_x, side * LEG_ROOT_Y_M, 0.0)),
            _segment_link(links["coxa"], "coxa", COXA, side),
            _joint(tc, "revolute", links["shoulder"], links["coxa"], (0.0, side * SHOULDER.length_m, 0.0),
                   (0, 0, side), _limits(tc, LEG_TORQUE_NM)),
            _segment_link(links["femur"], "femur", FEMUR, side),
            _joint(ctr, "revolute", links["coxa"], links["femur"], (0.0, side * COXA.length_m, 0.0),
                   (-side, 0, 0), _limits(ctr, LEG_TORQUE_NM)),
            _segment_link(links["tibia"], "tibia", TIBIA, side, foot_radius=FOOT_RADIUS_M),
            _joint(fti, "revolute", links["femur"], links["tibia"], (0.0, side * FEMUR.length_m, 0.0),
                   (-side, 0, 0), _limits(fti, LEG_TORQUE_NM)),
            _foot_link(links["foot"]),
            # The foot spring: positive = compressed, towards the knee.
            _joint(f"foot_joint_{leg}", "prismatic", links["tibia"], links["foot"], (0.0, side * TIBIA.length_m, 0.0),
                   (0, -side, 0), (0.0, FOOT_TRAVEL_M, FOOT_JOINT_EFFORT_N), velocity=FOOT_JOINT_SPEED_M_S),
        ]
    parts.append("</robot>\n")
    return "".join(parts)


def total_mass_kg() -> float:
    leg = SHOULDER.mass_kg + COXA.mass_kg + FEMUR.mass_kg + TIBIA.mass_kg + FOOT_MASS_KG
    return TRUNK_MASS_KG + 6 * leg


def main() -> None:
    OUTPUT.write_text(build_urdf())
    print(f"wrote {OUTPUT} ({total_mass_kg():.4f} kg)")


if __name__ == "__main__":
    main()

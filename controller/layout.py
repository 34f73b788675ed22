"""AMOSII body layout as the controller sees it: legs, motor order, joint ranges.

amosii.md §6 (motor order, walking ranges, command units, servo ranges) and §7 (joint
limits). Everything else (URDF, backends, dashboard) takes its names from here.
"""

from __future__ import annotations

import math

import numpy as np

#: Legs in controller order (= the order of the TC, CTr and FTi blocks in MOTOR_NAMES).
#: R0/L0 front, R1/L1 middle, R2/L2 hind (amosii.md, legend).
LEGS: tuple[str, ...] = ("RF", "RM", "RH", "LF", "LM", "LH")
#: The paper's controller names for the same legs.
LEG_CONTROLLER_NAMES: tuple[str, ...] = ("R0", "R1", "R2", "L0", "L1", "L2")

#: The 19 motors in AMOSII order (amosii.md §6).
MOTOR_NAMES: tuple[str, ...] = (
    "TR0", "TR1", "TR2", "TL0", "TL1", "TL2",
    "CR0", "CR1", "CR2", "CL0", "CL1", "CL2",
    "FR0", "FR1", "FR2", "FL0", "FL1", "FL2",
    "BJ",
)
N_MOTORS = len(MOTOR_NAMES)
#: The 18 leg joints (MOTOR_NAMES without the backbone).
LEG_JOINT_NAMES: tuple[str, ...] = MOTOR_NAMES[:18]

#: Index blocks into a motor vector.
TC = slice(0, 6)
CTR = slice(6, 12)
FTI = slice(12, 18)
BJ = 18


def leg_joint_names(leg: str) -> tuple[str, str, str]:
    """(TC, CTr, FTi) motor names of a leg, e.g. RF -> (TR0, CR0, FR0)."""
    i = LEGS.index(leg)
    return MOTOR_NAMES[i], MOTOR_NAMES[6 + i], MOTOR_NAMES[12 + i]


def is_right(leg: str) -> bool:
    return leg[0] == "R"


def pair_index(leg: str) -> int:
    """0 front, 1 middle, 2 hind."""
    return "FMH".index(leg[1])


# --- joint (servo) ranges, degrees (amosii.md §7) -------------------------------------
_TC_LIMIT_DEG = np.array([70.0, 60.0, 70.0, 70.0, 60.0, 70.0])
JOINT_MIN_DEG = np.concatenate([-_TC_LIMIT_DEG, np.full(6, -75.0), np.full(6, 20.0), [-45.0]])
JOINT_MAX_DEG = np.concatenate([_TC_LIMIT_DEG, np.full(6, 75.0), np.full(6, 130.0), [45.0]])
JOINT_MIN_RAD = np.radians(JOINT_MIN_DEG)
JOINT_MAX_RAD = np.radians(JOINT_MAX_DEG)

# --- walking ranges (controller convention, degrees) and command units (amosii.md §6) --
_TC_WALK_DEG = {0: (0.0, 50.0), 1: (-30.0, 20.0), 2: (-60.0, -10.0)}  # front, middle, hind
TC_WALK_LO_DEG = np.array([_TC_WALK_DEG[i % 3][0] for i in range(6)])
TC_WALK_HI_DEG = np.array([_TC_WALK_DEG[i % 3][1] for i in range(6)])
TC_DEG_PER_UNIT = np.array([70.0, 60.0, 70.0, 70.0, 60.0, 70.0])
CTR_WALK_DEG = (45.0, 75.0)
CTR_DEG_PER_UNIT = 75.0
FTI_WALK_DEG = (-130.0, -120.0)
FTI_OFFSET_DEG, FTI_DEG_PER_UNIT = 75.0, 55.0  # u = (deg + 75) / 55

#: Network output ranges the pre-motor signals are rescaled from (amosii.md §6).
TC_NET_RANGE = (-0.91, 0.91)
CTR_NET_RANGE = (-1.0, 0.96)
FTI_NET_RANGE = (-1.0, 1.0)

#: CTr pre-motor value of a leg in stance (held there while its signal falls, §4).
CTR_STANCE = -1.0


def _affine(src: tuple[float, float], lo, hi) -> tuple[np.ndarray, np.ndarray]:
    """Gain and offset of the linear map of the range ``src`` onto [lo, hi]."""
    gain = (np.asarray(hi, float) - lo) / (src[1] - src[0])
    return gain, lo - src[0] * gain


def _command_map() -> tuple[np.ndarray, np.ndarray]:
    """Gain and offset from the 18 pre-motor signals (TC×6, CTr×6, FTi×6) to commands.

    amosii.md §6: linear rescale from the network range to the walking range (degrees,
    controller convention), then to command units.
    """
    tc_g, tc_o = _affine(TC_NET_RANGE, TC_WALK_LO_DEG, TC_WALK_HI_DEG)
    ctr_g, ctr_o = _affine(CTR_NET_RANGE, *CTR_WALK_DEG)
    fti_g, fti_o = _affine(FTI_NET_RANGE, *FTI_WALK_DEG)
    gain = np.concatenate([tc_g / TC_DEG_PER_UNIT, np.full(6, ctr_g / CTR_DEG_PER_UNIT), np.full(6, fti_g / FTI_DEG_PER_UNIT)])
    offset = np.concatenate([tc_o / TC_DEG_PER_UNIT, np.full(6, ctr_o / CTR_DEG_PER_UNIT), np.full(6, (fti_o + FTI_OFFSET_DEG) / FTI_DEG_PER_UNIT)])
    return gain, offset


_GAIN, _OFFSET = _command_map()


def premotor_to_commands(premotor: np.ndarray, out: np.ndarray) -> np.ndarray:
    """Map pre-motor signals, shape (3, 6) = (TC, CTr, FTi) × LEGS, to 19 motor commands.

    Clipped to [-1, 1]; the backbone command is 0 (amosii.md §4, §6).
    """
    np.multiply(_GAIN, premotor.reshape(18), out=out[:18])
    out[:18] += _OFFSET
    out[BJ] = 0.0
    np.clip(out, -1.0, 1.0, out=out)
    return out


def commands_to_joint_angles(u: np.ndarray) -> np.ndarray:
    """Servo target angles (rad, joint frame of urdf/amosii.urdf) for 19 commands.

    amosii.md §6: the simulator sends -u to each servo and a servo's target is
    min + (u + 1)(max - min)/2 of its joint range. The URDF's joint axes are chosen so
    that these angles move the legs the way the controller means: a negative TC angle
    swings a leg forward, a negative CTr angle lifts it, a positive FTi angle flexes the
    tibia down.
    """
    s = -np.clip(np.nan_to_num(u, nan=0.0), -1.0, 1.0)
    return JOINT_MIN_RAD + (s + 1.0) * (JOINT_MAX_RAD - JOINT_MIN_RAD) / 2.0


def joint_angles_to_commands(q: np.ndarray) -> np.ndarray:
    """Inverse of :func:`commands_to_joint_angles` (for showing measured angles as commands)."""
    s = 2.0 * (np.asarray(q) - JOINT_MIN_RAD) / (JOINT_MAX_RAD - JOINT_MIN_RAD) - 1.0
    return -s


#: Standing posture: TC mid-walking range, CTr in stance, FTi at its stance value.
def standing_commands() -> np.ndarray:
    premotor = np.array([np.zeros(6), np.full(6, CTR_STANCE), np.full(6, -1.0)])
    return premotor_to_commands(premotor, np.zeros(N_MOTORS))


DEG = math.pi / 180.0

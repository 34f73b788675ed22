"""Neural locomotion control of AMOSII with multiple chaotic CPGs (Ren, Chen, Manoonpong,
IROS 2012). Pure numpy: no I/O, no physics, no web."""

from .cpg import GAIT_NAMES, MAX_PERIOD, ChaosCPG
from .layout import LEGS, MOTOR_NAMES
from .locomotion import DRIVES, GROUPINGS, LocomotionController

__all__ = [
    "ChaosCPG",
    "LocomotionController",
    "LEGS",
    "MOTOR_NAMES",
    "GAIT_NAMES",
    "GROUPINGS",
    "DRIVES",
    "MAX_PERIOD",
]

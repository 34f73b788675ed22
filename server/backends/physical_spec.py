"""The physical model of the simulated AMOSII beyond its URDF, written down once.

The URDF (``urdf/generate.py``, amosii.md §7) holds the geometry, the masses, the joint axes
and ranges. Everything else a physics engine needs to make that body walk lives here: the
servo (a compliant position servo with back-EMF damping and a torque cap), the foot spring
(a sliding joint along the tibia), the foot–floor contact. Every engine backend
(``server/backends/sim_pybullet.py``, ``sim_mujoco.py``) builds its robot from one
:class:`PhysicalSpec`; docs/simulation.md ("The physical model") explains each choice and
the measurements behind the calibrated ones.

Each field's ``metadata`` names its unit and its source, so the table in the docs and the
``/api/config`` report are generated from this file rather than written twice.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Literal


def _p(default: float, unit: str, source: str) -> Any:
    return field(default=default, metadata={"unit": unit, "source": source})


@dataclass(frozen=True)
class ServoSpec:
    """A joint servo: τ = clip(k·(q* − q), ±τ_max) − b·q̇, with b = τ_max / ω_0.

    The position term is the servo electronics' proportional drive, saturating at the stall
    torque; the velocity term is the motor's back-EMF, outside the saturation as in a DC
    motor, so the no-load speed tops out at ω_0 = τ_max / b (amosii.md §7: 6.16 rad/s) by
    itself, with no speed clamp. The armature is the gear train's reflected rotor inertia.
    """

    stiffness_nm_per_rad: float = _p(
        63.6, "N·m/rad",
        "calibrated on healthy walking: k/b = 20/s, so an unloaded servo closes an error within one 50 ms "
        "controller update; softer (31.8) lags enough that feet touch down in 61 % of the commanded swing "
        "(docs/simulation.md, 'Calibration')")
    torque_cap_nm: float = _p(19.6, "N·m", "amosii.md §7: the original simulator's leg servo limit")
    no_load_speed_rad_s: float = _p(6.16, "rad/s", "amosii.md §7 (0.17 s per 60°, the 2012 servos)")
    armature_kg_m2: float = _p(
        0.02, "kg·m²",
        "calibrated: with it PyBullet's explicit servo damping is stable and converged at a 2 ms step (5 ms "
        "blows up even at 0.1); 0.1 moved the damaged walk with the step (docs/simulation.md, 'Convergence'); "
        "inside the plausible 1e-3 – 1e-1 of physics.md §5")
    backlash_rad: float = _p(0.0, "rad", "not measured on AMOSII; 0 – 1° plausible (physics.md §5)")

    @property
    def damping_nm_s_per_rad(self) -> float:
        """Back-EMF damping b = τ_max / ω_0 (N·m·s/rad)."""
        return self.torque_cap_nm / self.no_load_speed_rad_s

    def scaled(self, factor: float) -> "ServoSpec":
        """The same servo ``factor`` × as strong (stiffness, torque, damping, inertia), same speed."""
        return dataclasses.replace(
            self, stiffness_nm_per_rad=self.stiffness_nm_per_rad * factor, torque_cap_nm=self.torque_cap_nm * factor,
            armature_kg_m2=self.armature_kg_m2 * factor,
        )


@dataclass(frozen=True)
class FootSpec:
    """The foot spring: the foot slides along the tibia against a linear spring-damper,
    from fully extended (0) up to ``travel_m`` compressed, where the tibia's end stops it."""

    stiffness_n_per_m: float = _p(
        1000.0, "N/m",
        "calibrated: as soft as the travel allows (about 2 cm under a tripod's load); amosii.md §7's 350 N/m "
        "would bottom out (docs/simulation.md, 'Calibration')")
    damping_n_s_per_m: float = _p(
        10.0, "N·s/m",
        "calibrated: about critical damping of the 29.6 g foot on its spring (ζ 0.9), no bouncing in stance")
    travel_m: float = _p(0.03, "m", "calibrated: twice the foot radius, the tripod's compression with margin")


@dataclass(frozen=True)
class ContactSpec:
    """Foot (and body) against the floor."""

    friction: float = _p(1.0, "", "calibrated: rubber foot on the lab floor, not measured (physics.md §4: 0.6 – 1.5)")
    cone: Literal["elliptic", "pyramidal"] = field(
        default="elliptic",
        metadata={"unit": "", "source": "physics.md §3.2: the pyramidal cone is anisotropic for sliding feet"})


@dataclass(frozen=True)
class PhysicalSpec:
    """Everything beyond the URDF that makes the simulated AMOSII (see module doc)."""

    servo: ServoSpec = field(default_factory=ServoSpec)
    backbone_servo_factor: float = _p(3.0, "", "amosii.md §7: the backbone servo is 3× the leg servos")
    foot: FootSpec = field(default_factory=FootSpec)
    contact: ContactSpec = field(default_factory=ContactSpec)
    gravity_m_s2: float = _p(9.81, "m/s²", "standard gravity")

    @property
    def backbone_servo(self) -> ServoSpec:
        return self.servo.scaled(self.backbone_servo_factor)

    def __post_init__(self) -> None:
        for name, value in _leaves(self):
            if name == "contact.cone":
                if value not in ("elliptic", "pyramidal"):
                    raise ValueError("physics: contact.cone must be 'elliptic' or 'pyramidal'")
                continue
            low_ok = 0.0 if name.endswith("backlash_rad") else None
            if not (isinstance(value, float | int) and not isinstance(value, bool) and math.isfinite(value)
                    and (value >= low_ok if low_ok is not None else value > 0)):
                kind = "non-negative" if low_ok is not None else "positive"
                raise ValueError(f"physics: {name} must be a {kind} number, got {value!r}")

    def with_overrides(self, overrides: dict[str, float | str]) -> "PhysicalSpec":
        """A copy with dotted fields replaced, e.g. ``{"servo.torque_cap_nm": 2.9}``.

        ValueError naming the field for an unknown name or a bad value.
        """
        spec = self
        for key, value in overrides.items():
            part, _, leaf = key.partition(".")
            if leaf:
                inner = getattr(spec, part, None)
                if not dataclasses.is_dataclass(inner) or leaf not in {f.name for f in dataclasses.fields(inner)}:
                    raise ValueError(f"physics: unknown field {key!r} (fields: {', '.join(field_names())})")
                spec = dataclasses.replace(spec, **{part: dataclasses.replace(inner, **{leaf: value})})
            elif key in {f.name for f in dataclasses.fields(spec)} and not dataclasses.is_dataclass(getattr(spec, key)):
                spec = dataclasses.replace(spec, **{key: value})
            else:
                raise ValueError(f"physics: unknown field {key!r} (fields: {', '.join(field_names())})")
        return spec

    def to_dict(self) -> dict[str, float | str]:
        """Flat ``{dotted name: value}``, the form :meth:`with_overrides` takes."""
        return dict(_leaves(self))


def _leaves(obj: Any, prefix: str = ""):
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if dataclasses.is_dataclass(value):
            yield from _leaves(value, f"{prefix}{f.name}.")
        else:
            yield f"{prefix}{f.name}", value


def field_names() -> list[str]:
    return [name for name, _ in _leaves(PhysicalSpec())]


def describe() -> list[dict[str, Any]]:
    """Every parameter of the default spec with its value, unit and source (for docs and the API)."""
    rows = []

    def walk(obj: Any, prefix: str) -> None:
        for f in dataclasses.fields(obj):
            value = getattr(obj, f.name)
            if dataclasses.is_dataclass(value):
                walk(value, f"{prefix}{f.name}.")
            else:
                rows.append({"name": f"{prefix}{f.name}", "value": value, **f.metadata})

    walk(PhysicalSpec(), "")
    return rows


#: The model every engine runs by default.
AMOSII = PhysicalSpec()


def markdown_table(spec: PhysicalSpec = AMOSII) -> str:
    """The spec as the markdown table docs/simulation.md carries (a test keeps them equal)."""
    values = spec.to_dict()
    lines = ["| parameter | value | unit | source |", "|---|---|---|---|"]
    for row in describe():
        lines.append(f"| `{row['name']}` | {values[row['name']]} | {row['unit']} | {row['source']} |")
    derived = spec.servo.damping_nm_s_per_rad
    lines.append(f"| `servo.damping_nm_s_per_rad` (derived) | {derived:.4g} | N·m·s/rad | "
                 "torque cap / no-load speed: the back-EMF damping of a motor stalling at the cap |")
    return "\n".join(lines)


if __name__ == "__main__":
    print(markdown_table())

"""The one physical model (server/backends/physical_spec.py): sourced, checked, and the table
in docs/simulation.md is the spec's own (generated, so the two cannot drift)."""

from __future__ import annotations

from pathlib import Path

import pytest

from server.backends.physical_spec import AMOSII, describe, markdown_table

DOCS = Path(__file__).resolve().parents[1] / "docs" / "simulation.md"


def test_every_parameter_has_a_unit_and_a_source():
    rows = describe()
    assert {r["name"] for r in rows} == set(AMOSII.to_dict())
    for row in rows:
        assert row["source"] and "unit" in row, row


def test_the_back_emf_damping_gives_the_no_load_speed():
    servo = AMOSII.servo
    assert servo.torque_cap_nm / servo.damping_nm_s_per_rad == pytest.approx(servo.no_load_speed_rad_s)
    backbone = AMOSII.backbone_servo
    assert backbone.torque_cap_nm == pytest.approx(3 * servo.torque_cap_nm)
    assert backbone.torque_cap_nm / backbone.damping_nm_s_per_rad == pytest.approx(servo.no_load_speed_rad_s)


def test_overrides_are_checked_naming_the_field():
    spec = AMOSII.with_overrides({"servo.torque_cap_nm": 2.9, "contact.friction": 0.8})
    assert spec.servo.torque_cap_nm == 2.9 and spec.contact.friction == 0.8 and AMOSII.servo.torque_cap_nm == 19.6
    for bad, field in (({"servo.torque": 1.0}, "servo.torque"), ({"servo.torque_cap_nm": 0}, "servo.torque_cap_nm"),
                       ({"foot.travel_m": float("nan")}, "foot.travel_m"), ({"contact.cone": "box"}, "contact.cone"),
                       ({"servo.backlash_rad": -0.1}, "servo.backlash_rad"), ({"servo": 1}, "servo"),
                       ({"servo.stiffness_nm_per_rad": True}, "servo.stiffness_nm_per_rad")):
        with pytest.raises(ValueError, match=field):
            AMOSII.with_overrides(bad)


def test_the_docs_carry_the_spec_as_it_is():
    assert markdown_table() in DOCS.read_text(), "regenerate with: python -m server.backends.physical_spec"

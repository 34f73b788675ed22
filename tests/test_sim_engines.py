"""The simulated robot's contract, the same on every physics engine (design.md: backends are
interchangeable; docs/simulation.md, "The physical model"): observations, determinism per
seed, command safety, the three damage modes, a healthy walk, and the servo and foot spring
obeying ``physical_spec`` — the no-load speed from the back-EMF damping, the stiffness from
the step response, the torque cap, the foot's spring rate.

Each test runs on every engine of ``simulation.ENGINES`` (``mujoco`` is in the test extra:
a missing engine fails here, it is not skipped).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller import LocomotionController
from controller.layout import (
    CTR, FTI, LEGS, N_MOTORS, TC, commands_to_joint_angles, joint_angles_to_commands, standing_commands,
)
from server.backends.base import LegDamage
from server.backends.physical_spec import AMOSII
from server.backends.simulation import ENGINES, PerturbationSpec, open_sim_robot

WARMUP = 1200  # controller updates until the tripod is exactly periodic (amosii.md §10)


@pytest.fixture(params=ENGINES)
def engine(request) -> str:
    return request.param


@pytest.fixture
def robot(engine):
    r = open_sim_robot(engine)
    yield r
    r.close()


@pytest.fixture(scope="module")
def tripod_commands() -> list[np.ndarray]:
    """12 s of the periodic tripod (P = 4), one command vector per update."""
    ctrl = LocomotionController(n_cpgs=3, period=4)
    for _ in range(WARMUP):
        ctrl.step()
    return [ctrl.step().copy() for _ in range(240)]


def _walk(robot, commands) -> list:
    return [robot.apply(u) for u in commands]


def test_standing_observation(robot, engine):
    assert robot.engine == engine and robot.name == "sim" and robot.needs_stream is False
    assert robot.substeps * robot.physics_dt_s == pytest.approx(robot.control_dt_s)
    obs = robot.reset(0)
    assert obs.t == 0.0 and obs.joints_measured and obs.connected
    assert obs.joints.shape == (18,) and obs.pose.shape == (6,)
    assert obs.contacts.shape == obs.contact_forces_n.shape == obs.foot_sensors.shape == (6,)
    assert obs.contacts.all(), "all six feet on the ground when standing"
    for _ in range(10):
        obs = robot.apply(standing_commands())
    assert obs.t == pytest.approx(10 * robot.control_dt_s)
    weight_n = robot.mass_kg * AMOSII.gravity_m_s2
    assert obs.contact_forces_n.sum() == pytest.approx(weight_n, rel=0.05), "the feet carry the weight"
    assert np.all(obs.foot_sensors > 0.5)
    assert abs(obs.pose[0]) < 0.01 and abs(obs.pose[1]) < 0.01 and 0.04 < obs.pose[2] < 0.12
    assert np.abs(obs.pose[3:5]).max() < math.radians(2), "level"
    np.testing.assert_allclose(obs.joints, commands_to_joint_angles(standing_commands())[:18], atol=math.radians(3))
    assert abs(obs.sensors["BJ_rad"]) < math.radians(2)
    assert robot.joint_velocities().shape == (19,) and robot.foot_compression_m().shape == (6,)


def test_engines_build_the_same_body():
    """Same URDF and spec: the same mass and, standing, the same height within 2 mm."""
    masses, heights = [], []
    for engine in ENGINES:
        with open_sim_robot(engine) as r:
            masses.append(r.mass_kg)
            heights.append(r.reset(0).pose[2])
    assert max(masses) - min(masses) < 1e-6
    assert max(heights) - min(heights) < 0.002, heights


def test_reset_is_deterministic_per_seed(engine, tripod_commands):
    commands = tripod_commands[:40]
    with open_sim_robot(engine, seed=3, perturbation=PerturbationSpec()) as r:
        first = np.array([o.pose for o in _walk(r, commands)])
        r.reset(4)
        other = np.array([o.pose for o in _walk(r, commands)])
        r.reset(3)
        again = np.array([o.pose for o in _walk(r, commands)])
        assert r.seed == 3 and r.perturbation.friction_scale != 1.0
    np.testing.assert_array_equal(first, again)
    assert np.abs(first - other).max() > 1e-4


def test_bad_commands_are_clipped_never_nan(robot):
    wild = np.full(N_MOTORS, 50.0)
    wild[::3] = np.nan
    wild[1::3] = -np.inf
    for _ in range(5):
        obs = robot.apply(wild)
    assert np.all(np.isfinite(robot.joint_targets)) and np.all(np.isfinite(obs.joints))
    assert np.all(np.isfinite(obs.pose)) and np.all(np.isfinite(obs.contact_forces_n))
    with pytest.raises(ValueError, match="19"):
        robot.apply(np.zeros(5))
    with pytest.raises(ValueError, match="leg"):
        robot.set_damage("XX", LegDamage.LIFTED)
    with pytest.raises(ValueError):
        robot.set_damage("RF", "broken")


def test_numerics_are_checked(engine):
    with pytest.raises(ValueError, match="multiple"):
        open_sim_robot(engine, control_dt_s=0.05, physics_dt_s=0.03)
    with pytest.raises(ValueError, match="solver_iterations"):
        open_sim_robot(engine, solver_iterations=0)


def test_healthy_tripod_walks_forward(robot, tripod_commands):
    obs = _walk(robot, tripod_commands[:160])
    start, end = obs[20].pose, obs[-1].pose
    advance = end[0] - start[0]
    assert advance > 0.3, f"advanced only {advance:.3f} m in 7 s"
    assert abs(end[3]) < 0.3 and abs(end[4]) < 0.3  # upright
    contact_fraction = np.mean([o.contacts for o in obs], axis=0)
    assert np.all(contact_fraction > 0.3) and np.all(contact_fraction < 0.97)  # feet step


def test_ctr_locked_leg_holds_ctr_while_tc_moves(robot, tripod_commands):
    robot.set_damage("RM", LegDamage.CTR_LOCKED)
    robot.reset(0)
    obs = _walk(robot, tripod_commands[:100])[20:]
    q = np.array([o.joints for o in obs])
    rm, lm = LEGS.index("RM"), LEGS.index("LM")
    stance = commands_to_joint_angles(standing_commands())[CTR.start + rm]
    assert np.abs(q[:, CTR.start + rm] - stance).max() < math.radians(4)
    assert np.ptp(q[:, TC.start + rm]) > math.radians(30), "TC still driven"
    assert np.ptp(q[:, CTR.start + lm]) > math.radians(20), "a healthy leg lifts"
    # While its commands say swing (CTr raised), the locked foot stays down; healthy feet mostly lift.
    targets = np.array([commands_to_joint_angles(u)[CTR] for u in tripod_commands[20:100]])
    swing = targets < commands_to_joint_angles(standing_commands())[CTR] - math.radians(10)
    contacts = np.array([o.contacts for o in obs])
    swing_contact = np.array([contacts[swing[:, i], i].mean() for i in range(6)])
    assert swing_contact[rm] > 0.6, swing_contact
    assert np.delete(swing_contact, rm).mean() < 0.5, swing_contact
    robot.set_damage("RM", None)
    q = np.array([o.joints for o in _walk(robot, tripod_commands[100:160])])
    assert np.ptp(q[:, CTR.start + rm]) > math.radians(20), "repaired live, it lifts again"


def test_lifted_foot_has_no_contact(robot, tripod_commands):
    robot.set_damage("LH", LegDamage.LIFTED)
    obs = _walk(robot, tripod_commands[:100])[10:]
    lh = LEGS.index("LH")
    assert not any(o.contacts[lh] for o in obs)
    assert all(o.contact_forces_n[lh] == 0.0 and o.foot_sensors[lh] == 0.0 for o in obs)
    assert any(o.contacts[LEGS.index("LM")] for o in obs)
    assert robot.damage == {"LH": LegDamage.LIFTED}


def test_unpowered_leg_goes_limp(robot, tripod_commands):
    robot.set_damage("LF", "unpowered")
    obs = _walk(robot, tripod_commands[:120])[20:]
    lf, rf = LEGS.index("LF"), LEGS.index("RF")
    q = np.array([o.joints for o in obs])
    # A limp leg is swung about by the walking body instead of following its commands; a
    # powered one tracks them. Its FTi, commanded within 120..130°, folds far outside.
    assert np.ptp(q[:, FTI.start + lf]) > math.radians(30)
    assert np.ptp(q[:, FTI.start + rf]) < math.radians(15)
    assert robot.damage == {"LF": LegDamage.UNPOWERED}


def _tc_step_response(engine: str, leg: str = "LF") -> tuple[np.ndarray, np.ndarray, float]:
    """Lift ``leg`` clear of the floor, then step its TC target across the whole range:
    (target − angle, speed) of that TC servo after the step, sampled at 100 Hz, and the
    sampling interval."""
    u = standing_commands()
    i = LEGS.index(leg)
    u[CTR.start + i], u[TC.start + i] = 1.0, 1.0  # femur fully raised, leg swung back
    with open_sim_robot(engine, control_dt_s=0.01) as robot:
        for _ in range(50):
            robot.apply(u)
        u[TC.start + i] = -1.0
        errors, speeds = [], []
        for _ in range(80):
            obs = robot.apply(u)
            assert not obs.contacts[i], "the stepped leg swings in the air"
            errors.append(robot.joint_targets[TC.start + i] - obs.joints[TC.start + i])
            speeds.append(robot.joint_velocities()[TC.start + i])
        return np.array(errors), np.array(speeds), robot.control_dt_s


def test_servo_step_response_obeys_the_spec(engine):
    """Saturated, the servo runs at its no-load speed τ_max / b (the back-EMF damping, not a
    clamp); in its proportional range the error decays at a rate between k / b and 2 k / b
    (the slow root of the overdamped servo with its rotor and leg inertia)."""
    servo = AMOSII.servo
    errors, speeds, dt = _tc_step_response(engine)
    assert errors[0] > math.radians(60)
    assert np.abs(speeds).max() == pytest.approx(servo.no_load_speed_rad_s, rel=0.03)
    linear = (errors < 0.8 * servo.torque_cap_nm / servo.stiffness_nm_per_rad) & (errors > math.radians(0.5))
    assert linear.sum() >= 5
    rate = -np.polyfit(np.flatnonzero(linear) * dt, np.log(errors[linear]), 1)[0]
    k_over_b = servo.stiffness_nm_per_rad / servo.damping_nm_s_per_rad
    assert 0.95 * k_over_b <= rate <= 2 * k_over_b, (rate, k_over_b)
    assert abs(errors[-1]) < math.radians(0.2), "holds the target"


def _held_leg_errors(engine: str, physics, leg: str = "LF", held: bool = True, seconds: float = 3.0) -> np.ndarray:
    """Target − angle of ``leg``'s CTr and FTi, held up and stretched out (femur 30° up,
    tibia nearly straight) against its own weight for ``seconds``; the other five legs
    stand. ``held``: check the foot stayed in the air."""
    i = LEGS.index(leg)
    q = commands_to_joint_angles(standing_commands())
    q[CTR.start + i], q[FTI.start + i] = math.radians(-30), math.radians(20)
    u = joint_angles_to_commands(q)
    with open_sim_robot(engine, physics=physics) as r:
        for _ in range(int(round(seconds / r.control_dt_s))):
            obs = r.apply(u)
        assert not (held and obs.contacts[i])
        return r.joint_targets[[CTR.start + i, FTI.start + i]] - obs.joints[[CTR.start + i, FTI.start + i]]


def test_servo_holds_a_load_by_its_stiffness_and_yields_past_its_cap(engine):
    """Under the leg's weight the servo gives way by load / k: half the stiffness, twice the
    error; a cap well above the load (a tenth of the spec's, same damping, so a slower
    servo given the time to get there) changes nothing; a cap below it (on every servo)
    lets the joint fall."""
    servo = AMOSII.servo
    k, b = servo.stiffness_nm_per_rad, servo.damping_nm_s_per_rad
    error = _held_leg_errors(engine, AMOSII)
    load_nm = k * abs(error[0])
    assert load_nm > 0.05, "the stretched leg loads its CTr servo"
    soft = _held_leg_errors(engine, AMOSII.with_overrides({"servo.stiffness_nm_per_rad": k / 2}))
    assert soft[0] == pytest.approx(2 * error[0], rel=0.1)
    cap = 10 * load_nm
    capped = AMOSII.with_overrides({"servo.torque_cap_nm": cap, "servo.no_load_speed_rad_s": cap / b})
    np.testing.assert_allclose(_held_leg_errors(engine, capped, seconds=6.0), error, rtol=0.05)
    weak = _held_leg_errors(engine, AMOSII.with_overrides({"servo.torque_cap_nm": load_nm / 2}), held=False)
    assert np.abs(weak).max() > math.radians(5), "past its cap the joint yields"


def test_foot_spring_compresses_by_its_stiffness(robot):
    """Standing, each foot's spring carries its contact force along the tibia: k·x is the
    normal force times the tibia's cosine to the vertical (within a few %)."""
    for _ in range(10):
        obs = robot.apply(standing_commands())
    spring_n = robot.foot_compression_m() * robot.physics.foot.stiffness_n_per_m
    assert np.all(robot.foot_compression_m() > 0.003) and np.all(robot.foot_compression_m() < robot.physics.foot.travel_m)
    ratio = spring_n / obs.contact_forces_n
    assert np.all((ratio > 0.9) & (ratio < 1.02)), ratio
    assert spring_n.sum() == pytest.approx(robot.mass_kg * AMOSII.gravity_m_s2, rel=0.08)

"""The PyBullet backend (server.backends.sim) on real physics: observations, determinism,
command safety, the three damage modes (issue 3) and a short healthy walk."""

from __future__ import annotations

import math

import numpy as np
import pybullet
import pytest

from controller import LocomotionController
from controller.layout import CTR, FTI, LEGS, N_MOTORS, TC, commands_to_joint_angles, standing_commands
from server.backends.base import LegDamage
from server.backends.sim import PerturbationSpec, SimRobot

WARMUP = 1200  # controller updates until the tripod is exactly periodic (amosii.md §10)


@pytest.fixture
def robot():
    r = SimRobot()
    yield r
    r.close()


def _tripod() -> LocomotionController:
    ctrl = LocomotionController(n_cpgs=3, period=4)
    for _ in range(WARMUP):
        ctrl.step()
    return ctrl


def _walk(robot: SimRobot, ctrl: LocomotionController, seconds: float) -> list:
    return [robot.apply(ctrl.step()) for _ in range(int(seconds / robot.control_dt_s))]


def test_standing_observation(robot):
    obs = robot.reset(0)
    assert obs.t == 0.0 and obs.joints_measured
    assert obs.joints.shape == (18,) and obs.pose.shape == (6,)
    assert obs.contacts.all(), "all six feet on the ground when standing"
    weight_n = robot.mass_kg * 9.81
    assert obs.contact_forces_n.sum() == pytest.approx(weight_n, rel=0.1)
    assert np.all(obs.foot_sensors > 0.5)
    assert abs(obs.pose[0]) < 0.01 and abs(obs.pose[1]) < 0.01
    assert 0.04 < obs.pose[2] < 0.12
    np.testing.assert_allclose(obs.joints, commands_to_joint_angles(standing_commands())[:18], atol=math.radians(3))
    later = robot.apply(standing_commands())
    assert later.t == pytest.approx(robot.control_dt_s)


def test_reset_is_deterministic_per_seed():
    spec = PerturbationSpec()
    ctrl = _tripod()
    commands = [ctrl.step().copy() for _ in range(60)]
    runs = []
    for seed in (3, 3, 4):
        with SimRobot(seed=seed, perturbation=spec) as r:
            runs.append(np.array([r.apply(u).pose for u in commands]))
    np.testing.assert_array_equal(runs[0], runs[1])
    assert np.abs(runs[0] - runs[2]).max() > 1e-4


def test_bad_commands_are_clipped_never_nan(robot):
    robot.reset(0)
    wild = np.full(N_MOTORS, 50.0)
    wild[::3] = np.nan
    wild[1::3] = -np.inf
    obs = robot.apply(wild)
    targets = robot.joint_targets
    assert np.all(np.isfinite(targets)) and np.all(np.isfinite(obs.joints)) and np.all(np.isfinite(obs.pose))
    with pytest.raises(ValueError, match="19"):
        robot.apply(np.zeros(5))
    with pytest.raises(ValueError, match="leg"):
        robot.set_damage("XX", LegDamage.LIFTED)
    with pytest.raises(ValueError):
        robot.set_damage("RF", "broken")


def test_solver_settings_reach_pybullet_and_survive_a_reset():
    with SimRobot(solver_iterations=12, joint_solver_iterations=3) as r:
        r.reset(1)
        params = pybullet.getPhysicsEngineParameters(physicsClientId=r.physics_client)
        assert params["numSolverIterations"] == 12 and params["numNonContactInnerIterations"] == 3
    for bad in ({"solver_iterations": 0}, {"joint_solver_iterations": 2.5}, {"solver_iterations": True}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            SimRobot(**bad)


def test_solver_iterations_change_the_walk():
    """The settings are physics, not bookkeeping: the same seeded walk ends elsewhere."""
    ends = []
    for iterations in (50, 10):
        with SimRobot(solver_iterations=iterations) as r:
            ctrl = _tripod()
            ends.append(_walk(r, ctrl, 3.0)[-1].pose)
    assert np.abs(ends[0][:2] - ends[1][:2]).max() > 1e-4


def test_physics_step_divides_the_control_period():
    with pytest.raises(ValueError, match="multiple"):
        SimRobot(control_dt_s=0.05, physics_dt_s=0.03)
    with SimRobot(control_dt_s=1 / 30) as r:  # any rate works: the step is chosen <= 0.01 s
        assert r.substeps == 4 and r.physics_dt_s * r.substeps == pytest.approx(1 / 30)
        assert r.apply(standing_commands()).t == pytest.approx(1 / 30)


def test_healthy_tripod_walks_forward(robot):
    ctrl = _tripod()
    obs = _walk(robot, ctrl, 10.0)
    start, end = obs[20].pose, obs[-1].pose
    advance = end[0] - start[0]
    assert advance > 0.4, f"advanced only {advance:.3f} m in 9 s"
    assert abs(end[3]) < 0.3 and abs(end[4]) < 0.3  # upright
    contact_fraction = np.mean([o.contacts for o in obs], axis=0)
    assert np.all(contact_fraction > 0.3) and np.all(contact_fraction < 0.95)  # feet step


def test_ctr_locked_leg_holds_ctr_while_tc_moves(robot):
    ctrl = _tripod()
    robot.set_damage("RM", LegDamage.CTR_LOCKED)
    robot.reset(0)
    obs, swing = [], []
    for _ in range(120):
        obs.append(robot.apply(ctrl.step()))
        swing.append(ctrl.swing.copy())
    obs, swing = obs[20:], np.array(swing[20:])
    q = np.array([o.joints for o in obs])
    rm, lm = LEGS.index("RM"), LEGS.index("LM")
    stance = commands_to_joint_angles(standing_commands())[CTR.start + rm]
    assert np.abs(q[:, CTR.start + rm] - stance).max() < math.radians(4)
    assert np.ptp(q[:, TC.start + rm]) > math.radians(30), "TC still driven"
    assert np.ptp(q[:, FTI.start + rm]) > math.radians(4), "FTi still driven"
    assert np.ptp(q[:, CTR.start + lm]) > math.radians(20), "a healthy leg lifts"
    # While its commands say swing, the locked foot stays down; healthy feet mostly lift.
    contacts = np.array([o.contacts for o in obs])
    swing_contact = np.array([contacts[swing[:, i], i].mean() for i in range(6)])
    assert swing_contact[rm] > 0.6, swing_contact
    assert np.delete(swing_contact, rm).mean() < 0.5, swing_contact
    # Repaired live: it lifts again.
    robot.set_damage("RM", None)
    q = np.array([o.joints for o in _walk(robot, ctrl, 4.0)])
    assert np.ptp(q[:, CTR.start + rm]) > math.radians(20)


def test_lifted_foot_has_no_contact(robot):
    ctrl = _tripod()
    obs = _walk(robot, ctrl, 2.0)
    robot.set_damage("LH", LegDamage.LIFTED)
    obs = _walk(robot, ctrl, 6.0)[10:]
    lh = LEGS.index("LH")
    assert not any(o.contacts[lh] for o in obs)
    assert all(o.contact_forces_n[lh] == 0.0 and o.foot_sensors[lh] == 0.0 for o in obs)
    assert any(o.contacts[LEGS.index("LM")] for o in obs)


def test_unpowered_leg_goes_limp(robot):
    ctrl = _tripod()
    robot.set_damage("LF", "unpowered")
    obs = _walk(robot, ctrl, 6.0)[20:]
    lf, rf = LEGS.index("LF"), LEGS.index("RF")
    q = np.array([o.joints for o in obs])
    # A limp leg is swung about by the walking body instead of following its commands; a
    # powered one tracks them. Its FTi, commanded within 120..130°, folds far outside.
    assert np.ptp(q[:, FTI.start + lf]) > math.radians(30)
    assert np.ptp(q[:, FTI.start + rf]) < math.radians(15)
    assert robot.damage == {"LF": LegDamage.UNPOWERED}

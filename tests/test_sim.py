"""What only the PyBullet engine (server.backends.sim_pybullet) does: its numerics reach
PyBullet, and the spec's friction cone is the one Bullet applies. The contract every engine
shares (observations, damage, servo and foot spring against the spec) is
tests/test_sim_engines.py."""

from __future__ import annotations

import math

import numpy as np
import pybullet
import pytest

from controller.layout import standing_commands
from server.backends.physical_spec import AMOSII
from server.backends.sim_pybullet import PyBulletRobot


def test_numerics_reach_pybullet_and_survive_a_reset():
    with PyBulletRobot(solver_iterations=12, physics_dt_s=0.001) as r:
        r.reset(1)
        params = pybullet.getPhysicsEngineParameters(physicsClientId=r.physics_client)
        assert params["numSolverIterations"] == 12 and params["fixedTimeStep"] == pytest.approx(0.001)
        assert r.substeps == 50
    for bad in ({"solver_iterations": 2.5}, {"solver_iterations": True}, {"physics_dt_s": float("nan")}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            PyBulletRobot(**bad)


def test_any_control_rate_gets_a_step_no_longer_than_the_default():
    with PyBulletRobot(control_dt_s=1 / 30) as r:
        assert r.substeps == 17 and r.physics_dt_s * r.substeps == pytest.approx(1 / 30)
        assert r.physics_dt_s <= PyBulletRobot.DEFAULT_PHYSICS_DT_S
        assert r.apply(standing_commands()).t == pytest.approx(1 / 30)


def _sliding_friction(cone: str, direction_deg: float) -> float:
    """Effective friction coefficient of the standing robot pushed across the floor.

    The trunk is pushed horizontally with 1.5× the weight in ``direction_deg``; from its
    acceleration, friction force / weight. All six feet slide, so this is the floor's cone.
    """
    spec = AMOSII.with_overrides({"contact.cone": cone})
    with PyBulletRobot(physics=spec) as r:
        c, body = r.physics_client, r._robot
        weight = r.mass_kg * spec.gravity_m_s2
        d = np.array([math.cos(math.radians(direction_deg)), math.sin(math.radians(direction_deg)), 0.0])
        xs = []
        for _ in range(3):
            for _ in range(r.substeps):
                pos = pybullet.getBasePositionAndOrientation(body, physicsClientId=c)[0]
                pybullet.applyExternalForce(body, -1, (1.5 * weight * d).tolist(), pos, pybullet.WORLD_FRAME,
                                            physicsClientId=c)
                pybullet.stepSimulation(physicsClientId=c)
            xs.append(float(np.dot(r.pose()[:3], d)))
        # Constant acceleration over two equal intervals: a = Δ²x / T².
        accel = (xs[2] - 2 * xs[1] + xs[0]) / r.control_dt_s**2
        return (1.5 * weight - r.mass_kg * accel) / weight


def test_the_elliptic_cone_is_isotropic_and_the_pyramidal_is_not():
    along, diagonal = _sliding_friction("elliptic", 0.0), _sliding_friction("elliptic", 45.0)
    assert diagonal == pytest.approx(along, rel=0.05), (along, diagonal)
    box_along, box_diagonal = _sliding_friction("pyramidal", 0.0), _sliding_friction("pyramidal", 45.0)
    assert box_diagonal > 1.2 * box_along, (box_along, box_diagonal)

"""sim.arm.world: forward kinematics, collision, clearance, IK and moving obstacles."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from sim.arm.world import ARM_JOINTS, ArmConfig, ArmWorld
from sim.core.paths import model_path
from sim.core.scene import Box

L0, L1, L2 = 0.20, 0.30, 0.25  # models/arm3/arm3.xml: base column, upper arm, forearm (m)
LIMITS = np.array([[-math.pi, math.pi], [-math.pi / 2, math.pi / 2], [-2.5, 2.5]])


def analytic_point(q: np.ndarray, s1: float, s2: float, base: float = L0) -> np.ndarray:
    """Point ``s1`` along the upper arm and then ``s2`` along the forearm (m).

    ``base`` is the height of the shoulder (L0); a smaller one with s1 = s2 = 0 is a
    point on the base column.
    """
    yaw, shoulder, elbow = q
    r = s1 * math.sin(shoulder) + s2 * math.sin(shoulder + elbow)
    z = base + s1 * math.cos(shoulder) + s2 * math.cos(shoulder + elbow)
    return np.array([r * math.cos(yaw), r * math.sin(yaw), z])


def analytic_ee(q: np.ndarray) -> np.ndarray:
    """The arm's forward kinematics, derived from models/arm3/arm3.xml (m)."""
    return analytic_point(q, L1, L2)


@pytest.fixture(scope="module")
def world() -> ArmWorld:
    return ArmWorld()


def _random_q(rng: np.random.Generator, n: int) -> np.ndarray:
    return rng.uniform(LIMITS[:, 0], LIMITS[:, 1], size=(n, 3))


def test_forward_kinematics_matches_analytic_formula(world: ArmWorld) -> None:
    rng = np.random.default_rng(0)
    for q in rng.uniform(-4, 4, size=(200, 3)):  # the formula holds outside the limits too
        assert np.allclose(world.ee_position(q), analytic_ee(q), rtol=0, atol=1e-9)
    assert np.allclose(world.ee_position(np.zeros(3)), [0, 0, L0 + L1 + L2], atol=1e-12)


def test_joint_limits_are_the_models(world: ArmWorld) -> None:
    assert world.joint_limits.shape == (3, 2)
    assert np.allclose(world.joint_limits, LIMITS, atol=1e-7)
    model = world.model
    assert [model.joint(n).id for n in ARM_JOINTS] == [0, 1, 2]


def test_sample_reachable_goal_respects_limits_and_is_free(world: ArmWorld) -> None:
    for seed in range(50):
        q = world.sample_configuration(np.random.default_rng(seed))
        assert world.within_limits(q) and not world.collides_arm(q)
        goal = world.sample_reachable_goal(np.random.default_rng(seed))
        assert np.array_equal(goal, world.ee_position(q))
        assert goal[2] > 0  # the floor is an obstacle for the moving links
        reach = np.linalg.norm(goal - [0, 0, L0])
        assert L1 - L2 - 1e-9 <= reach <= L1 + L2 + 1e-9


def test_sampling_is_reproducible(world: ArmWorld) -> None:
    a = world.sample_reachable_goal(np.random.default_rng(7))
    b = world.sample_reachable_goal(np.random.default_rng(7))
    assert np.array_equal(a, b)


def test_ik_reaches_random_reachable_targets(world: ArmWorld) -> None:
    rng = np.random.default_rng(1)
    tol = 1e-3
    for _ in range(40):
        target = world.sample_reachable_goal(rng)
        q, success = world.solve_ik(target, tol=tol, rng=rng)
        assert success
        assert np.linalg.norm(world.ee_position(q) - target) <= tol
        assert world.within_limits(q) and not world.collides_arm(q)


def test_ik_is_reproducible_and_tight_tolerance_works(world: ArmWorld) -> None:
    target = world.sample_reachable_goal(np.random.default_rng(3))
    q1, ok1 = world.solve_ik(target, tol=1e-6, rng=np.random.default_rng(5))
    q2, ok2 = world.solve_ik(target, tol=1e-6, rng=np.random.default_rng(5))
    assert ok1 and ok2 and np.array_equal(q1, q2)
    assert np.linalg.norm(world.ee_position(q1) - target) <= 1e-6


def test_ik_reports_failure_for_unreachable_target(world: ArmWorld) -> None:
    q, success = world.solve_ik(np.array([1.0, 0.0, 0.2]), rng=np.random.default_rng(0))
    assert not success
    assert world.within_limits(q)
    assert np.linalg.norm(world.ee_position(q) - [0, 0, L0]) == pytest.approx(L1 + L2, abs=1e-2)


def test_ik_rejects_colliding_solutions() -> None:
    # This target has an elbow-up and an elbow-down solution within the limits
    # (q = (0, -0.096, 1.249) and (0, 1.023, -1.249)); block the elbow of the first found.
    rng = np.random.default_rng(2)
    free = ArmWorld()
    target = np.array([0.2, 0.0, 0.6])
    q, ok = free.solve_ik(target, rng=rng)
    assert ok
    elbow_pos = analytic_point(q, L1, 0.0)
    blocked = ArmWorld([Box(tuple(elbow_pos), (0.08, 0.08, 0.08))])
    q2, ok2 = blocked.solve_ik(target, q0=q, rng=rng)
    assert ok2 and not blocked.collides_arm(q2)
    assert np.linalg.norm(blocked.ee_position(q2) - target) <= 1e-3
    assert not np.allclose(q2, q, atol=1e-2)


def test_collides_arm_when_a_box_sits_on_a_link(world: ArmWorld) -> None:
    home = world.home
    world.set_boxes([])
    assert not world.collides_arm(home)
    # Points on the axis of the base column, the upper arm and the forearm.
    for point in (
        analytic_point(home, 0.0, 0.0, base=0.1),
        analytic_point(home, 0.15, 0.0),
        analytic_point(home, L1, 0.125),
    ):
        world.set_boxes([Box(tuple(point), (0.02, 0.02, 0.02))])
        assert world.collides_arm(home), point
        assert world.clearance_arm(home) < 0
    world.set_boxes([Box((1.5, 1.5, 0.5), (0.2, 0.2, 0.2))])
    assert not world.collides_arm(home)
    assert world.clearance_arm(home) > 0
    world.set_boxes([])


def test_floor_and_self_collision(world: ArmWorld) -> None:
    world.set_boxes([])
    below = np.array([0.0, 1.5, 1.5])  # forearm pointing down past the floor
    assert analytic_ee(below)[2] < 0 and world.collides_arm(below)
    # Outside the limits the forearm folds back onto the base column; nothing else is
    # near (upper arm horizontal at z = L0, no boxes), so only the explicit pair fires.
    folded = np.array([0.0, math.pi / 2, math.pi])
    assert world.model.pair("forearm_base") is not None
    assert world.collides_arm(folded) and not world.within_limits(folded)


def test_clearance_matches_the_gap_to_a_box(world: ArmWorld) -> None:
    q = np.zeros(3)  # arm straight up: forearm tip (capsule r 0.025) at z = 0.75
    world.set_boxes([Box((0.0, 0.0, 0.85), (0.1, 0.1, 0.1))])
    assert world.clearance_arm(q) == pytest.approx(0.85 - 0.05 - 0.75 - 0.025, abs=1e-6)
    world.set_boxes([])
    assert world.clearance_arm(q) == pytest.approx(0.2 - 0.03, abs=1e-6)  # upper arm to floor


def test_set_boxes_refuses_more_than_capacity() -> None:
    small = ArmWorld(config=ArmConfig(obstacle_slots=1))
    with pytest.raises(ValueError, match="obstacle_slots"):
        small.set_boxes([Box((1, 1, 1), (0.1, 0.1, 0.1))] * 2)


def _random_boxes(rng: np.random.Generator, n: int) -> list[Box]:
    return [
        Box(
            tuple(rng.uniform([-0.6, -0.6, 0.0], [0.6, 0.6, 0.8])),
            tuple(rng.uniform(0.02, 0.4, size=3)),
        )
        for _ in range(n)
    ]


def _raw_compile(boxes: list[Box]) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """The scene compiled by MjSpec with nothing of sim.arm.world: the reference."""
    spec = mujoco.MjSpec.from_file(str(model_path("arm3/scene.xml")))
    for i, box in enumerate(boxes):
        spec.worldbody.add_geom(
            name=f"obstacle_{i}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=box.half_extents,
            pos=box.center,
            contype=0,
            conaffinity=3,
        )
    model = spec.compile()
    return model, mujoco.MjData(model)


def test_set_boxes_equals_a_fresh_compile() -> None:
    rng = np.random.default_rng(4)
    reused = ArmWorld(_random_boxes(rng, 5))
    hits = 0
    for _ in range(8):
        boxes = _random_boxes(rng, int(rng.integers(0, 6)))
        reused.set_boxes(boxes)
        fresh = ArmWorld(boxes)
        raw_model, raw_data = _raw_compile(boxes)
        for q in _random_q(rng, 40):
            collides = reused.collides_arm(q)
            assert collides == fresh.collides_arm(q)
            raw_data.qpos[:] = q
            mujoco.mj_kinematics(raw_model, raw_data)
            mujoco.mj_collision(raw_model, raw_data)
            assert collides == (raw_data.ncon > 0)
            assert reused.clearance_arm(q) == pytest.approx(fresh.clearance_arm(q), abs=1e-9)
            assert np.array_equal(reused.ee_position(q), fresh.ee_position(q))
            hits += collides
    assert 20 < hits < 300  # both answers occur, so the comparison means something


def test_bad_inputs_raise(world: ArmWorld) -> None:
    with pytest.raises(ValueError, match="shape"):
        world.ee_position(np.zeros(2))
    with pytest.raises(ValueError, match="target_xyz"):
        world.solve_ik(np.array([np.nan, 0, 0]))
    with pytest.raises(ValueError, match="obstacle_slots"):
        ArmConfig(obstacle_slots=-1)

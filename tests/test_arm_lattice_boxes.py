"""The joint lattice among boxes: certified swept edges against a fine sampling, bounds vs MuJoCo."""

from __future__ import annotations

import numpy as np
import pytest

from sim.arm import sweep as arm_sweep
from sim.arm.lattice import MOVES, ArmLattice
from sim.arm.scene import ArmScene
from sim.core.scene import Box
from tests.golden_cases import arm_hand_case

ARM_CASE = arm_hand_case
FINE = 200  #: configurations per edge in the independent check


@pytest.fixture(scope="module")
def built():
    scene, _ = ARM_CASE()
    arm = scene.world()
    lattice = ArmLattice(arm, scene.delta, origin=np.array(scene.start_q))
    return scene, arm, lattice


def _edges(lattice: ArmLattice, legal: bool, rng: np.random.Generator, n: int):
    """Up to ``n`` (index, action) edges near a box with both ends free, legal or not."""
    near = lattice.box_clearance < 0.1
    picks = []
    for action in range(8):
        move = MOVES[action]
        idx = np.argwhere(lattice.free & near & (lattice.legal[..., action] == legal))
        target = idx + move
        ok = np.all((target >= 0) & (target < lattice.shape), axis=1)
        idx, target = idx[ok], target[ok]
        ok = lattice.free[tuple(target.T)]
        picks += [(tuple(i), action) for i in idx[ok]]
    rng.shuffle(picks)
    return picks[:n]


def _fine_hits(arm, lattice, index, action) -> bool:
    q0 = lattice.q_of(index)
    dq = lattice.delta * MOVES[action]
    return any(arm.clearance_boxes(q0 + s * dq, 0.05) <= 0 for s in np.linspace(0, 1, FINE))


def test_legal_edges_never_clip_a_box(built):
    _, arm, lattice = built
    edges = _edges(lattice, True, np.random.default_rng(0), 150)
    assert len(edges) >= 100
    assert not [e for e in edges if _fine_hits(arm, lattice, *e)]


def test_endpoint_checks_alone_would_pass_clipping_edges(built):
    """Edges whose two ends are free yet whose motion hits the box exist, and are refused:
    the swept check is doing work an endpoint check cannot."""
    _, arm, lattice = built
    refused = _edges(lattice, False, np.random.default_rng(1), 400)
    clipping = [e for e in refused if _fine_hits(arm, lattice, *e)]
    assert len(clipping) >= 5


def test_legal_table_is_symmetric(built):
    _, _, lattice = built
    for action in range(0, 8, 2):
        move = MOVES[action]
        lo = tuple(slice(0, n - int(m)) for n, m in zip(lattice.shape, move, strict=True))
        hi = tuple(slice(int(m), n) for n, m in zip(lattice.shape, move, strict=True))
        assert np.array_equal(lattice.legal[lo][..., action], lattice.legal[hi][..., action + 1])


def test_bounds_bracket_mujoco_clearance(built):
    scene, arm, lattice = built
    yaw, shoulder, elbow = lattice.axes
    ends, radius = arm_sweep.plane_capsules(arm, shoulder, elbow)
    centres = np.array([b.center for b in scene.boxes])
    halves = np.array([b.half_extents for b in scene.boxes])
    lower, upper = arm_sweep.box_clearance_bounds(ends, radius, yaw, centres, halves)
    rng = np.random.default_rng(2)
    near = np.argwhere(lower < 0.15)
    seen = 0
    for i, j, k in near[rng.choice(len(near), 300, replace=False)]:
        exact = arm.clearance_boxes(np.array([yaw[i], shoulder[j], elbow[k]]), 10.0)
        # a lower bound on the clearance where the point is free; in a contact it stays <= 0
        # (it proves no point free that is not) but does not bound the depth, which MuJoCo's
        # releases measure differently (4.1 reports deeper box-capsule penetrations than 4.0)
        assert lower[i, j, k] - 1e-9 <= max(exact, 0.0)
        if upper[i, j, k] >= 0:
            assert exact <= upper[i, j, k] + 1e-9
        else:  # a ball of the capsule reaches into the box: a contact (of its own depth)
            assert exact < 0
        seen += upper[i, j, k] < 0
    assert seen > 10  # the sample holds contacts, so the contact branch was tested


def test_free_points_agree_with_mujoco_contacts(built):
    _, arm, lattice = built
    rng = np.random.default_rng(3)
    idx = np.argwhere(lattice.box_clearance < 0.05)
    for index in idx[rng.choice(len(idx), 200, replace=False)]:
        assert lattice.free[tuple(index)] == (not arm.collides_arm(lattice.q_of(tuple(index))))


def test_boxes_only_lengthen_optimal_paths(built):
    scene, _, lattice = built
    clear = ArmLattice(ArmScene((), scene.target, scene.start_q).world(), scene.delta,
                       origin=np.array(scene.start_q))  # fmt: skip
    start, target = np.array(scene.start_q), np.array(scene.target)
    with_box = lattice.steps_to_goal(start, target, scene.sigma)
    without = clear.steps_to_goal(start, target, scene.sigma)
    assert with_box > without > 0  # the box sits on the short way (the yaw sweep)
    path = lattice.path_to_goal(start, target, scene.sigma)
    assert len(path) == with_box + 1
    assert np.linalg.norm(lattice.ee[lattice.index(path[-1])] - target) < scene.sigma


def test_an_unreachable_target_has_no_lattice_path():
    box = Box((0.0, 0.0, 0.75), (0.1, 0.1, 0.05))  # the point straight above the arm
    scene = ArmScene((box,), (0.0, 0.0, 0.75), (0.0, 0.6, 1.2), delta=0.2)
    lattice = ArmLattice(scene.world(), scene.delta, origin=np.array(scene.start_q))
    assert lattice.steps_to_goal(np.array(scene.start_q), np.array(scene.target), 0.02) == -1
    assert lattice.path_to_goal(np.array(scene.start_q), np.array(scene.target), 0.02) is None

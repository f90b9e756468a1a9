"""The sensing learner's memory (learning.imitation.clutter.map_view) on real MuJoCo scans.

The view's features are checked against an independent oracle (an OccupancyMap fed the
same scans, read cell by cell); its acting rule (mask, no endless repeats) on scores
chosen to tempt it; the expert that avoids what the learner has seen, and the checkpoint
round trip through the one loader.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from learning.evaluation.clutter import evaluate_clutter
from learning.evaluation.clutter_baselines import scan_fields
from learning.evaluation.policies import load_policy
from learning.experiments import runs
from learning.experiments.checkpoint_file import CheckpointError
from learning.imitation.clutter.expert import ClutterExpert
from learning.imitation.clutter.map_view import MapView, MapViewPolicy, MapViewSpec
from learning.imitation.clutter.train import ClutterDaggerConfig, imitate_clutter
from sim.core.lattice import THESIS_MOVES
from sim.sensing.occupancy import OccupancyMap
from tests.test_clutter_baselines import CLUTTER, CORRIDOR, BlindTask, FakeClutterTask, env_of

#: the corridor's cell is 0.1 m: this inflation blocks a hit cell's face neighbours
RADIUS = 0.1
SPEC = MapViewSpec(radius=RADIUS, half=(2, 2, 1), mask=True, repeats=2)


def oracle(reference: OccupancyMap, here: tuple, spec: MapViewSpec) -> np.ndarray:
    """The features of :class:`MapView`, read one cell at a time off a reference map."""
    blocked = reference.inflated(spec.radius)
    shape = reference.shape
    inside = lambda c: all(0 <= v < n for v, n in zip(c, shape, strict=True))  # noqa: E731
    offsets = [(dx, dy, dz) for dx in range(-spec.half[0], spec.half[0] + 1)
               for dy in range(-spec.half[1], spec.half[1] + 1)
               for dz in range(-spec.half[2], spec.half[2] + 1)]  # fmt: skip
    cells = [tuple(np.add(here, o)) for o in offsets]
    occupied = [float(inside(c) and reference.occupied[c]) for c in cells]
    outside = [float(not inside(c)) for c in cells]
    targets = [tuple(np.add(here, m)) for m in THESIS_MOVES]
    legal = [float(inside(t) and not blocked[t]) for t in targets]
    return np.array(occupied + outside + legal, np.float32)


def walk(task, cells: int = 8):
    """Setpoints along +x from the start (kinematic), then back along y: a short tour."""
    here = np.array(task.setpoint_index)
    tour = [here + (k, 0, 0) for k in range(cells)] + [here + (cells - 1, 1, 0)]
    return [c for c in tour if np.all(c >= 0) and np.all(c < task.lattice_shape)]


@pytest.mark.parametrize("scene", [CLUTTER, CORRIDOR], ids=["clutter", "corridor"])
def test_the_view_equals_a_map_of_the_same_scans_read_cell_by_cell(scene):
    task = BlindTask(scene, max_range=0.6)
    view = MapView(SPEC)
    view.start(task)
    reference = OccupancyMap(task.lattice_shape, task.cell, task.origin)
    assert view.spec.size == 2 * 75 + 6
    seen_any = False
    for cell in walk(task):
        task.setpoint_index = cell
        reference.update(*scan_fields(task.last_scan), task.max_range)
        features = view.features(task)
        np.testing.assert_array_equal(features, oracle(reference, tuple(cell), SPEC))
        seen_any |= features[:75].any()
    assert seen_any  # the tour passed an obstacle: the check saw something to compare


def test_a_view_on_a_shifted_lattice_is_caught_by_the_same_oracle():
    # the sibling: a view whose map origin is one cell off files the same hits one cell off
    task = BlindTask(CORRIDOR, max_range=0.6)
    reference = OccupancyMap(task.lattice_shape, task.cell, task.origin)
    shifted = SimpleNamespace(**{k: getattr(task, k) for k in
                                 ("lattice_shape", "cell", "max_range")})  # fmt: skip
    shifted.origin = task.origin + (task.cell, 0.0, 0.0)
    view = MapView(SPEC)
    view.start(shifted)
    mismatches = 0
    for cell in walk(task):
        task.setpoint_index = cell
        shifted.setpoint_index, shifted.last_scan = cell, task.last_scan
        reference.update(*scan_fields(shifted.last_scan), task.max_range)
        mismatches += int(not np.array_equal(view.features(shifted),
                                             oracle(reference, tuple(cell), SPEC)))  # fmt: skip
    assert mismatches > 0


def test_the_view_remembers_an_obstacle_the_fan_no_longer_sees():
    # the wall's face at x = 0.75 m is in cell 8 (0.1 m cells); seen once from cell 6,
    # then the sensor goes short-sighted (0.05 m): only the view's memory still holds it
    task = BlindTask(CORRIDOR, max_range=0.6)
    view = MapView(SPEC)
    view.start(task)
    task.setpoint_index = np.array([6, 2, 2])
    first = view.features(task)[:75].reshape(5, 5, 3)
    assert first[4].any() and not first[:4].any()  # the wall, two cells ahead (dx = +2)
    task.max_range = 0.05
    fresh = MapView(SPEC)
    fresh.start(task)
    assert not fresh.features(task)[:75].any()  # one short scan from here shows nothing
    np.testing.assert_array_equal(view.features(task)[:75].reshape(5, 5, 3), first)


def test_choose_keeps_to_legal_moves_and_breaks_a_repeat_after_k_rounds():
    view = MapView(SPEC)
    view._here = (3, 3, 3)
    features = np.zeros(SPEC.size, np.float32)
    features[-6:] = [1, 1, 1, 1, 0, 1]  # x+ (4) blocked on the map
    q = np.array([0.0, 0.1, 0.2, 0.3, 9.0, 0.5])
    assert view.choose(q, features) == 5  # the best legal move, not the blocked best
    for _ in range(2):
        assert view.choose(q, features) == 5
        view.taken(5)
    assert view.choose(q, features) == 3  # taken twice from here: the next-best fewest-taken
    no_legal = np.zeros(SPEC.size, np.float32)
    assert MapView(SPEC).choose(q, no_legal) == 4  # nothing legal: the network's choice
    # the sibling: without the rule the repeat goes on for ever
    plain = MapView(MapViewSpec(radius=RADIUS, repeats=0))
    plain._here = (3, 3, 3)
    for _ in range(5):
        assert plain.choose(q, features) == 5
        plain.taken(5)


class ForwardNet:
    """Scores x+ highest everywhere: a learner that wants to fly straight through."""

    def q_values(self, joined: np.ndarray) -> np.ndarray:
        q = np.tile(np.arange(6, dtype=np.float64) * 0.01, (len(joined), 1))
        q[:, 4] = 1.0
        return q


def fly_view(policy: MapViewPolicy, task, limit: int = 200) -> list:
    policy.reset(0, env_of(task), np.zeros((1, 1)), {})
    path = [tuple(task.setpoint_index)]
    while len(path) <= limit and not task.collided and path[-1] != tuple(task.goal_index):
        task.step(int(policy.act(np.zeros((1, 0), np.float32), np.array([0]))[0]))
        path.append(tuple(task.setpoint_index))
    return path


def test_the_mask_keeps_a_straight_line_learner_off_the_wall_it_has_seen():
    task = BlindTask(CORRIDOR, max_range=0.6)
    fly_view(MapViewPolicy(ForwardNet(), SPEC), task)
    assert not task.collided
    # the sibling: the same learner unmasked flies into the wall
    task = FakeClutterTask(CORRIDOR, max_range=0.6)
    fly_view(MapViewPolicy(ForwardNet(), MapViewSpec(radius=RADIUS, mask=False)), task)
    assert task.collided


@pytest.mark.parametrize("seen", [False, True], ids=["truth only", "avoiding the view"])
def test_the_expert_routes_around_what_the_learner_has_seen(seen):
    task = FakeClutterTask(CORRIDOR, max_range=0.6)
    expert, view = ClutterExpert(0.0), MapView(SPEC)
    expert.start(task)
    view.start(task)
    into_blocked = 0
    for _ in range(100):
        if tuple(task.setpoint_index) == tuple(task.goal_index):
            break
        legal = view.legal(view.features(task))
        action = int(np.flatnonzero(expert.optimal(task, view if seen else None))[0])
        into_blocked += int(not legal[action])
        task.step(action)
    assert tuple(task.setpoint_index) == tuple(task.goal_index) and not task.collided
    # the truth's route grazes the wall's top face, inside the learner's inflated map
    assert (into_blocked == 0) if seen else (into_blocked > 0)


# -- the learner's checkpoint ----------------------------------------------------------------
CELL = {"vehicle": "point", "density": "low", "wind": 0.0}


def test_a_map_view_dagger_checkpoint_loads_and_scores_as_the_trained_policy(tmp_path):
    cfg = ClutterDaggerConfig(cells=(CELL,), rounds=1, episodes_per_round=10, hidden=(32,),
                              map_view=MapViewSpec())  # fmt: skip
    result = imitate_clutter(cfg, tmp_path)
    assert isinstance(result.policy, MapViewPolicy)
    policy, payload = load_policy(tmp_path / runs.CHECKPOINT_NAME)
    assert isinstance(policy, MapViewPolicy) and policy.spec == MapViewSpec()
    assert payload["spaces"]["obs_dim"] == 59  # the env's observation; the view is the policy's
    a, b = (evaluate_clutter(p, CELL, 6, 7).summary() for p in (result.policy, policy))
    a.pop("seconds"), b.pop("seconds")
    assert a == b and a["policy"] == "dagger"


@pytest.mark.parametrize(
    ("bad", "field"),
    [({"radius": "wide"}, "map_view.radius"), ({"half": [2, 2]}, "map_view.half"),
     ({"repeats": -1}, "map_view.repeats"), ({"module": "os"}, "map_view")],
)  # fmt: skip
def test_a_bad_map_view_in_a_checkpoint_is_one_error_naming_the_field(tmp_path, bad, field):
    cfg = ClutterDaggerConfig(cells=(CELL,), rounds=1, episodes_per_round=10, hidden=(16,),
                              map_view=MapViewSpec())  # fmt: skip
    imitate_clutter(cfg, tmp_path)
    policy, payload = load_policy(tmp_path / runs.CHECKPOINT_NAME)
    net = policy.inner.q
    config = {**payload["config"], "map_view": {**MapViewSpec().to_dict(), **bad}}
    bad_path = tmp_path / "bad.safetensors"
    runs.save_policy_checkpoint(bad_path, net, policy.inner.normalise, hidden=(16,),
                                config=config, env_id=payload["env_id"],
                                env_kwargs=payload["env_kwargs"])  # fmt: skip
    with pytest.raises(CheckpointError, match=field):
        load_policy(bad_path)


def test_the_widest_radius_the_spec_allows_matches_the_oracle_too():
    # 1 m of inflation reaches 10 cells of the corridor's 0.1 m lattice, past the crop
    wide = MapViewSpec(radius=1.0, half=(1, 1, 1))
    task = BlindTask(CORRIDOR, max_range=0.6)
    view = MapView(wide)
    view.start(task)
    reference = OccupancyMap(task.lattice_shape, task.cell, task.origin)
    for cell in walk(task, cells=4):
        task.setpoint_index = cell
        reference.update(*scan_fields(task.last_scan), task.max_range)
        np.testing.assert_array_equal(view.features(task), oracle(reference, tuple(cell), wide))

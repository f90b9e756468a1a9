"""The clutter task (sim.clutter) and its env ``mjpath/UavClutter-v0``.

Layouts always solvable (an independent breadth-first search on ``edge_free``);
seeded determinism with every disturbance on (and a sibling: another seed differs);
gymnasium's checker; the task needs sensing (a policy that ignores the rays crashes
in high density and succeeds without clutter); a privileged lattice path flown
through ``edge_free`` arrives without contact; contact ends an episode; mass and
thrust errors change the hover by the analytic amount.
"""

from __future__ import annotations

import warnings
from collections import deque

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import sim  # noqa: F401  (registers the ids)
from sim.clutter.config import ClutterConfig, ClutterConfigError
from sim.clutter.task import ClutterTask
from sim.core.lattice import THESIS_MOVES
from sim.core.scene import Cylinder, Scene

ENV_ID = "mjpath/UavClutter-v0"
AXIS_ACTIONS = {0: (4, 5), 1: (2, 3), 2: (0, 1)}


def straight_action(task: ClutterTask) -> int:
    """Toward the goal along the axis of largest setpoint error, blind to the rays."""
    e = task.goal_index - task.setpoint_index
    axis = int(np.argmax(np.abs(e)))
    return AXIS_ACTIONS[axis][0 if e[axis] > 0 else 1]


def bfs_path(edge_free: np.ndarray, start: np.ndarray, goal: np.ndarray) -> list[int] | None:
    """Actions of a shortest lattice path on ``edge_free`` (None when unreachable)."""
    start, goal = tuple(int(v) for v in start), tuple(int(v) for v in goal)
    parent = {start: None}
    queue = deque([start])
    while queue:
        cell = queue.popleft()
        if cell == goal:
            actions = []
            while parent[cell] is not None:
                cell, a = parent[cell]
                actions.append(a)
            return actions[::-1]
        for a in range(6):
            if edge_free[cell][a]:
                nxt = tuple(int(v) for v in np.add(cell, THESIS_MOVES[a]))
                if nxt not in parent:
                    parent[nxt] = (cell, a)
                    queue.append(nxt)
    return None


@pytest.mark.parametrize("density", ["low", "medium", "high"])
def test_every_layout_is_solvable_on_edge_free(density):
    task = ClutterTask(ClutterConfig(density=density))
    rng = np.random.default_rng(1)
    for _ in range(15):
        task.reset(rng)
        edges = task.edge_free()
        assert edges.shape == (*task.lattice_shape, 6)
        assert bfs_path(edges, task.setpoint_index, task.goal_index) is not None
        assert len(task.scene.obstacles) == task.cfg.n_obstacles


def test_the_solvability_check_can_fail():
    """Sibling: a wall of trees across the workspace leaves no path, and BFS says so."""
    task = ClutterTask(ClutterConfig(density=1.0))
    wall = tuple(Cylinder((3.0, y, 1.0), 0.15, 2.0) for y in np.linspace(0.15, 5.85, 21))
    scene = Scene((6.0, 6.0, 2.0), 0.25, (0.25, 3.0, 1.0), (5.5, 3.0, 1.0), wall)
    task.reset_to(scene, np.random.default_rng(0))
    assert bfs_path(task.edge_free(), task.setpoint_index, task.goal_index) is None


def test_edge_free_is_mujoco_truth_with_the_margin():
    task = ClutterTask(ClutterConfig(density="medium"))
    task.reset(np.random.default_rng(4))
    edges = task.edge_free()
    rng = np.random.default_rng(0)
    world = task.world
    assert world.scene.robot_radius == pytest.approx(task.vehicle.radius + 0.05)
    for _ in range(200):
        i = rng.integers(0, task.lattice_shape)
        a = int(rng.integers(6))
        j = i + THESIS_MOVES[a]
        inside = bool(task.lattice.contains(j))
        a_pos, b_pos = task.lattice.position(i), task.lattice.position(j)
        free = inside and world.segment_free(a_pos, b_pos)
        assert edges[tuple(i)][a] == free


def test_a_seed_gives_the_same_bytes_with_every_disturbance_on():
    kwargs = dict(density="high", wind=2.0, mass_error=0.1, thrust_error=0.1, range_noise=0.02,
                  dropout=0.1, latency=1, max_steps=40)  # fmt: skip

    def run(seed: int) -> list[bytes]:
        env = gym.make(ENV_ID, **kwargs)
        obs, _ = env.reset(seed=seed)
        out = [obs.tobytes()]
        actions = np.random.default_rng(5).integers(0, 6, size=120)
        for a in actions:
            obs, r, term, trunc, _ = env.step(int(a))
            out.append(obs.tobytes() + np.float64(r).tobytes())
            if term or trunc:
                obs, _ = env.reset()
                out.append(obs.tobytes())
        return out

    assert run(3) == run(3)
    assert run(3) != run(4)  # sibling: the comparison sees a different seed


def test_layouts_do_not_depend_on_the_disturbance_options():
    plain = ClutterTask(ClutterConfig(density="medium"))
    windy = ClutterTask(ClutterConfig(density="medium", wind=4.0, range_noise=0.05, latency=1))
    a, b = np.random.default_rng(9), np.random.default_rng(9)
    for _ in range(3):
        plain.reset(a)
        windy.reset(b)
        assert plain.scene == windy.scene


def test_gymnasium_check_env_passes_without_warnings():
    for vehicle in ("point", "quadrotor"):
        env = gym.make(ENV_ID, vehicle=vehicle, wind=2.0, range_noise=0.02, dropout=0.05)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            check_env(env.unwrapped, skip_render_check=True)


def _straight_episodes(density: str, vehicle: str, n: int) -> tuple[int, int]:
    task = ClutterTask(ClutterConfig(density=density, vehicle=vehicle))
    rng = np.random.default_rng(11)
    crashes = successes = 0
    for _ in range(n):
        task.reset(rng)
        while True:
            _, r = task.step(straight_action(task))
            if r.terminated or r.truncated:
                break
        crashes += r.collided
        successes += r.success
    return crashes, successes


@pytest.mark.parametrize("vehicle", ["point", "quadrotor"])
def test_a_policy_blind_to_the_rays_crashes_in_high_density(vehicle):
    crashes, _ = _straight_episodes("high", vehicle, 30)
    assert crashes >= 15  # the task needs sensing


@pytest.mark.parametrize("vehicle", ["point", "quadrotor"])
def test_the_same_policy_succeeds_without_clutter(vehicle):
    """Sibling: the blind policy is not simply broken; with nothing to hit it arrives."""
    crashes, successes = _straight_episodes("none", vehicle, 10)
    assert crashes == 0 and successes == 10


@pytest.mark.parametrize("vehicle", ["point", "quadrotor"])
def test_a_lattice_path_on_edge_free_flies_to_the_goal_without_contact(vehicle):
    task = ClutterTask(ClutterConfig(density="high", vehicle=vehicle, max_steps=1000))
    rng = np.random.default_rng(2)
    for _ in range(4):
        task.reset(rng)
        path = bfs_path(task.edge_free(), task.setpoint_index, task.goal_index)
        for a in path:
            _, r = task.step(a)
            # hold the setpoint until the vehicle is within 2 cm of it (out-of-lattice hold)
            for _ in range(30):
                if r.terminated or np.linalg.norm(task.setpoint - task.position) < 0.02:
                    break
                _, r = task.hold()
            assert not r.collided
            if r.terminated:
                break
        assert r.success


def test_flying_into_a_tree_ends_the_episode_with_the_contact_penalty():
    task = ClutterTask(ClutterConfig(density=0.1))
    tree = Cylinder((1.5, 3.0, 1.0), 0.2, 2.0)
    scene = Scene((6.0, 6.0, 2.0), 0.25, (0.25, 3.0, 1.0), (5.5, 3.0, 1.0), (tree,))
    obs = task.reset_to(scene, np.random.default_rng(0))
    # the forward ray (index 16: elevation 0, azimuth 0) sees the tree's face at 1.25 - 0.2 m
    assert obs[9 + 16] * task.max_range == pytest.approx(1.5 - 0.2 - 0.25, abs=1e-6)
    for _ in range(40):
        _, r = task.step(4)
        if r.terminated:
            break
    assert r.collided and not r.success
    assert r.collision == -10.0
    assert r.reward == pytest.approx(r.progress + r.step_cost + r.collision + r.goal)
    assert task.position[0] < 1.5 - 0.2  # stopped at the tree's face, not through it


@pytest.mark.parametrize("field", ["mass_error", "thrust_error"])
def test_mass_and_thrust_errors_sag_the_hover_by_the_analytic_amount(field):
    task = ClutterTask(ClutterConfig(density="none", **{field: 0.3}))
    task.reset(np.random.default_rng(0))
    v = task.vehicle
    for _ in range(30):
        v.fly(task.setpoint, np.zeros(6), task.cfg.substeps)
    m0, g, kp = 0.5, 9.81, 40.0
    f_m, f_t = task.mass_factor, task.thrust_factors[0]
    assert (f_m if field == "mass_error" else f_t) != 1.0
    # f_t kp e = m0 g (f_t - f_m): the thrust factor scales the PD and its feed-forward
    expected = m0 * g * (f_t - f_m) / (f_t * kp)
    assert task.position[2] - task.setpoint[2] == pytest.approx(expected, abs=1e-4)
    assert abs(expected) > 0.005  # sibling: the error moved the hover measurably


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [({"density": "dense"}, "density"), ({"density": 3.0}, "density"),
     ({"vehicle": "plane"}, "vehicle"), ({"latency": 2}, "latency"), ({"wind": -1}, "wind"),
     ({"cell": 0.35}, "cell"), ({"dropout": 2}, "dropout"), ({"speed": 1}, "speed")],
)  # fmt: skip
def test_bad_options_raise_one_error_naming_the_field(kwargs, field):
    with pytest.raises(ClutterConfigError, match=f"^{field}:"):
        gym.make(ENV_ID, **kwargs)


def test_the_dm_control_twin_steps():
    from sim import suite

    env = suite.load("uav", "clutter", task_kwargs={"random": 0, "density": "low"})
    ts = env.reset()
    assert set(ts.observation) == {"goal", "velocity", "setpoint", "ranges"}
    for _ in range(5):
        ts = env.step(np.int64(4))
    assert np.isfinite(ts.reward) and ts.observation["ranges"].shape == (50,)


@pytest.mark.parametrize("vehicle", ["point", "quadrotor"])
def test_the_observation_is_the_documented_table(vehicle):
    """NumPy oracle of the env's table against the compiled kernel, mid-flight."""
    task = ClutterTask(ClutterConfig(density="medium", vehicle=vehicle, wind=3.0))
    task.reset(np.random.default_rng(6))
    for a in (4, 4, 2, 4, 0, 4):
        obs, r = task.step(a)
        if r.terminated:
            break
    v = task.vehicle
    yaw = v.yaw
    c, s = np.cos(yaw), np.sin(yaw)
    to_body = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
    p = task.position
    scan = task.last_scan
    expected = np.concatenate([
        to_body @ (task.goal_position - p), to_body @ v.velocity, to_body @ (task.setpoint - p),
        scan.distances / task.max_range,
    ])  # fmt: skip
    low, high = task.observation_bounds()
    np.testing.assert_allclose(obs, np.clip(expected, low, high).astype(np.float32), atol=1e-6)
    assert np.abs(obs[3:6]).max() > 0.01  # in motion: the velocity part is not trivially zero
    np.testing.assert_array_equal(scan.origin, p)
    assert (scan.distances[~scan.hit] == task.max_range).all()


def test_actions_move_the_setpoint_in_the_thesis_order_and_stop_at_the_lattice_edge():
    task = ClutterTask(ClutterConfig(density="none"))
    task.reset(np.random.default_rng(0))
    for a, offset in enumerate(THESIS_MOVES):
        before = task.setpoint_index
        task.move_setpoint(a)
        np.testing.assert_array_equal(task.setpoint_index - before, offset)
        np.testing.assert_array_equal(task.setpoint, task.lattice.position(task.setpoint_index))
        task.move_setpoint(a ^ 1)  # the opposite move (0 <-> 1, 2 <-> 3, 4 <-> 5)
        np.testing.assert_array_equal(task.setpoint_index, before)
    for _ in range(task.lattice_shape[2] + 2):
        task.move_setpoint(0)
    assert task.setpoint_index[2] == task.lattice_shape[2] - 1  # kept at the top face


@pytest.mark.parametrize("vehicle", ["point", "quadrotor"])
def test_stable_baselines3_check_env_passes_with_every_disturbance_on(vehicle):
    pytest.importorskip("stable_baselines3", reason="SB3 comes with make setup-bench")
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make(ENV_ID, vehicle=vehicle, wind=2.0, mass_error=0.1, thrust_error=0.1,
                   range_noise=0.01, dropout=0.05, latency=1)  # fmt: skip
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_check_env(env.unwrapped, warn=True)

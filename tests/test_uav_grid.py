"""The UAV waypoint task (thesis experiment D): step rule, rewards, layouts, observations."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from scipy import sparse
from scipy.sparse.csgraph import shortest_path

import sim  # noqa: F401  (registers the ids)
from sim.core.lattice import THESIS_MOVES
from sim.core.layouts import random_scene, solvable
from sim.core.scene import Box, Cylinder, Scene
from sim.core.world import World
from sim.envs.uav_grid import UavGridEnv
from sim.envs.uav_sensor import OBS_SIZE

UAV_IDS = [f"mjpath/UavGrid-D{k}-v0" for k in (1, 2, 3, 4)] + [
    "mjpath/UavGrid-D4T1-v0",
    "mjpath/UavSensor-v0",
]
LAM = 3.0


def _d4_scene(start=(0.0, 1.5, 1.5), goal=(3.0, 1.5, 1.5)) -> Scene:
    """D4 at delta 0.5 with a cylinder right in front of the start."""
    cylinders = (Cylinder((0.5, 1.5, 1.5), 0.3, LAM), Cylinder((2.5, 0.5, 1.5), 0.3, LAM))
    return Scene((LAM,) * 3, 0.5, start, goal, cylinders, 0.05)


def _env(env_id="mjpath/UavGrid-D4-v0", **kwargs) -> UavGridEnv:
    return gym.make(env_id, **kwargs).unwrapped


@pytest.mark.parametrize("mode", ["kinematic", "dynamic"])
def test_refused_move_keeps_the_position_and_is_counted(mode):
    env = _env(mode=mode)
    obs, _ = env.reset(seed=0, options={"scene": _d4_scene()})
    before = obs[:3].copy()
    obs, reward, terminated, truncated, info = env.step(4)  # forward: into the cylinder
    assert info["collision"] and not info["out_of_bounds"] and info["collisions"] == 1
    np.testing.assert_array_equal(obs[:3], before)
    d = math.dist(before, (3.0, 1.5, 1.5))
    assert reward == pytest.approx(-1 - d / 10)
    assert not terminated and not truncated
    obs, *_, info = env.step(4)
    assert info["collisions"] == 2
    if mode == "dynamic":
        np.testing.assert_allclose(info["position"], before, atol=1e-9)  # put back at rest


def test_move_out_of_the_workspace_is_refused_but_not_a_collision():
    env = _env()
    obs, _ = env.reset(seed=0, options={"scene": _d4_scene()})
    obs2, reward, _, _, info = env.step(5)  # backward from x = 0
    assert info["out_of_bounds"] and not info["collision"] and info["collisions"] == 0
    np.testing.assert_array_equal(obs2[:3], obs[:3])
    assert reward == pytest.approx(-1 - info["distance"] / 10)


def test_a_free_move_changes_exactly_one_coordinate_by_delta():
    env = _env()
    obs, _ = env.reset(seed=0, options={"scene": _d4_scene()})
    for action, change in ((0, (0, 0, 0.5)), (2, (0, 0.5, 0)), (4, (0.5, 0, 0))):
        new, *_, info = env.step(action)
        assert not info["collision"] and not info["out_of_bounds"]
        np.testing.assert_allclose(new[:3] - obs[:3], change, atol=1e-6)
        obs = new


@pytest.mark.parametrize("mode", ["kinematic", "dynamic"])
def test_goal_reward_fires_within_sigma_and_terminates(mode):
    env = _env(mode=mode)
    scene = _d4_scene(start=(2.5, 2.0, 1.0), goal=(3.0, 2.0, 1.0))
    env.reset(seed=0, options={"scene": scene})
    _obs, reward, terminated, truncated, info = env.step(4)
    assert info["distance"] <= env.config.tolerance
    assert reward == 10.0 and terminated and not truncated and info["is_success"]
    assert info["optimal_steps"] == 1 and info["optimal_length"] == pytest.approx(0.5)
    if mode == "dynamic":
        assert np.linalg.norm(info["position"] - (3.0, 2.0, 1.0)) < 0.02  # the PD arrived


@pytest.mark.parametrize("reward_mode", ["thesis", "progress"])
@pytest.mark.parametrize("env_id", UAV_IDS)
def test_reward_terms_sum_to_the_reward(env_id, reward_mode):
    env = _env(env_id, reward_mode=reward_mode)
    env.reset(seed=1)
    keys = ("reward_step", "reward_distance", "reward_progress", "reward_collision", "reward_goal")
    for a in np.random.default_rng(0).integers(0, 6, size=300):
        before = env.task.position
        _, reward, terminated, truncated, info = env.step(a)
        assert reward == pytest.approx(sum(info[k] for k in keys), abs=1e-12)
        if reward_mode == "progress":
            progress = (
                math.dist(before, env.task.scene.goal) - info["distance"]
            ) / env.config.delta
            assert info["reward_progress"] == pytest.approx(progress)
            assert info["reward_collision"] == (-0.1 if info["collision"] else 0.0)
        if terminated or truncated:
            env.reset()


def test_max_steps_truncates():
    env = _env("mjpath/UavGrid-D1-v0")
    assert env.config.max_steps == 100
    env.reset(seed=0)
    for t in range(100):
        _, _, terminated, truncated, info = env.step(5)  # backward: never reaches the goal
        assert not terminated
        assert truncated == (t == 99)
    assert info["optimal_steps"] >= 4


@pytest.mark.parametrize("env_id", ["mjpath/UavGrid-D3-v0", "mjpath/UavGrid-D4-v0"])
def test_layouts_differ_between_episodes_and_are_solvable(env_id):
    env = _env(env_id)
    layouts = set()
    for seed in range(12):
        obs, _ = env.reset(seed=seed if seed < 2 else None)
        scene = env.task.scene
        layouts.add(scene.obstacles)
        assert obs[:3].tolist() == pytest.approx(scene.start) and scene.start[0] == 0.0
        assert scene.goal[0] == LAM
        assert solvable(env.task.world, scene.start, scene.goal)
        assert env.optimal_steps() >= round(LAM / env.config.delta)
    assert len(layouts) == 12


def _episodes(env: UavGridEnv, seeds: list[int | None]) -> list[Scene]:
    scenes = []
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        assert obs[:3].tolist() == pytest.approx(env.task.scene.start)
        scenes.append(env.task.scene)
    return scenes


@pytest.mark.parametrize("env_id", ["mjpath/UavGrid-D3-v0", "mjpath/UavGrid-D4-v0"])
def test_layout_episodes_keeps_the_obstacles_for_exactly_k_episodes(env_id, monkeypatch):
    env = _env(env_id, delta=0.5, layout_episodes=3)
    scenes = _episodes(env, [0] + [None] * 8)
    groups = [scenes[i : i + 3] for i in range(0, 9, 3)]
    for group in groups:
        assert len({s.obstacles for s in group}) == 1
        assert len({(s.start, s.goal) for s in group}) == 3
    assert len({g[0].obstacles for g in groups}) == 3
    for scene in scenes:
        assert scene.start[0] == 0.0 and scene.goal[0] == LAM
        assert solvable(World(scene), scene.start, scene.goal)  # asked afresh
    # a kept layout asks MuJoCo nothing: the obstacles' edge tables are reused
    (new,) = _episodes(env, [None])
    calls = []
    real = World._edges_free
    monkeypatch.setattr(World, "_edges_free", lambda *a: calls.append(1) or real(*a))
    kept = _episodes(env, [None, None])
    assert calls == [] and kept[0].obstacles == kept[1].obstacles == new.obstacles


def test_a_kept_layout_episode_equals_the_same_scene_given_fresh():
    """Observations (blocked flags included), rewards and optimal steps are those of
    a new env on that very scene: nothing per-episode is left over from the last one."""
    env = _env(obs_mode="relative", observe_blocked=True, layout_episodes=4)
    fresh = _env(obs_mode="relative", observe_blocked=True)
    rng = np.random.default_rng(0)
    env.reset(seed=5)
    for _ in range(3):
        obs, _ = env.reset()
        ref, _ = fresh.reset(options={"scene": env.task.scene})
        np.testing.assert_array_equal(obs, ref)
        assert env.optimal_steps() == fresh.optimal_steps()
        for a in rng.integers(0, 6, size=40):
            out, ref = env.step(a), fresh.step(a)
            np.testing.assert_array_equal(out[0], ref[0])
            assert out[1:] == ref[1:]


def test_a_seeded_reset_always_draws_a_fresh_layout():
    env, plain = _env(layout_episodes=3), _env()
    first = _episodes(env, [0, None])
    seeded = _episodes(env, [1, None, None, None])
    assert seeded[0].obstacles != first[0].obstacles
    assert seeded[0] == _episodes(plain, [1])[0]  # seeded episodes do not depend on k
    assert seeded[1].obstacles == seeded[2].obstacles == seeded[0].obstacles
    assert seeded[3].obstacles != seeded[0].obstacles


def test_default_layout_episodes_draws_the_same_scenes_as_before():
    """k = 1 is the old reset: random_scene on the env's generator, every episode."""
    seeds = [4, None, None, None, None, 9, None]
    default, one = _env(), _env(layout_episodes=1)
    digests = [s.digest() for s in _episodes(default, seeds)]
    assert [s.digest() for s in _episodes(one, seeds)] == digests
    expected = []
    for seed in seeds:
        if seed is not None:
            rng, _ = gym.utils.seeding.np_random(seed)
        scene = random_scene(default.config.layout, rng, default.task.layout_config)
        expected.append(scene.digest())
    assert digests == expected


def test_a_given_scene_counts_as_an_episode_of_its_obstacles():
    env = _env(layout_episodes=2)
    env.reset(seed=0, options={"scene": _d4_scene()})
    (kept,) = _episodes(env, [None])  # its obstacles, new endpoints
    assert kept.obstacles == _d4_scene().obstacles
    assert solvable(World(kept), kept.start, kept.goal)
    (new,) = _episodes(env, [None])  # served two episodes: a new layout
    assert new.obstacles != kept.obstacles
    env.reset(options={"scene": new})  # the second episode on its obstacles
    assert _episodes(env, [None])[0].obstacles != new.obstacles


@pytest.mark.parametrize("bad", [0, -2, 1.5, True, "3"])
def test_bad_layout_episodes_are_refused(bad):
    with pytest.raises(ValueError, match="layout_episodes"):
        gym.make("mjpath/UavGrid-D4-v0", layout_episodes=bad)


def test_a_move_that_would_jump_a_thin_cylinder_is_refused():
    env = _env(cylinder_radius=0.02)
    thin = (Cylinder((0.25, 1.5, 1.5), 0.02, LAM), Cylinder((2.0, 0.5, 1.5), 0.02, LAM))
    scene = Scene((LAM,) * 3, 0.5, (0.0, 1.5, 1.5), (3.0, 1.5, 1.5), thin, 0.05)
    env.reset(seed=0, options={"scene": scene})
    world = env.task.world
    assert not world.collides((0.0, 1.5, 1.5)) and not world.collides((0.5, 1.5, 1.5))
    obs, _, _, _, info = env.step(4)
    assert info["collision"] and obs[0] == 0.0


def test_step_rule_equals_mujoco_segment_queries():
    env = _env()
    rng = np.random.default_rng(0)
    for seed in range(3):
        env.reset(seed=seed)
        world, lattice = env.task.world, env.task.world.lattice
        free = np.argwhere(~world.occupancy())
        for index in free[rng.choice(len(free), size=60)]:
            for action in range(6):
                env.task.index = [int(v) for v in index]
                a = lattice.position(index)
                target = index + THESIS_MOVES[action]
                collision, out = env.task.move(action)
                assert out == (not lattice.contains(target))
                if not out:
                    assert collision == (not world.segment_free(a, lattice.position(target)))


def test_optimal_steps_equal_an_independent_shortest_path():
    env = _env("mjpath/UavGrid-D4T1-v0")
    for seed in range(3):
        env.reset(seed=seed)
        world = env.task.world
        shape, n = world.lattice.shape, world.lattice.size
        legal = world.edges_free(THESIS_MOVES)  # all six directions, asked afresh
        flat = np.arange(n).reshape(shape)
        rows, cols = [], []
        for k, move in enumerate(THESIS_MOVES):
            src = np.argwhere(legal[..., k])
            rows.append(flat[tuple(src.T)])
            cols.append(flat[tuple((src + move).T)])
        graph = sparse.csr_matrix(
            (np.ones(sum(map(len, rows))), (np.concatenate(rows), np.concatenate(cols))), (n, n)
        )
        start = flat[env.task.start_index]
        dist = shortest_path(graph, unweighted=True, indices=start)
        assert env.optimal_steps() == dist[flat[env.task.goal_index]]


def test_empty_workspace_optimal_path_is_the_manhattan_distance():
    env = _env("mjpath/UavGrid-D2-v0")
    for seed in range(5):
        env.reset(seed=seed)
        manhattan = np.abs(np.subtract(env.task.goal_index, env.task.start_index)).sum()
        assert env.optimal_steps() == manhattan


def test_thesis_observation_tables():
    env = _env()
    obs, _ = env.reset(seed=0, options={"scene": _d4_scene()})
    a = np.array([0.0, 1.5, 1.5])
    expected = [*a, 3.0, 1.5, 1.5]
    for c in env.task.scene.cylinders:
        expected += [c.center[0], c.center[1], math.hypot(*(a[:2] - c.center[:2])) - 0.3]
    np.testing.assert_allclose(obs, expected, rtol=1e-6)
    env3 = _env("mjpath/UavGrid-D3-v0")
    obs, _ = env3.reset(seed=0)
    (box,) = env3.task.scene.boxes
    low = np.subtract(box.center, box.half_extents)
    np.testing.assert_allclose(obs[6:9], low, rtol=1e-6)
    np.testing.assert_allclose(obs[9:12], low + 1.5, rtol=1e-6)
    assert _env("mjpath/UavGrid-D1-v0").observation_space.shape == (6,)


def test_relative_observation_is_the_thesis_one_seen_from_the_agent():
    thesis, rel = _env(), _env(obs_mode="relative")
    for seed in range(3):
        t, _ = thesis.reset(seed=seed)
        r, _ = rel.reset(seed=seed)
        for _ in range(20):
            a = np.concatenate([t[:3], t[3:6] - t[:3]])
            for k in range(2):
                o = t[6 + 3 * k : 9 + 3 * k]
                a = np.concatenate([a, o[:2] - t[:2], o[2:]])
            np.testing.assert_allclose(r, a / LAM, atol=1e-6)
            action = thesis.np_random.integers(6)
            t, *_ = thesis.step(action)
            r, *_ = rel.step(action)
            assert r in rel.observation_space


@pytest.mark.parametrize("env_id", ["mjpath/UavGrid-D3-v0", "mjpath/UavGrid-D4-v0"])
def test_blocked_flags_predict_exactly_which_moves_are_refused(env_id):
    env = _env(env_id, obs_mode="relative", observe_blocked=True)
    plain = _env(env_id, obs_mode="relative")
    assert env.observation_space.shape[0] == plain.observation_space.shape[0] + 6
    refused = 0
    for seed in range(3):
        obs, _ = env.reset(seed=seed)
        plain_obs, _ = plain.reset(seed=seed)
        for _ in range(60):
            assert obs in env.observation_space
            np.testing.assert_array_equal(obs[:-6], plain_obs)
            flags = obs[-6:].copy()
            action = int(env.np_random.integers(6))
            obs, *_, info = env.step(action)
            plain_obs, *_ = plain.step(action)
            assert flags[action] == float(info["collision"] or info["out_of_bounds"])
            refused += int(flags[action])
    assert refused > 0
    with pytest.raises(ValueError, match="observe_blocked"):
        gym.make("mjpath/UavSensor-v0", observe_blocked=True)


def test_sensor_observation_has_a_fixed_size_and_sees_walls_and_obstacles():
    env = _env("mjpath/UavSensor-v0")
    counts = set()
    for seed in range(6):
        obs, _ = env.reset(seed=seed)
        counts.add(len(env.task.scene.obstacles))
        assert obs.shape == (OBS_SIZE,)
        patch = obs[3:30].reshape(3, 3, 3)
        assert patch[1, 1, 1] == 0.0
        assert (patch[0] == 1.0).all()  # the start is on x = 0: x - delta is outside
        world, index = env.task.world, np.array(env.task.index)
        occ = world.occupancy()
        for off in np.argwhere(np.ones((3, 3, 3))) - 1:
            j = index + off
            inside = world.lattice.contains(j)
            assert patch[tuple(off + 1)] == (occ[tuple(j)] if inside else 1.0)
        rays = obs[30:]
        assert ((rays > 0) & (rays <= 1)).all()
    assert len(counts) > 1  # the clutter really varies


def test_unknown_arguments_and_bad_scenes_are_refused():
    with pytest.raises(TypeError, match="unknown UavGrid argument"):
        gym.make("mjpath/UavGrid-D4-v0", lamda=3.0)
    with pytest.raises(ValueError, match="obs_mode"):
        gym.make("mjpath/UavGrid-D4-v0", obs_mode="pixels")
    env = _env()
    bad = Scene((LAM,) * 3, 0.5, (0.0, 1.5, 1.5), (3.0, 1.5, 1.5), (), 0.05)
    with pytest.raises(ValueError, match="do not fit"):
        env.reset(options={"scene": bad})  # no cylinders for a D4 observation
    off = _d4_scene(start=(0.0, 1.25, 1.5))
    with pytest.raises(ValueError, match="not a waypoint"):
        env.reset(options={"scene": off})
    boxy = Scene((LAM,) * 3, 0.5, (0.0, 1.5, 1.5), (3.0, 1.5, 1.5), (Box((1.5,) * 3, (1,) * 3),))
    with pytest.raises(ValueError):
        env.reset(options={"scene": boxy})


def _pd_flight(start, target, steps, kp, kd, speed_limit=math.inf, dt=0.002, m=0.5, g=9.81):
    """The dynamic step's flight by hand: PD + gravity feed-forward, the motors' +-10 N
    clip, semi-implicit Euler (MuJoCo's integrator for a force-driven slide joint)."""
    x, v = np.array(start, float), np.zeros(3)
    for _ in range(steps):
        v_cmd = (kp / kd) * (np.asarray(target) - x)
        speed = np.linalg.norm(v_cmd)
        if speed > speed_limit:
            v_cmd *= speed_limit / speed
        f = np.clip(kd * (v_cmd - v) + [0.0, 0.0, m * g], -10.0, 10.0)
        v = v + dt * (f - [0.0, 0.0, m * g]) / m
        x = x + dt * v
    return x


def test_dynamic_step_is_the_pd_flight_through_sim_control(monkeypatch):
    """One dynamic action equals the PD flight computed by hand, and every force comes
    from sim.uav.control.UavController (no second copy of the law in the env)."""
    import sim.uav.control

    calls = []
    real = sim.uav.control.UavController.hold_forces
    monkeypatch.setattr(
        sim.uav.control.UavController,
        "hold_forces",
        lambda self, *a: calls.append(1) or real(self, *a),
    )
    env = _env(mode="dynamic", flight_time=0.3)
    env.reset(seed=0, options={"scene": _d4_scene()})
    *_, info = env.step(0)  # up by 0.5 m: the first 0.1 s saturate the z motor
    assert not info["collision"] and len(calls) == 150
    kd = 2 * math.sqrt(30.0 * 0.5)
    expected = _pd_flight((0.0, 1.5, 1.5), (0.0, 1.5, 2.0), 150, 30.0, kd)
    np.testing.assert_allclose(info["position"], expected, atol=1e-9)
    assert 0.05 < expected[2] - 1.5 < 0.45  # mid-flight, not at either end
    # the comparison can fail: the controller's default speed limit or damping would
    # fly a measurably different path
    for other in (
        _pd_flight((0.0, 1.5, 1.5), (0.0, 1.5, 2.0), 150, 30.0, kd, speed_limit=1.5),
        _pd_flight((0.0, 1.5, 1.5), (0.0, 1.5, 2.0), 150, 30.0, 6.0),
    ):
        assert np.abs(other - info["position"]).max() > 1e-3

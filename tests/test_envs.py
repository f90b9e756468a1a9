"""Every registered mjpath env: gymnasium's checker, vector envs, determinism, and
the thesis semantics of CartPole, Cubli and ArmReach (the UAV task: test_uav_grid.py)."""

from __future__ import annotations

import inspect
import math
import pydoc
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env, data_equivalence

import sim  # noqa: F401  (registers the ids)
from sim.core.scene import Box
from sim.envs import env_ids
from sim.envs.cartpole import CartPoleEnv

IDS = env_ids()
EXPECTED = {
    "mjpath/CartPole-v0",
    "mjpath/Cubli-v0",
    "mjpath/ArmReach-v0",
    "mjpath/ArmReachObstacles-v0",
    "mjpath/UavGrid-D1-v0",
    "mjpath/UavGrid-D2-v0",
    "mjpath/UavGrid-D3-v0",
    "mjpath/UavGrid-D4-v0",
    "mjpath/UavGrid-D4T1-v0",
    "mjpath/UavSensor-v0",
}


def test_every_issue_id_is_registered():
    assert EXPECTED <= set(IDS)
    assert all(i in gym.registry for i in IDS)


@pytest.mark.parametrize("env_id", IDS)
def test_check_env_passes_without_warnings(env_id):
    env = gym.make(env_id)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=True)
    assert env.observation_space.dtype == np.float32
    env.close()


SPEC_SECTIONS = (
    "Action Space",
    "Observation Space",
    "Rewards",
    "Starting State",
    "Episode End",
    "Arguments",
    "Version History",
)


def _spec_problems(doc: str | None) -> list[str]:
    """What a class docstring lacks to be a Gymnasium-style spec (empty: nothing)."""
    text = inspect.cleandoc(doc or "")
    lines = text.splitlines()
    problems = []
    sections: dict[str, str] = {}
    for title in SPEC_SECTIONS:
        at = [i for i, line in enumerate(lines[:-1]) if line == title]
        if not at or set(lines[at[0] + 1]) != {"-"}:
            problems.append(f"no {title!r} section")
            continue
        rest = lines[at[0] + 2 :]
        end = next((i for i, line in enumerate(rest[:-1]) if set(rest[i + 1]) == {"-"}), len(rest))
        sections[title] = "\n".join(rest[:end])
    if "Action Space" in sections and "Discrete(" not in sections["Action Space"]:
        problems.append("the Action Space section names no space")
    if "Observation Space" in sections and "index" not in sections["Observation Space"]:
        problems.append("the Observation Space section has no index table")
    if "Version History" in sections and "* v" not in sections["Version History"]:
        problems.append("the Version History lists no version")
    if "module docstring" in text:
        problems.append("it points at the module docstring")
    return problems


@pytest.mark.parametrize("env_id", IDS)
def test_help_of_every_env_shows_its_spec(env_id):
    env = gym.make(env_id)
    cls = type(env.unwrapped)
    assert _spec_problems(cls.__doc__) == []
    shown = pydoc.render_doc(env.unwrapped, renderer=pydoc.plaintext)  # what help() prints
    assert all(title in shown for title in SPEC_SECTIONS)
    env.close()


def test_the_spec_check_catches_a_missing_spec():
    assert (
        len(_spec_problems('"""See the module docstring (the spec)."""')) == len(SPEC_SECTIONS) + 1
    )
    no_history = CartPoleEnv.__doc__.split("Version History")[0]
    assert _spec_problems(no_history) == ["no 'Version History' section"]
    no_table = CartPoleEnv.__doc__.replace("index", "row")
    assert _spec_problems(no_table) == ["the Observation Space section has no index table"]


def test_make_works_through_the_module_prefix_without_importing_sim():
    code = (
        "import gymnasium as gym; "
        "env = gym.make('sim.envs:mjpath/UavGrid-D4-v0'); "
        "obs, _ = env.reset(seed=0); assert obs.shape == (12,)"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)


def _rollout(env: gym.Env, seed: int, steps: int) -> list:
    env.action_space.seed(seed)
    trace = [env.reset(seed=seed)]
    for _ in range(steps):
        out = env.step(env.action_space.sample())
        trace.append(out)
        if out[2] or out[3]:
            trace.append(env.reset())
    return trace


@pytest.mark.parametrize("env_id", IDS)
def test_same_seed_gives_identical_rollouts(env_id):
    steps = 200 if env_id == "mjpath/Cubli-v0" else 500  # Cubli: 50 physics steps each
    a, b = gym.make(env_id), gym.make(env_id)
    ta, tb = _rollout(a, 7, steps), _rollout(b, 7, steps)
    assert len(ta) == len(tb)
    for x, y in zip(ta, tb, strict=True):
        assert data_equivalence(x, y), (x, y)
    tc = _rollout(gym.make(env_id), 8, 50)
    assert not all(data_equivalence(x, y) for x, y in zip(ta, tc, strict=False))


@pytest.mark.parametrize("env_id", IDS)
def test_sync_vector_env_steps(env_id):
    envs = gym.vector.SyncVectorEnv([lambda: gym.make(env_id)] * 2)
    obs, _ = envs.reset(seed=3)
    assert obs.shape == (2, *envs.single_observation_space.shape)
    for _ in range(30):
        obs, reward, _terminated, _truncated, _ = envs.step(envs.action_space.sample())
        assert obs in envs.observation_space and reward.shape == (2,)
    envs.close()


@pytest.mark.parametrize("env_id", IDS)
def test_async_vector_env_steps(env_id):
    envs = gym.vector.AsyncVectorEnv([lambda: gym.make(env_id)] * 2)
    try:
        obs, _ = envs.reset(seed=3)
        for _ in range(20):
            obs, reward, _, _, _ = envs.step(envs.action_space.sample())
        assert obs in envs.observation_space and reward.shape == (2,)
    finally:
        envs.close()


@pytest.mark.parametrize("env_id", [i for i in IDS if "GridNav" not in i])
def test_rgb_array_render_gives_a_frame(env_id):
    from sim.render.gl import gl_available

    ok, why = gl_available()
    if not ok:
        pytest.skip(why)
    env = gym.make(env_id, render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    env.close()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.std() > 1.0  # not a blank image


def test_render_without_a_mode_returns_none_and_bad_modes_are_refused():
    env = gym.make("mjpath/UavGrid-D4-v0")
    env.reset(seed=0)
    assert env.unwrapped.render() is None
    with pytest.raises(ValueError, match="render_mode"):
        CartPoleEnv(render_mode="ansi")


# -- CartPole -------------------------------------------------------------------------
def test_cartpole_reward_is_one_until_the_pole_falls():
    env = gym.make("mjpath/CartPole-v0").unwrapped
    env.reset(seed=0)
    rewards, terminated = [], False
    while not terminated:
        obs, reward, terminated, truncated, _ = env.step(1)  # push right: the pole falls left
        rewards.append(reward)
        assert not truncated
    assert abs(obs[2]) >= math.radians(24) or abs(obs[0]) >= 4.8
    assert rewards[-1] == 0.0 and set(rewards[:-1]) == {1.0}
    assert 5 < len(rewards) < env.max_steps


def test_cartpole_truncates_at_max_steps():
    env = gym.make("mjpath/CartPole-v0", max_steps=3)
    env.reset(seed=0)
    flags = [env.step(i % 2)[3] for i in range(3)]
    assert flags == [False, False, True]


# -- Cubli ----------------------------------------------------------------------------
def test_cubli_braking_from_top_speed_tips_the_cube_onto_its_next_face():
    env = gym.make("mjpath/Cubli-v0").unwrapped
    env.reset(seed=0)
    for a in [0] + [3] * 7:  # cw, then the set point up to 350 rad/s
        env.step(a)
    for _ in range(30):  # 1.5 s: the servo needs ~1 s
        obs, *_ = env.step(0)
    assert obs[0] == pytest.approx(-env.max_speed, rel=0.02)
    assert abs(obs[1]) < 1e-3  # spinning up does not move the cube
    total, terms = 0.0, 0.0
    for _ in range(30):
        obs, reward, terminated, _, info = env.step(2)
        total += reward
        terms += info["reward_dy"] + info["reward_vy"] + info["reward_psi"]
        assert not terminated
    assert obs[1] == pytest.approx(0.15, abs=0.01)  # one edge along +y
    assert obs[3] == pytest.approx(1.5 * math.pi, abs=math.radians(3))  # phi turned -pi/2
    assert abs(obs[0]) < 1.0  # the wheel is locked
    assert total == pytest.approx(terms) and total > 0.2


def test_cubli_slow_wheel_does_not_tip():
    env = gym.make("mjpath/Cubli-v0").unwrapped
    env.reset(seed=0)
    for a in [0, 3, 3, 3]:  # 150 rad/s: below the 227 rad/s the tip needs
        env.step(a)
    for _ in range(25):
        env.step(0)
    for _ in range(30):
        obs, *_ = env.step(2)
    assert abs(obs[1]) < 5e-3


# -- ArmReach -------------------------------------------------------------------------
def _lattice_config(env, goal_q):
    """The start's delta-lattice configuration nearest to goal_q, inside the limits."""
    limits = env.task.limits
    k = np.round((goal_q - env.task.home) / env.config.delta)
    q = env.task.home + env.config.delta * k
    q = np.where(q < limits[:, 0], q + env.config.delta, q)
    return np.where(q > limits[:, 1], q - env.config.delta, q)


def test_arm_goals_are_reachable_within_sigma():
    env = gym.make("mjpath/ArmReach-v0").unwrapped
    for seed in range(25):
        obs, info = env.reset(seed=seed)
        goal = obs[:3].astype(np.float64)
        q = _lattice_config(env, info["goal_q"])
        assert np.linalg.norm(env.task.arm.ee_position(q) - goal) < env.config.sigma
        _, solved = env.task.arm.solve_ik(goal, tol=1e-3)
        assert solved


def test_arm_success_fires_within_sigma():
    env = gym.make("mjpath/ArmReach-v0").unwrapped
    for seed in range(20):
        _, info = env.reset(seed=seed)
        q = _lattice_config(env, info["goal_q"])
        q[2] -= env.config.delta  # one "increase joint 3" away
        arm = env.task.arm
        if arm.is_valid(q) and arm.is_valid(q + [0, 0, env.config.delta]):
            break
    else:
        pytest.fail("no usable goal in 20 seeds")
    task = env.task
    task.q, task.ee = q, task.arm.ee_position(q)
    task.distance = float(np.linalg.norm(task.ee - task.goal))
    _obs, reward, terminated, truncated, info = env.step(4)
    assert info["distance"] < env.config.sigma
    assert reward == 1.0 and terminated and info["is_success"] and not truncated


def test_arm_reward_follows_eq_3_3():
    env = gym.make("mjpath/ArmReach-v0").unwrapped
    env.reset(seed=1)
    for a in np.random.default_rng(0).integers(0, 8, size=100):
        before = env.task.distance
        _, reward, terminated, _, info = env.step(a)
        if terminated:
            break
        assert reward == (-1.0 if info["distance"] >= before else 0.0)


def test_arm_refuses_a_move_into_a_box_and_counts_it():
    env = gym.make("mjpath/ArmReachObstacles-v0").unwrapped
    env.reset(seed=0)
    arm, q = env.task.arm, env.task.q.copy()
    q_next = q + [env.config.delta, 0, 0]  # action 0 turns the base
    tip, tip_next = arm.ee_position(q), arm.ee_position(q_next)
    u = (tip_next - tip) / np.linalg.norm(tip_next - tip)
    box = Box(tuple(tip + u * (0.025 + 0.01 + 0.012)), (0.02, 0.02, 0.02))
    arm.set_boxes([box])
    assert not arm.collides_arm(q) and arm.collides_arm(q_next)
    _, reward, _, _, info = env.step(0)
    assert info["collision"] and info["collisions"] == 1 and reward == -1.0
    np.testing.assert_array_equal(env.task.q, q)


def test_arm_refuses_moves_past_the_joint_limits():
    env = gym.make("mjpath/ArmReach-v0").unwrapped
    env.reset(seed=0)
    limit = env.task.limits[1, 1]  # shoulder
    env.task.q = np.array([0.0, limit - 0.01, 0.3])
    env.task.ee = env.task.arm.ee_position(env.task.q)
    _, _, _, _, info = env.step(2)
    assert info["out_of_limits"] and not info["collision"]
    assert env.task.q[1] == pytest.approx(limit - 0.01)


@pytest.mark.parametrize("env_id", ["mjpath/ArmReach-v0", "mjpath/ArmReachObstacles-v0"])
def test_arm_observe_joints_appends_the_joint_angles(env_id):
    env = gym.make(env_id, observe_joints=True).unwrapped
    plain = gym.make(env_id).unwrapped
    assert env.observation_space.shape[0] == plain.observation_space.shape[0] + 3
    obs, _ = env.reset(seed=4)
    plain_obs, _ = plain.reset(seed=4)
    for a in np.random.default_rng(1).integers(0, 8, size=60):
        np.testing.assert_array_equal(obs[:-3], plain_obs)
        np.testing.assert_allclose(obs[-3:], env.task.q, atol=1e-6)
        assert obs in env.observation_space
        obs, *_ = env.step(int(a))
        plain_obs, *_ = plain.step(int(a))


def test_arm_observe_offset_appends_the_clipped_goal_offset_in_steps():
    env = gym.make("mjpath/ArmReach-v0", observe_joints=True, observe_offset=True).unwrapped
    plain = gym.make("mjpath/ArmReach-v0", observe_joints=True).unwrapped
    obs, _ = env.reset(seed=5)
    plain_obs, _ = plain.reset(seed=5)
    step = env.config.delta * 0.55  # the largest end-effector move of one step (reach 0.55 m)
    for a in np.random.default_rng(2).integers(0, 8, size=40):
        np.testing.assert_array_equal(obs[:-3], plain_obs)
        expected = np.clip((env.task.goal - env.task.ee) / step, -4.0, 4.0)
        np.testing.assert_allclose(obs[-3:], expected, rtol=1e-5, atol=1e-5)
        assert obs in env.observation_space
        obs, *_ = env.step(int(a))
        plain_obs, *_ = plain.step(int(a))


@pytest.mark.parametrize("penalty", [1.0, 3.0])
def test_arm_progress_reward_terms_sum_to_the_reward(penalty):
    env = gym.make("mjpath/ArmReach-v0", reward_mode="progress", refused_penalty=penalty).unwrapped
    env.reset(seed=2)
    refusals = 0
    walk = np.random.default_rng(3).integers(0, 8, size=120)
    for a in np.concatenate([np.full(40, 4), walk]):  # the elbow to its limit, then at random
        before = env.task.distance
        _, reward, terminated, _, info = env.step(int(a))
        parts = info["reward_progress"] + info["reward_refused"] + info["reward_goal"]
        assert reward == pytest.approx(parts) and info["reward_reach"] == 0.0
        refused = info["collision"] or info["out_of_limits"]
        assert info["reward_refused"] == (-penalty if refused else 0.0)
        refusals += refused
        expected = (before - info["distance"]) / env.task.progress_scale - 0.01
        assert info["reward_progress"] == pytest.approx(expected)
        assert -1.5 < info["reward_progress"] < 1.5  # one step moves the ee by <= delta * R
        if terminated:
            break
    assert refusals > 0  # the walk met the limits: the penalty was paid
    with pytest.raises(ValueError, match="reward_mode"):
        gym.make("mjpath/ArmReach-v0", reward_mode="dense")
    with pytest.raises(ValueError, match="refused_penalty"):
        gym.make("mjpath/ArmReach-v0", refused_penalty=-1.0)

"""The batched UavGrid vector env against N single envs (sim.envs.uav_grid_vector).

The reference is gymnasium's own ``SyncVectorEnv`` over N ``gymnasium.make`` single
envs: N plain :class:`UavGridEnv` reset with the same seeds, stepped one by one, with
gymnasium's documented autoreset and info batching. Every step's observations,
rewards, flags and every ``info`` key, mask and dtype must be identical (bitwise).
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import sim  # noqa: F401  (registers the ids)
from sim.envs.uav_grid_vector import UavGridVectorEnv
from sim.uav.batch import vector_norm

# (id, env kwargs, vector steps): short horizons so that every case sees autoresets
CASES = [
    ("mjpath/UavGrid-D1-v0", {}, 400),
    ("mjpath/UavGrid-D3-v0", {"max_steps": 25, "obs_mode": "relative"}, 120),
    ("mjpath/UavGrid-D4-v0", {"max_steps": 40}, 200),
    (  # best-d4's env: relative obs, progress reward, bump sensor, layout reuse
        "mjpath/UavGrid-D4-v0",
        {
            "obs_mode": "relative",
            "reward_mode": "progress",
            "collision_penalty": 1.0,
            "max_steps": 20,
            "observe_blocked": True,
            "layout_episodes": 3,
        },
        200,
    ),
    ("mjpath/UavGrid-D4T1-v0", {"max_steps": 15, "observe_blocked": True}, 60),
]
MODES = {
    "next_step": AutoresetMode.NEXT_STEP,
    "same_step": AutoresetMode.SAME_STEP,
    "disabled": AutoresetMode.DISABLED,  # ended envs reset by hand with options["reset_mask"]
}


def assert_same(a, b, where: str = "") -> None:
    """Equal structure, dtypes and values, bit for bit (nested info dicts included)."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and set(a) == set(b), f"{where}: keys {sorted(set(a) ^ set(b))}"
        for key in a:
            assert_same(a[key], b[key], f"{where}/{key}")
        return
    if isinstance(a, tuple):  # reset()'s (obs, info)
        assert isinstance(b, tuple) and len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            assert_same(x, y, f"{where}[{i}]")
        return
    a, b = np.asarray(a), np.asarray(b)
    assert a.dtype == b.dtype and a.shape == b.shape, (
        f"{where}: {a.dtype}{a.shape} {b.dtype}{b.shape}"
    )
    if a.dtype == object:  # final_obs: None or an observation per env
        for x, y in zip(a, b, strict=True):
            assert (x is None) == (y is None), where
            if x is not None:
                assert_same(x, y, where)
        return
    # array_equal would call -0.0 == 0.0 and miss a last-bit change only through NaN; bytes do not
    assert a.tobytes() == b.tobytes(), f"{where}: {a} != {b}"


def run_both(env_id, kwargs, steps, mode, n=4, seed=7, vector_kwargs=None):
    """Step the vector env and the SyncVectorEnv reference with the same random actions,
    comparing every output; returns how many episodes ended."""
    vec = gym.make_vec(
        env_id, n, vectorization_mode="vector_entry_point", autoreset_mode=mode,
        **{**kwargs, **(vector_kwargs or {})},
    )  # fmt: skip
    ref = gym.make_vec(
        env_id, n, vectorization_mode="sync", vector_kwargs={"autoreset_mode": MODES[mode]},
        **kwargs,
    )  # fmt: skip
    try:
        assert_same(vec.reset(seed=seed), ref.reset(seed=seed), "reset")
        rng, ended = np.random.default_rng(seed), 0
        for t in range(steps):
            actions = rng.integers(6, size=n)
            out, expected = vec.step(actions), ref.step(actions)
            for name, a, b in zip(("obs", "reward", "terminated", "truncated", "info"), out,
                                  expected, strict=True):  # fmt: skip
                assert_same(a, b, f"step {t} {name}")
            done = out[2] | out[3]
            ended += int(done.sum())
            if mode == "disabled" and done.any():
                # both pop the mask from their options dict: one each
                got = vec.reset(options={"reset_mask": done.copy()})
                assert_same(got, ref.reset(options={"reset_mask": done.copy()}), f"reset {t}")
        return ended
    finally:
        vec.close()
        ref.close()


@pytest.mark.parametrize("mode", sorted(MODES))
@pytest.mark.parametrize(("env_id", "kwargs", "steps"), CASES)
def test_trajectories_match_single_envs(env_id, kwargs, steps, mode):
    ended = run_both(env_id, kwargs, steps, mode)
    assert ended >= 8  # several episodes per env, so autoresets were compared too


def test_a_deliberate_difference_is_caught():
    """The comparison sees a reward weight one part in 1e15 off, and a changed layout rule."""
    env_id, kwargs, steps = CASES[2]
    with pytest.raises(AssertionError, match="reward"):
        run_both(
            env_id, kwargs, steps, "next_step", vector_kwargs={"distance_weight": 0.1 + 1e-16 * 8}
        )
    with pytest.raises(AssertionError):
        run_both(env_id, {**kwargs, "layout_episodes": 2}, steps, "same_step",
                 vector_kwargs={"layout_episodes": 1})  # fmt: skip


def test_vector_norm_is_math_dist():
    """The kernel's distance is CPython's math.dist/hypot, bit for bit, where NumPy's is not."""
    rng = np.random.default_rng(0)
    diffs = np.concatenate([
        rng.uniform(-3, 3, (20_000, 3)),
        # 0.1 m lattice points against goals on x = 3, as the envs compute them
        0.1 * rng.integers(0, 31, (20_000, 3)) - np.round(0.1 * rng.integers(0, 31, (20_000, 3)), 9),
    ])  # fmt: skip
    ours = np.array([vector_norm(d) for d in diffs])
    cpython = np.array([math.hypot(*d) for d in diffs])
    assert ours.tobytes() == cpython.tobytes()
    assert math.dist((1.2000000000000002, 2.7, 0.0), (3.0, 0.0, 0.6)) == vector_norm(
        np.array([1.2000000000000002 - 3.0, 2.7, -0.6])
    )
    # the sibling: the plain formula differs on these very inputs, so the check is not vacuous
    naive = np.sqrt((diffs**2).sum(axis=1))
    assert (naive != cpython).sum() > 100


@pytest.mark.parametrize(
    ("env_id", "obs_dim"),
    [
        ("mjpath/UavGrid-D1-v0", 6),
        ("mjpath/UavGrid-D2-v0", 6),
        ("mjpath/UavGrid-D3-v0", 12),
        ("mjpath/UavGrid-D4-v0", 12),
        ("mjpath/UavGrid-D4T1-v0", 12),
    ],
)
def test_make_vec_and_metadata(env_id, obs_dim):
    env = gym.make_vec(env_id, 3, vectorization_mode="vector_entry_point")
    assert isinstance(env.unwrapped, UavGridVectorEnv)
    assert env.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    assert env.observation_space.shape == (3, obs_dim) and env.action_space.shape == (3,)
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs) and info["_distance"].all()
    env.close()


def test_only_the_uav_grid_ids_have_a_vector_entry_point():
    with pytest.raises(gym.error.Error, match="vector entry point"):
        gym.make_vec("mjpath/UavSensor-v0", 2, vectorization_mode="vector_entry_point")


def test_reset_mask_and_disabled_autoreset():
    """disabled: an ended env refuses to step until reset by mask; the masked reset is the
    single env's unseeded reset."""
    kwargs = {"max_steps": 3}
    vec = UavGridVectorEnv(2, "D4", autoreset_mode="disabled", **kwargs)
    single = [gym.make("mjpath/UavGrid-D4-v0", **kwargs) for _ in range(2)]
    vec.reset(seed=[5, 6])
    for e, env in enumerate(single):
        env.reset(seed=5 + e)
    for _ in range(3):
        _, _, term, trunc, _ = vec.step(np.zeros(2, np.int64))
        for env in single:
            env.step(0)
    assert (term | trunc).all()
    with pytest.raises(RuntimeError, match="reset_mask"):
        vec.step(np.zeros(2, np.int64))
    obs, info = vec.reset(options={"reset_mask": np.array([False, True])})
    assert_same(obs[1], single[1].reset()[0])
    assert info["_distance"].tolist() == [False, True]


def test_per_env_tables_are_the_single_envs_task_state():
    """edge_tables / waypoint_index / goal_index / start_index / step_end_index equal each
    single env's task, after steps and autoresets (what a training-side shaper reads)."""
    vec = UavGridVectorEnv(3, "D4", autoreset_mode="same_step", max_steps=5)
    single = [gym.make("mjpath/UavGrid-D4-v0", max_steps=5) for _ in range(3)]
    vec.reset(seed=20)
    for e, env in enumerate(single):
        env.reset(seed=20 + e)
    rng = np.random.default_rng(1)
    resets = 0
    for _ in range(12):  # past two autoresets per env
        actions = rng.integers(6, size=3)
        vec.step(actions)
        ends = []
        for env, a in zip(single, actions, strict=True):
            ends.append(None)
            if any(env.step(int(a))[2:4]):
                ends[-1] = list(env.unwrapped.task.index)
                env.reset()
        for e, env in enumerate(single):
            # where each episode ended, even when the same step reset it
            expected = ends[e] if ends[e] is not None else list(env.unwrapped.task.index)
            assert vec.step_end_index[e].tolist() == expected
            resets += ends[e] is not None
            task = env.unwrapped.task
            assert np.array_equal(vec.edge_tables[e], task.plus)
            assert vec.waypoint_index[e].tolist() == list(task.index)
            assert vec.goal_index[e].tolist() == list(task.goal_index)
            assert vec.start_index[e].tolist() == list(task.start_index)
    assert resets == 6  # max_steps 5: each env's episodes 1 and 2 ended within 12 steps
    with pytest.raises(ValueError):
        vec.waypoint_index[0, 0] = 1  # read-only: the env's state is not the caller's


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"mode": "dynamic"}, "kinematic"),
        ({"obs_mode": "sensor", "layout": "clutter"}, "sensor"),
        ({"autoreset_mode": "sometimes"}, "autoreset_mode"),
        ({"render_mode": "rgb_array"}, "render_mode"),
        ({"num_envs": 0}, "num_envs"),
    ],
)
def test_bad_arguments_are_clear_errors(kwargs, match):
    with pytest.raises(ValueError, match=match):
        UavGridVectorEnv(**{"num_envs": 2, **kwargs})


def test_bad_step_and_reset_input():
    env = UavGridVectorEnv(2)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="actions"):
        env.step(np.array([0, 6]))
    with pytest.raises(ValueError, match="actions"):
        env.step(np.array([0]))
    with pytest.raises(ValueError, match="options"):
        env.reset(options={"scene": None})
    with pytest.raises(ValueError, match="reset_mask"):
        env.reset(options={"reset_mask": np.array([0, 1])})

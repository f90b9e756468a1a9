"""sim.clutter.batch: N batched worlds equal N single tasks, bit for bit.

The batched step runs every world's substeps by one compiled call per world, or (the
point mass with threads > 1) in one ``mujoco.rollout`` call; the same seeds, stepped one
task at a time with ``ClutterTask.step``, must give the same observations, rewards and
flags, autoresets included. A sibling shows that the comparison sees a one-action
difference.
"""

from __future__ import annotations

import numpy as np
import pytest

from sim.clutter.batch import ClutterBatch
from sim.clutter.config import ClutterConfig
from sim.clutter.task import ClutterTask

N = 4


def _first_difference(
    kwargs: dict, actions: np.ndarray, flip: tuple[int, int] | None = None, threads: int = 1
):
    cfg = ClutterConfig(**kwargs)
    batch = ClutterBatch(cfg, N, threads)
    tasks = [ClutterTask(cfg) for _ in range(N)]
    rngs = [np.random.default_rng(i) for i in range(N)]
    obs = batch.reset(seed=0)
    single = np.array([t.reset(r) for t, r in zip(tasks, rngs, strict=True)])
    if not np.array_equal(obs, single):
        return "reset"
    for k, row in enumerate(actions):
        obs = batch.step(row)
        for i, task in enumerate(tasks):
            a = int(row[i]) if flip != (k, i) else (int(row[i]) + 1) % 6
            ob, r = task.step(a)
            if r.terminated or r.truncated:
                ob = task.reset(rngs[i])
            same = np.array_equal(ob, obs[i]) and r.reward == batch.reward[i]
            same &= (r.terminated, r.truncated, r.collided) == (
                batch.terminated[i], batch.truncated[i], batch.collided[i]
            )  # fmt: skip
            if not same:
                return f"step {k}, world {i}"
    return None


POINT_CASES = [
    {"density": "high", "max_steps": 60},
    {"density": "medium", "wind": 2.0, "latency": 1, "range_noise": 0.02, "dropout": 0.1,
     "mass_error": 0.1, "thrust_error": 0.1, "max_steps": 60},
]  # fmt: skip
# threads only change the point mass's way: 1, a compiled call per world; 2, one rollout
CASES = [(kw, threads) for kw in POINT_CASES for threads in (1, 2)] + [
    ({"vehicle": "quadrotor", "density": "high", "max_steps": 40}, 1)
]


@pytest.mark.parametrize(("kwargs", "threads"), CASES)
def test_the_batch_equals_single_tasks_bit_for_bit(kwargs, threads):
    actions = np.random.default_rng(1).integers(0, 6, size=(150, N))
    assert _first_difference(kwargs, actions, threads=threads) is None


def test_the_comparison_catches_one_different_action():
    actions = np.random.default_rng(1).integers(0, 6, size=(30, N))
    assert _first_difference({"density": "low"}, actions, flip=(5, 2)) is not None


def test_only_the_point_mass_on_threads_runs_one_rollout():
    assert ClutterBatch(ClutterConfig(), 2, threads=2).batched
    assert not ClutterBatch(ClutterConfig(), 2).batched  # a compiled call per world
    assert not ClutterBatch(ClutterConfig(vehicle="quadrotor"), 2, threads=2).batched
    with pytest.raises(ValueError, match="num_envs"):
        ClutterBatch(ClutterConfig(), 0)


def test_the_vector_env_equals_sync_vector_env_with_same_step_autoreset():
    import gymnasium as gym
    from gymnasium.vector import AutoresetMode

    import sim  # noqa: F401
    from sim.envs.uav_clutter_vector import UavClutterVectorEnv

    kwargs = {"density": "high", "max_steps": 30, "wind": 1.0}
    vec = UavClutterVectorEnv(N, **kwargs)
    sync = gym.make_vec("mjpath/UavClutter-v0", N, vectorization_mode="sync",
                        vector_kwargs={"autoreset_mode": AutoresetMode.SAME_STEP}, **kwargs)  # fmt: skip
    a, _ = vec.reset(seed=5)
    b, _ = sync.reset(seed=5)
    assert np.array_equal(a, b)
    ends = 0
    for row in np.random.default_rng(2).integers(0, 6, size=(80, N)):
        a, ra, ta, ua, ia = vec.step(row)
        b, rb, tb, ub, ib = sync.step(row)
        assert np.array_equal(a, b) and np.array_equal(ra, rb)
        assert np.array_equal(ta, tb) and np.array_equal(ua, ub)
        done = ta | ua
        ends += int(done.sum())
        if done.any():
            for i in np.flatnonzero(done):
                assert np.array_equal(ia["final_obs"][i], ib["final_obs"][i])
                assert ia["final_info"]["is_success"][i] == ib["final_info"]["is_success"][i]
                assert ia["final_info"]["collided"][i] == ib["final_info"]["collided"][i]
    assert ends > 0
    assert vec.observation_space.shape == sync.observation_space.shape

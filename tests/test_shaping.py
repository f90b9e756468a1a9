"""Geodesic progress shaping: +1 per move along a shortest path, wall bumps penalised, guard rails."""

from __future__ import annotations

import numpy as np
import pytest

from learning.dqn.config import DQNConfig, ProgressPotential, config_from_dict, config_to_dict
from learning.dqn.shaping import GeodesicProgress
from learning.env_ids import make_env
from learning.evaluation.planner_policies import LatticePlannerPolicy

D4 = "mjpath/UavGrid-D4-v0"
KWARGS = {"obs_mode": "relative", "reward_mode": "progress", "collision_penalty": 1.0}


def test_a_shortest_path_is_paid_one_per_move():
    env = make_env(D4, KWARGS)
    expert, shaper = LatticePlannerPolicy(), GeodesicProgress()
    obs, info = env.reset(seed=3)
    expert.reset(0, env, obs, info)
    shaper.reset(env)
    terms = []
    while True:
        action = int(expert.act(obs[None], np.array([0]))[0])
        obs, reward, term, trunc, info = env.step(action)
        base = reward - info["reward_progress"]
        terms.append(shaper.reward(reward, info) - base)
        if term or trunc:
            break
    assert term and terms == [1.0] * len(terms)
    assert len(terms) == env.unwrapped.optimal_steps()


def test_a_wall_bump_pays_the_collision_penalty_and_no_progress():
    env = make_env(D4, KWARGS)
    shaper = GeodesicProgress()
    env.reset(seed=0)
    shaper.reset(env)
    assert env.unwrapped.task.index[0] == 0  # starts on the face x = 0
    _, reward, _, _, info = env.step(5)  # backward: out of the workspace
    assert info["out_of_bounds"] and not info["collision"]
    assert shaper.reward(reward, info) == pytest.approx(reward - info["reward_progress"] - 1.0)


@pytest.mark.parametrize(
    ("env_id", "kwargs"),
    [("mjpath/CartPole-v0", {}), (D4, {"reward_mode": "thesis"})],
)
def test_geodesic_progress_needs_a_uav_env_in_progress_mode(env_id, kwargs):
    with pytest.raises(ValueError, match="progress_potential"):
        GeodesicProgress.check(make_env(env_id, kwargs))


def test_progress_potential_survives_the_config_round_trip():
    cfg = DQNConfig(env_id=D4, progress_potential=ProgressPotential.GEODESIC)
    raw = config_to_dict(cfg)
    assert raw["progress_potential"] == "geodesic"
    assert config_from_dict(raw) == cfg


def test_geodesic_training_is_seeded_and_uses_the_geodesic_reward():
    import dataclasses

    from learning.dqn.train import train

    cfg = DQNConfig(env_id=D4, env_kwargs={**KWARGS, "max_steps": 20}, total_steps=400, num_envs=4, hidden=(16, 16),
                    batch_size=16, buffer_size=1_000, learning_starts=100, checkpoint_interval=200,
                    n_step=3, progress_potential=ProgressPotential.GEODESIC)  # fmt: skip
    a, b = train(cfg), train(cfg)
    returns = [m["return"] for m in a.metrics]
    assert returns == [m["return"] for m in b.metrics] and len(returns) > 3
    euclid = train(dataclasses.replace(cfg, progress_potential=ProgressPotential.EUCLIDEAN))
    assert returns != [m["return"] for m in euclid.metrics]

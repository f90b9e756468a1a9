"""Symmetry augmentation: each map is the exact image of the mirrored (or relabelled) scene."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from learning.dqn.networks import ObsNormaliser
from learning.dqn.symmetry import BatchAugmenter, uav_symmetries
from learning.env_ids import make_env
from sim.core.scene import Box, Cylinder


def _mirror(scene, axis: int, lam: float):
    def p(v):
        v = list(v)
        v[axis] = lam - v[axis]
        return tuple(v)

    obstacles = []
    for o in scene.obstacles:
        obstacles.append(
            dataclasses.replace(o, center=p(o.center)) if isinstance(o, Box | Cylinder) else o
        )
    return dataclasses.replace(
        scene, start=p(scene.start), goal=p(scene.goal), obstacles=tuple(obstacles)
    )


def _swap(scene):
    return dataclasses.replace(scene, obstacles=tuple(reversed(scene.obstacles)))


@pytest.mark.parametrize(
    "env_id", ["mjpath/UavGrid-D1-v0", "mjpath/UavGrid-D3-v0", "mjpath/UavGrid-D4-v0"]
)
@pytest.mark.parametrize(
    ("obs_mode", "blocked"), [("thesis", False), ("relative", False), ("relative", True)]
)
def test_each_symmetry_maps_a_rollout_onto_the_mirrored_scenes_rollout(env_id, obs_mode, blocked):
    kwargs = {"obs_mode": obs_mode, "reward_mode": "progress", "observe_blocked": blocked}
    env, image = make_env(env_id, kwargs), make_env(env_id, kwargs)
    norm = ObsNormaliser.from_space(env.observation_space)
    lam = env.unwrapped.config.side
    symmetries = uav_symmetries(env)
    assert len(symmetries) == (3 if env_id.endswith("D4-v0") else 2)
    rng = np.random.default_rng(0)
    for g in symmetries:
        obs, _ = env.reset(seed=11)
        scene = env.unwrapped.task.scene
        other = (
            _swap(scene)
            if g.name == "swap-cylinders"
            else _mirror(scene, 1 if g.name == "mirror-y" else 2, lam)
        )
        obs_g, _ = image.reset(options={"scene": other})
        np.testing.assert_allclose(g.apply_obs(norm(obs)), norm(obs_g), atol=1e-5)
        for _ in range(15):
            a = int(rng.integers(6))
            obs, r, *_rest, info = env.step(a)
            obs_g, r_g, *_rest_g, info_g = image.step(int(g.actions[a]))
            np.testing.assert_allclose(g.apply_obs(norm(obs)), norm(obs_g), atol=1e-5)
            assert r == pytest.approx(r_g) and info["collision"] == info_g["collision"]


def test_batch_augmenter_maps_rows_independently_and_keeps_identity_rows():
    env = make_env("mjpath/UavGrid-D4-v0", {"obs_mode": "relative"})
    aug = BatchAugmenter(uav_symmetries(env))
    obs = torch.randn(64, 12)
    actions = torch.arange(64) % 6
    o, a, n = aug(obs, actions, obs.clone(), np.random.default_rng(1))
    assert torch.equal(o, n)  # obs and next_obs get the same map per row
    same = (o == obs).all(dim=1)
    assert 0 < int(same.sum()) < 64  # about 1 row in 8 keeps the identity
    assert torch.equal(a[same], actions[same])
    assert torch.equal(o[:, [0, 3]], obs[:, [0, 3]])  # x is never mirrored


def test_sensor_envs_are_refused():
    with pytest.raises(ValueError, match="symmetry"):
        uav_symmetries(make_env("mjpath/UavSensor-v0"))


def test_batch_augmenter_equals_the_generators_applied_one_after_another():
    env = make_env("mjpath/UavGrid-D4-v0", {"obs_mode": "relative", "observe_blocked": True})
    generators = uav_symmetries(env)
    aug = BatchAugmenter(generators)
    obs, next_obs = torch.randn(256, 18), torch.randn(256, 18)
    actions = torch.arange(256) % 6
    o, a, n = aug(obs, actions, next_obs, np.random.default_rng(3))
    coins = np.random.default_rng(3).random((len(generators), 256)) < 0.5
    for row in range(256):
        x, y, act = obs[row].numpy(), next_obs[row].numpy(), int(actions[row])
        for g, coin in zip(generators, coins[:, row], strict=True):
            if coin:
                x, y, act = g.apply_obs(x), g.apply_obs(y), int(g.actions[act])
        np.testing.assert_allclose(o[row].numpy(), x, rtol=0, atol=0)
        np.testing.assert_allclose(n[row].numpy(), y, rtol=0, atol=0)
        assert int(a[row]) == act

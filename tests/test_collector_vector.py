"""The DQN's vector-env collector: the same transitions, the same run, the same resume as the list."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import torch

from learning.dqn.collector import Collector, VectorCollector, make_collector
from learning.dqn.presets import get_preset
from learning.dqn.train import Learner, train
from tests.oracles import read_metrics_csv

#: best-d4 (geodesic shaping, symmetry augmentation, 3-step targets, kept layouts), made small
D4 = dataclasses.replace(
    get_preset("best-d4").config, total_steps=2_400, num_envs=8, hidden=(32, 32), batch_size=32,
    buffer_size=4_000, learning_starts=400, checkpoint_interval=800, target_update_interval=200,
    torch_threads=1,
)  # fmt: skip
#: the env's own Euclidean reward, 1-step targets, a new layout every episode, D3's box
_D3 = get_preset("best-d3").config
D3 = dataclasses.replace(
    _D3, env_kwargs={**_D3.env_kwargs, "max_steps": 50}, total_steps=1_600, num_envs=5, hidden=(32, 32), batch_size=32,
    buffer_size=4_000, learning_starts=300, checkpoint_interval=500, n_step=1,
    progress_potential="euclidean", symmetry_augmentation=False, torch_threads=1,
)  # fmt: skip


def _strip(rows):
    return [
        {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in r.items()}
        for r in rows
    ]


def _same_weights(a, b) -> bool:
    pairs = zip(a.state_dict().values(), b.state_dict().values(), strict=True)
    return all(torch.equal(x, y) for x, y in pairs)


def test_the_vector_env_is_picked_for_uavgrid_and_the_list_elsewhere():
    rng = np.random.default_rng(0)
    assert isinstance(make_collector(D4, rng), VectorCollector)
    cartpole = dataclasses.replace(D4, env_id="CartPole-v1", env_kwargs={},
                                   progress_potential="euclidean", symmetry_augmentation=False)  # fmt: skip
    assert isinstance(make_collector(cartpole, rng), Collector)
    # exploring starts and sensor observations are not batched: the list keeps them
    assert isinstance(
        make_collector(dataclasses.replace(D4, random_start_fraction=0.1), rng), Collector
    )
    sensor = dataclasses.replace(D3, env_kwargs={**D3.env_kwargs, "obs_mode": "sensor"})
    assert not VectorCollector.supports(sensor)
    with pytest.raises(ValueError, match="cannot be collected on a vector env"):
        make_collector(cartpole, rng, vector=True)


def _rollout(collector, seeds_rng, actions_rng, vsteps, sync_every):
    """Transitions and finished episodes of ``vsteps`` vector steps with given actions."""
    out = []
    for t in range(vsteps):
        if t % sync_every == 0:
            collector.reset_all(seeds_rng.integers(2**31, size=collector.cfg.num_envs))
        actions = actions_rng.integers(collector.n_actions, size=collector.cfg.num_envs)
        transitions, finished = collector.step(actions)
        out.append(([np.array(x, copy=True) for x in transitions], finished))
    return out


@pytest.mark.parametrize(
    "cfg",
    [D4, D3, dataclasses.replace(D4, expert_margin_weight=1.0)],
    ids=["best-d4", "d3-euclidean", "best-d4-expert-labels"],
)
def test_vector_transitions_equal_the_list_transitions(cfg):
    """Same actions in, the same stored transitions (obs, action, shaped reward, true next
    obs, flags) and finished episodes out, bit for bit, across autoresets and syncs."""
    runs_ = []
    for cls in (Collector, VectorCollector):
        collector = cls(cfg, np.random.default_rng(3))
        runs_.append(
            _rollout(collector, np.random.default_rng(4), np.random.default_rng(5), 300, 120)
        )
        collector.close()
    (a, b), episodes = runs_, 0
    for (ta, fa), (tb, fb) in zip(a, b, strict=True):
        for x, y in zip(ta, tb, strict=True):
            assert x.dtype == y.dtype and np.array_equal(x, y)
        assert fa == fb
        episodes += len(fa)
    assert episodes >= 2 * cfg.num_envs  # the autoreset path was exercised


def test_the_transition_check_catches_a_seeding_mistake(monkeypatch):
    """Sibling: seeding the vector env the SyncVectorEnv way (env i gets seed + i) is caught."""
    wrong = VectorCollector(D3, np.random.default_rng(3))
    reset = wrong.envs.reset
    monkeypatch.setattr(wrong.envs, "reset", lambda seed, **kw: reset(seed=int(seed[0]), **kw))
    right = Collector(D3, np.random.default_rng(3))
    a = _rollout(right, np.random.default_rng(4), np.random.default_rng(5), 20, 80)
    b = _rollout(wrong, np.random.default_rng(4), np.random.default_rng(5), 20, 80)
    assert not all(np.array_equal(x[0][0], y[0][0]) for x, y in zip(a, b, strict=True))


def test_a_short_best_d4_run_is_identical_on_both_collectors():
    on_list, on_vector = train(D4, vector_env=False), train(D4, vector_env=True)
    assert on_vector.episodes > 20 and on_vector.updates > 0
    assert _strip(on_list.metrics) == _strip(on_vector.metrics)
    assert _same_weights(on_list.q_network, on_vector.q_network)
    other = train(dataclasses.replace(D4, seed=1), vector_env=True)
    assert _strip(other.metrics) != _strip(on_vector.metrics)  # the comparison can fail


class _Killed(Exception):
    pass


def test_resume_on_the_vector_collector_equals_the_uninterrupted_run(tmp_path):
    whole = train(D4, tmp_path / "whole", vector_env=True)

    def kill(step: int) -> None:
        if step >= 1_600:
            raise _Killed

    with pytest.raises(_Killed):
        train(D4, tmp_path / "killed", on_sync=kill, vector_env=True)
    resumed = train(D4, tmp_path / "killed", resume=True, vector_env=True)
    assert _strip(resumed.metrics) == _strip(whole.metrics)
    assert resumed.updates == whole.updates and _same_weights(resumed.q_network, whole.q_network)
    assert (tmp_path / "killed" / "metrics.csv").read_bytes() == (
        tmp_path / "whole" / "metrics.csv"
    ).read_bytes()
    assert len(read_metrics_csv(tmp_path / "killed" / "metrics.csv")) == whole.episodes


def test_learner_shapes_fit_the_vector_collector():
    collector = VectorCollector(D4, np.random.default_rng(0))
    learner = Learner(D4, collector.obs_dim, collector.n_actions)
    collector.reset_all(np.arange(D4.num_envs))
    transitions, _ = collector.step(collector.act(learner.td_step, 1.0))
    learner.store(transitions)
    assert transitions[0].shape == (D4.num_envs, collector.obs_dim)
    assert transitions[0].dtype == np.float32 and transitions[2].dtype == np.float32
    collector.close()

"""DQN: schedules, guard rails, determinism, exact resume, checkpoints, every env, learnability."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import torch

from learning.dqn.config import DQNConfig, EpsilonSchedule, epsilon_at, validate_config
from learning.dqn.presets import PRESETS, apply_overrides, get_preset
from learning.dqn.train import train
from learning.evaluation.harness import QPolicy, evaluate
from learning.experiments import runs
from learning.experiments.checkpoint_file import save_checkpoint
from tests.oracles import read_metrics_csv

TINY = DQNConfig(
    env_id="CartPole-v1", total_steps=1_200, num_envs=2, hidden=(16, 16), batch_size=16,
    buffer_size=2_000, learning_starts=200, target_update_interval=100, checkpoint_interval=400,
    n_step=3, epsilon_decay=0.9,
)  # fmt: skip


def _mjpath_ids() -> list[str]:
    import sim.envs

    return sim.envs.env_ids()


# --- exploration schedules ---------------------------------------------------------------
def test_multiplicative_epsilon_follows_the_thesis_rule():
    cfg = DQNConfig(epsilon_start=1.0, epsilon_end=0.01, epsilon_decay=0.9995)
    assert epsilon_at(cfg, 0, 0) == 1.0
    assert epsilon_at(cfg, 12345, 1000) == pytest.approx(0.9995**1000)
    assert epsilon_at(cfg, 0, 100_000) == 0.01  # floored at eps_min
    assert epsilon_at(cfg, 10**9, 10) == pytest.approx(0.9995**10)  # steps do not matter


def test_linear_epsilon_reaches_the_end_at_the_fraction():
    cfg = DQNConfig(epsilon_schedule=EpsilonSchedule.LINEAR, total_steps=1000, exploration_fraction=0.5,
                    epsilon_start=1.0, epsilon_end=0.1)  # fmt: skip
    assert epsilon_at(cfg, 0, 0) == 1.0
    assert epsilon_at(cfg, 250, 0) == pytest.approx(0.55)
    assert epsilon_at(cfg, 500, 0) == pytest.approx(0.1)
    assert epsilon_at(cfg, 900, 0) == pytest.approx(0.1)
    by_episode = dataclasses.replace(cfg, total_steps=None, total_episodes=100)
    assert epsilon_at(by_episode, 10**6, 25) == pytest.approx(0.55)


# --- guard rails -------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("change", "message"),
    [
        (dict(learning_starts=5_000, total_steps=5_000), "learning_starts"),
        (dict(total_steps=None, total_episodes=None), "exactly one"),
        (dict(total_episodes=3), "exactly one"),
        (dict(buffer_size=8, batch_size=16), "buffer_size"),
        (dict(gamma=1.5), "gamma"),
        (dict(epsilon_start=0.1, epsilon_end=0.5), "epsilon_end"),
        (dict(tau=0.0), "tau"),
        (dict(num_envs=0), "num_envs"),
        (dict(n_step=0), "n_step"),
        (dict(log_interval=0), "log_interval"),
        (dict(eval_interval=-1), "eval_interval"),
        (dict(eval_trials=0), "eval_trials"),
    ],
)
def test_impossible_settings_are_refused(change, message):
    with pytest.raises(ValueError, match=message):
        validate_config(dataclasses.replace(TINY, **change))


def test_learning_starts_beyond_an_episode_budget_is_refused():
    cfg = dataclasses.replace(TINY, total_steps=None, total_episodes=2, learning_starts=10_000)
    with pytest.raises(ValueError, match="learning_starts"):
        validate_config(cfg, episode_limit=500)
    with pytest.raises(ValueError, match="learning_starts"):
        train(cfg)  # CartPole-v1 declares 500 steps per episode


def test_unknown_override_and_preset_are_refused():
    with pytest.raises(ValueError, match="unknown config key"):
        apply_overrides(TINY, ["learnign_rate=1"])
    with pytest.raises(ValueError, match="unknown preset"):
        get_preset("thesis-z")
    cfg = apply_overrides(TINY, ["hidden=[8,8]", "env_kwargs.max_steps=50", "double_dqn=false"])
    assert cfg.hidden == (8, 8) and cfg.env_kwargs["max_steps"] == 50 and not cfg.double_dqn


def test_every_thesis_preset_is_present_with_its_table_values():
    names = {"thesis-a", "thesis-c-t1", "thesis-c-t2", "thesis-c-t3", "thesis-d1", "thesis-d2",
             "thesis-d3", "thesis-d4-t1", "thesis-d4-t2", "best-d4"}  # fmt: skip
    assert names <= set(PRESETS)
    t2 = PRESETS["thesis-d4-t2"].config  # table 3.12 T2
    assert (t2.learning_rate, t2.gamma, t2.epsilon_start, t2.epsilon_end, t2.epsilon_decay) == (
        0.002, 0.95, 0.5, 0.01, 0.9975)  # fmt: skip
    assert t2.env_kwargs["delta"] == 0.5
    c1 = PRESETS["thesis-c-t1"].config  # table 3.5 T1
    assert (c1.gamma, c1.epsilon_start, c1.hidden) == (0.2, 0.7, (64, 64, 32))
    for p in PRESETS.values():
        validate_config(p.config)


# --- determinism, resume, checkpoints ----------------------------------------------------
def _strip(rows):
    return [
        {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in r.items()}
        for r in rows
    ]


def test_two_seeded_runs_give_identical_metrics_and_weights():
    a, b = train(TINY), train(TINY)
    assert a.episodes > 5 and a.updates > 0
    assert _strip(a.metrics) == _strip(b.metrics)
    for x, y in zip(
        a.q_network.state_dict().values(), b.q_network.state_dict().values(), strict=True
    ):
        assert torch.equal(x, y)
    c = train(dataclasses.replace(TINY, seed=1))
    assert _strip(c.metrics) != _strip(a.metrics)


def test_torch_threads_are_set_and_capped_by_the_environment(monkeypatch):
    cfg = dataclasses.replace(TINY, torch_threads=2, total_steps=TINY.learning_starts + 50)
    monkeypatch.setenv("MJPATH_MAX_TORCH_THREADS", "2")
    train(cfg)
    assert torch.get_num_threads() == 2
    monkeypatch.setenv("MJPATH_MAX_TORCH_THREADS", "1")
    train(cfg)
    assert torch.get_num_threads() == 1


class _Killed(Exception):
    pass


@pytest.mark.parametrize(
    "cfg",
    [TINY, dataclasses.replace(TINY, policy_ema=0.05, learning_rate_end=1e-4)],
    ids=["plain", "ema-lr-decay"],
)
def test_resume_equals_uninterrupted(tmp_path, cfg):
    whole = train(cfg, tmp_path / "whole")

    def kill(step: int) -> None:
        if step >= 800:
            raise _Killed

    with pytest.raises(_Killed):
        train(cfg, tmp_path / "killed", on_sync=kill)
    partial = read_metrics_csv(tmp_path / "killed" / "metrics.csv")
    assert 0 < len(partial) < whole.episodes
    resumed = train(cfg, tmp_path / "killed", resume=True)
    assert _strip(resumed.metrics) == _strip(whole.metrics)
    assert resumed.updates == whole.updates and resumed.steps == whole.steps
    for x, y in zip(
        resumed.q_network.state_dict().values(), whole.q_network.state_dict().values(), strict=True
    ):
        assert torch.equal(x, y)
    on_disk = read_metrics_csv(tmp_path / "killed" / "metrics.csv")
    assert len(on_disk) == whole.episodes
    killed, uninterrupted = (tmp_path / d / "metrics.csv" for d in ("killed", "whole"))
    assert killed.read_bytes() == uninterrupted.read_bytes()


def test_resume_refuses_a_different_config(tmp_path):
    train(TINY, tmp_path / "run")
    with pytest.raises(runs.CheckpointError, match="learning_rate"):
        train(dataclasses.replace(TINY, learning_rate=0.5), tmp_path / "run", resume=True)
    with pytest.raises(runs.CheckpointError, match="nothing to resume"):
        train(TINY, tmp_path / "empty", resume=True)


def test_checkpoint_round_trip_acts_like_the_trained_network(tmp_path):
    result = train(TINY, tmp_path / "run")
    q, normaliser, payload = runs.load_policy_checkpoint(
        tmp_path / "run" / "checkpoint.safetensors"
    )
    assert payload["env_id"] == "CartPole-v1" and payload["config"]["hidden"] == [16, 16]
    obs = np.random.default_rng(0).normal(size=(32, 4)).astype(np.float32)
    with torch.no_grad():
        expected = result.q_network(torch.from_numpy(result.normaliser(obs)))
        got = q(torch.from_numpy(normaliser(obs)))
    assert torch.equal(expected, got)
    for name in ("config.json", "metrics.csv", "reward.png", "resume.safetensors"):
        assert (tmp_path / "run" / name).is_file()
    assert not list((tmp_path / "run").glob(".*.tmp"))  # atomic writes leave no temp files


def test_corrupt_checkpoint_gives_one_clear_error(tmp_path):
    bad = tmp_path / "checkpoint.safetensors"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(runs.CheckpointError, match="not a readable checkpoint"):
        runs.load_policy_checkpoint(bad)
    save_checkpoint(bad, {"format": "something-else"})
    with pytest.raises(runs.CheckpointError, match="'something-else' checkpoint, expected"):
        runs.load_policy_checkpoint(bad)
    with pytest.raises(runs.CheckpointError, match="not found"):
        runs.load_policy_checkpoint(tmp_path / "missing.pt")


def test_policy_ema_returns_an_average_of_the_online_weights():
    plain = train(TINY)
    ema = train(dataclasses.replace(TINY, policy_ema=0.05))
    # same online trajectory (the average only watches), a different returned network
    assert _strip(plain.metrics) == _strip(ema.metrics)
    w_plain, w_ema = (next(r.q_network.parameters()).detach() for r in (plain, ema))
    assert not torch.equal(w_plain, w_ema)
    with pytest.raises(ValueError, match="policy_ema"):
        validate_config(dataclasses.replace(TINY, policy_ema=1.0))


# --- every env ---------------------------------------------------------------------------
@pytest.mark.parametrize("env_id", _mjpath_ids())
def test_smoke_train_every_env(env_id):
    cfg = dataclasses.replace(TINY, env_id=env_id, total_steps=160, learning_starts=40,
                              checkpoint_interval=80, n_step=2)  # fmt: skip
    result = train(cfg)
    assert result.steps == 160 and result.updates > 0
    assert all(np.isfinite(p.detach().numpy()).all() for p in result.q_network.parameters())


# --- learnability ------------------------------------------------------------------------
def test_d1_is_learned_on_a_tiny_budget():
    """D1 (0.5 m cube, 5^3 waypoints, no obstacles) with our preset: a few seconds."""
    cfg = dataclasses.replace(get_preset("best-d1").config, total_steps=10_000, learning_starts=500,
                              num_envs=8, buffer_size=20_000, hidden=(64, 64), batch_size=64)  # fmt: skip
    result = train(cfg)
    report = evaluate(cfg.env_id, QPolicy(result.q_network, result.normaliser), trials=200, repeats=1,
                      seed=7, env_kwargs=cfg.env_kwargs)  # fmt: skip
    assert report.found_path_rate >= 0.9, report.to_dict()


@pytest.mark.slow
def test_d1_thesis_threshold_within_a_minute():
    cfg = get_preset("best-d1").config
    result = train(cfg)
    assert result.wall_time < 60
    report = evaluate(cfg.env_id, QPolicy(result.q_network, result.normaliser), trials=1000, repeats=1,
                      seed=7, env_kwargs=cfg.env_kwargs)  # fmt: skip
    assert report.found_path_rate >= 0.999, report.to_dict()

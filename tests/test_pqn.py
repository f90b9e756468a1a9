"""PQN: Q(lambda) targets by hand, LayerNorm, episode ends, determinism, exact resume, loading."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import torch

from learning.dqn.networks import QNetwork
from learning.pqn.config import PQNConfig, config_from_dict, config_to_dict, validate_config
from learning.pqn.returns import q_lambda_targets
from learning.pqn.train import train

REPO = Path(__file__).resolve().parents[1]
TINY = PQNConfig(
    env_id="mjpath/UavGrid-D1-v0",
    env_kwargs={"obs_mode": "relative", "reward_mode": "progress", "max_steps": 12},
    total_steps=3_072, num_envs=16, rollout_steps=8, hidden=(16,), checkpoint_interval=1_024,
    minibatches=2, torch_threads=1,
)  # fmt: skip


def _by_hand(r, term, trunc, v, gamma, lam):
    """The Q(lambda) recursion written out for one env, step by step."""
    T, out = len(r), [0.0] * len(r)
    for t in reversed(range(T)):
        if term[t]:
            out[t] = r[t]
        elif trunc[t] or t == T - 1:
            out[t] = r[t] + gamma * v[t]
        else:
            out[t] = r[t] + gamma * ((1 - lam) * v[t] + lam * out[t + 1])
    return out


# one env, 6 steps: an episode truncated at t=1, one terminated at t=4, then the rollout ends
R = [1.0, 2.0, -1.0, 0.5, 3.0, 1.5]
TERM = [False, False, False, False, True, False]
TRUNC = [False, True, False, False, False, False]
V = [0.3, 0.7, -0.2, 0.9, 5.0, 0.4]


def test_q_lambda_targets_equal_a_hand_computation():
    got = q_lambda_targets(np.array(R)[:, None], np.array(TERM)[:, None], np.array(TRUNC)[:, None],
                           np.array(V)[:, None], 0.9, 0.65)[:, 0]  # fmt: skip
    # the first two written out: G1 = 2 + 0.9 * 0.7 (truncated: bootstrap, no carry);
    # G0 = 1 + 0.9 * (0.35 * 0.3 + 0.65 * G1)
    g1 = 2 + 0.9 * 0.7
    assert got[1] == pytest.approx(g1)
    assert got[0] == pytest.approx(1 + 0.9 * (0.35 * 0.3 + 0.65 * g1))
    assert got[4] == pytest.approx(3.0), "a termination bootstraps nothing"
    assert got[5] == pytest.approx(1.5 + 0.9 * 0.4), "the rollout's end bootstraps"
    np.testing.assert_allclose(got, _by_hand(R, TERM, TRUNC, V, 0.9, 0.65), rtol=1e-6)


def test_a_wrong_lambda_is_caught():
    """The sibling: the hand computation tells lambda 0.65 from 0.5."""
    got = q_lambda_targets(np.array(R)[:, None], np.array(TERM)[:, None], np.array(TRUNC)[:, None],
                           np.array(V)[:, None], 0.9, 0.5)[:, 0]  # fmt: skip
    assert not np.allclose(got, _by_hand(R, TERM, TRUNC, V, 0.9, 0.65), rtol=1e-6)


def test_lambda_zero_is_one_step_q_learning():
    rng = np.random.default_rng(0)
    r, v = rng.normal(size=(7, 5)), rng.normal(size=(7, 5))
    term, trunc = rng.random((7, 5)) < 0.2, rng.random((7, 5)) < 0.2
    got = q_lambda_targets(r, term, trunc, v, 0.8, 0.0)
    np.testing.assert_allclose(got, r + 0.8 * (1 - term) * v, rtol=1e-6)


def test_truncation_bootstraps_where_termination_does_not():
    r, v = np.ones((1, 2)), np.full((1, 2), 10.0)
    got = q_lambda_targets(r, np.array([[True, False]]), np.array([[False, True]]), v, 0.5, 0.9)
    assert got.tolist() == [[1.0, 6.0]]


def test_layer_norm_changes_the_forward_as_expected():
    torch.manual_seed(0)
    plain, normed = QNetwork(6, 4, (8, 8)), QNetwork(6, 4, (8, 8), layer_norm=True)
    assert sum(isinstance(m, torch.nn.LayerNorm) for m in normed.modules()) == 2
    assert not any(isinstance(m, torch.nn.LayerNorm) for m in plain.modules())
    x = torch.randn(5, 6)
    h = normed.body[1](normed.body[0](x))  # the first hidden layer's pre-activation, normalised
    assert torch.allclose(h.mean(dim=1), torch.zeros(5), atol=1e-5)
    assert torch.allclose(h.std(dim=1, unbiased=False), torch.ones(5), atol=1e-3)
    # a scale of the input changes nothing after the first LayerNorm (bias aside: zero it)
    with torch.no_grad():
        normed.body[0].bias.zero_()
    assert torch.allclose(normed(x), normed(3.0 * x), atol=1e-5)
    with torch.no_grad():
        plain.body[0][0].bias.zero_()
    assert not torch.allclose(plain(x), plain(3.0 * x), atol=1e-5)


def test_config_round_trips_and_refuses_bad_settings():
    assert config_from_dict(config_to_dict(TINY)) == TINY
    with pytest.raises(ValueError, match="q_lambda"):
        validate_config(dataclasses.replace(TINY, q_lambda=1.5))
    with pytest.raises(ValueError, match="one rollout"):
        validate_config(dataclasses.replace(TINY, total_steps=10))
    with pytest.raises(ValueError, match="module:"):
        config_from_dict({"env_id": "this:Zen-v0"})


def test_same_seed_same_bytes_other_seed_other_weights(tmp_path):
    a, b = train(TINY, tmp_path / "a"), train(TINY, tmp_path / "b")
    c = train(dataclasses.replace(TINY, seed=1))
    assert (tmp_path / "a" / "checkpoint.safetensors").read_bytes() == (
        tmp_path / "b" / "checkpoint.safetensors"
    ).read_bytes()
    assert (tmp_path / "a" / "metrics.csv").read_bytes() == (
        tmp_path / "b" / "metrics.csv"
    ).read_bytes()
    assert a.steps == b.steps == 3_072 and a.episodes > 0
    assert not all(torch.equal(x, y) for x, y in zip(a.q_network.state_dict().values(),
                                                     c.q_network.state_dict().values(), strict=True))  # fmt: skip


VARIANTS = {"plain": TINY, "margin-ema": dataclasses.replace(TINY, expert_margin_weight=1.0,
                                                            policy_ema=0.05)}  # fmt: skip


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_resume_after_sigkill_is_byte_identical(tmp_path, variant):
    train(VARIANTS[variant], tmp_path / "whole")
    script = textwrap.dedent(f"""
        import os, signal, sys
        sys.path.insert(0, {str(REPO)!r})
        from tests.test_pqn import VARIANTS
        from learning.pqn.train import train
        def kill(step):
            if step >= 1_024:
                os.kill(os.getpid(), signal.SIGKILL)
        train(VARIANTS[{variant!r}], {str(tmp_path / "killed")!r}, on_sync=kill)
    """)  # fmt: skip
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, timeout=300)
    assert proc.returncode == -9, proc.stderr.decode()[-2000:]
    killed, whole = tmp_path / "killed", tmp_path / "whole"
    assert (killed / "metrics.csv").read_bytes() != (whole / "metrics.csv").read_bytes()
    train(VARIANTS[variant], killed, resume=True)
    for name in ("checkpoint.safetensors", "metrics.csv", "resume.safetensors"):
        assert (killed / name).read_bytes() == (whole / name).read_bytes(), name


def test_resume_refuses_another_config(tmp_path):
    from learning.experiments.checkpoint_file import CheckpointError

    train(TINY, tmp_path / "run")
    with pytest.raises(CheckpointError, match="gamma"):
        train(dataclasses.replace(TINY, gamma=0.5), tmp_path / "run", resume=True)


def test_the_checkpoint_loads_through_the_one_loader_and_evaluates(tmp_path):
    from learning.evaluation.harness import evaluate
    from learning.evaluation.policies import load_policy

    result = train(TINY, tmp_path / "run")
    policy, payload = load_policy(tmp_path / "run" / "checkpoint.safetensors")
    assert payload["algo"] == "pqn" and payload["network"]["layer_norm"] is True
    assert policy.name == "pqn"
    obs = np.random.default_rng(0).normal(size=(4, policy.q.obs_dim)).astype(np.float32)
    with torch.no_grad():
        want = result.q_network(torch.from_numpy(result.normaliser(obs))).argmax(1).numpy()
    assert (policy.act(obs, np.arange(4)) == want).all()
    report = evaluate(TINY.env_id, policy, trials=5, repeats=1, seed=0, env_kwargs=TINY.env_kwargs)
    assert report.trials == 5


def test_any_env_through_the_sync_vector_fallback():
    cfg = dataclasses.replace(TINY, env_id="mjpath/CartPole-v0", env_kwargs={}, total_steps=512,
                              num_envs=4, rollout_steps=16)  # fmt: skip
    result = train(cfg)
    assert result.steps == 512 and result.updates == cfg.epochs * cfg.minibatches * 8


def test_margin_loss_by_hand_and_its_sibling():
    from learning.dqn.td_step import add_margin_

    def margin_loss(q, expert, margin):  # PQN's weight is 1 here; add_margin_ returns the mean
        return add_margin_(q, expert, torch.zeros_like(q), 1.0, margin)

    q = torch.tensor([[1.0, 0.5, 0.2], [0.0, 2.0, 1.9], [3.0, 0.0, 0.0]])
    expert = torch.tensor([[False, True, False], [False, True, False], [True, True, True]])
    # row 0: best other 1.0 + 0.8 - 0.5 = 1.3; row 1: 1.9 + 0.8 - 2.0 = 0.7; row 2: all expert
    assert margin_loss(q, expert, 0.8).item() == pytest.approx((1.3 + 0.7 + 0.0) / 3)
    assert margin_loss(q, expert, 0.0).item() == pytest.approx(0.5 / 3), "row 1 clears a 0 margin"
    none = torch.zeros_like(expert)
    assert margin_loss(q, none, 0.8).item() == 0.0


def test_the_expert_margin_and_the_averaged_policy_change_the_run():
    cfg = VARIANTS["margin-ema"]
    assert not torch.equal(train(cfg).q_network.head.weight, train(TINY).q_network.head.weight)
    with pytest.raises(ValueError, match="geodesic"):
        train(dataclasses.replace(cfg, geodesic_potential=False))


def test_the_averaged_policy_is_the_ema_of_every_gradient_step(monkeypatch):
    """The returned policy equals an EMA written out over the learning network's weights
    after each update, at 9 / (10 + n) until that falls to ``policy_ema`` (the sibling: the
    EMA at the constant rate is told apart); with ``policy_ema = 0`` nothing is averaged and
    the policy is the learning network."""
    import learning.pqn.train as pqn_train

    start, seen, rates, real = [], [], [], pqn_train.lerp_

    def recording(dst, src, weight, *args):
        if not start:
            start.extend(d.detach().clone() for d in dst)
        seen.append([s.detach().clone() for s in src])
        rates.append(weight)
        real(dst, src, weight, *args)

    monkeypatch.setattr(pqn_train, "lerp_", recording)
    cfg = dataclasses.replace(TINY, policy_ema=0.05)
    result = train(cfg)
    warm = [max(0.05, 9 / (10 + n)) for n in range(96)]  # 0.9, 0.82, ... 0.05 from n = 170
    assert len(seen) == result.updates == 96 and rates == pytest.approx(warm)

    def by_hand(schedule):
        out = [p.clone() for p in start]
        for rate, weights in zip(schedule, seen, strict=True):
            out = [p + rate * (w - p) for p, w in zip(out, weights, strict=True)]
        return out

    policy = list(result.q_network.parameters())
    for schedule, same in ((warm, True), ([0.05] * 96, False)):
        hand = by_hand(schedule)
        close = [torch.allclose(p, h, atol=1e-6) for p, h in zip(policy, hand, strict=True)]
        assert all(close) if same else not any(close), same
    seen.clear()
    plain = train(TINY)
    assert not seen and plain.updates == 96


def test_the_cli_trains_and_the_report_reads_the_run(tmp_path):
    from mjpath.cli import main as mjpath

    out = tmp_path / "run"
    argv = ["train", "--algo", "pqn", "--preset", "pqn-d1", "--steps", "2048", "--set", "num_envs=16",
            "--set", "checkpoint_interval=1024", "--out", str(out), "--eval-trials", "5", "--no-progress"]  # fmt: skip
    assert mjpath(argv) == 0
    assert json.loads((out / "eval.json").read_text())["algo"] == "pqn"
    assert json.loads((out / "config.json").read_text())["algo"] == "pqn"
    assert mjpath(["report", str(out)]) == 0
    page = (out / "index.html").read_text()
    assert "eval.json" in page or "found" in page


def test_device_auto_on_the_cpu_is_the_cpu_run_byte_for_byte(tmp_path):
    """``--device auto`` without a GPU is the CPU run; the device is not in the config, so
    the files cannot tell them apart (and a run may resume on another device)."""
    if torch.cuda.is_available():
        pytest.skip("torch sees a GPU here: auto means cuda (test_the_cuda_run_... covers it)")
    train(TINY, tmp_path / "cpu", device="cpu")
    train(TINY, tmp_path / "auto", device="auto")
    for name in ("checkpoint.safetensors", "resume.safetensors", "metrics.csv", "config.json"):
        assert (tmp_path / "cpu" / name).read_bytes() == (tmp_path / "auto" / name).read_bytes()


def test_an_unknown_or_absent_device_is_one_line(capsys):
    from learning.devices import torch_device
    from mjpath.cli import main as mjpath

    with pytest.raises(ValueError, match="device = 'tpu'"):
        torch_device("tpu")
    if torch.cuda.is_available():
        pytest.skip("torch sees a GPU here: --device cuda is not an error")
    assert mjpath(["train", "--algo", "pqn", "--preset", "pqn-d1", "--device", "cuda",
                   "--steps", "2048", "--no-progress"]) == 1  # fmt: skip
    err = capsys.readouterr().err
    assert "device = 'cuda'" in err and "Traceback" not in err and len(err.splitlines()) == 1


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a GPU torch can see")
def test_the_cuda_run_writes_cpu_files_that_load(tmp_path):
    from learning.evaluation.harness import evaluate
    from learning.evaluation.policies import load_policy

    result = train(TINY, tmp_path / "run", device="cuda")
    assert next(result.q_network.parameters()).device.type == "cpu"
    policy, _ = load_policy(tmp_path / "run" / "checkpoint.safetensors")
    report = evaluate(TINY.env_id, policy, trials=5, repeats=1, seed=0, env_kwargs=TINY.env_kwargs)
    assert report.trials == 5

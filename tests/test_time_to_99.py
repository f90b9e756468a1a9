"""``mjpath bench time_to_99``: the clock stops at the first evaluation that clears the bar."""

from __future__ import annotations

import numpy as np
import pytest

from mjpath.benchmarks import time_to_99
from mjpath.benchmarks.time_to_99 import peers, plot


def test_a_run_that_clears_the_bar_stops_there_and_excludes_the_evaluations(monkeypatch):
    monkeypatch.setattr(time_to_99, "FOUND", 0.0)  # any evaluation clears it: the first one
    row = time_to_99.time_to_threshold("pqn", 0, every=4_096, cap_s=60, trials=5, steps=16_384)
    assert row["reached"] and row["steps"] == row["curve"][0]["steps"] == 4_096
    assert len(row["curve"]) == 1, "training stopped at the bar"
    assert 0 < row["train_s"] <= row["train_with_eval_s"] <= row["wall_s"]


def test_a_bar_never_cleared_is_not_reached_and_scores_the_last_checkpoint(monkeypatch):
    monkeypatch.setattr(time_to_99, "FOUND", 1.01)  # the sibling: nothing clears it
    row = time_to_99.time_to_threshold("pqn", 0, every=4_096, cap_s=60, trials=5, steps=8_192)
    assert not row["reached"] and row["train_s"] is None
    assert [p["steps"] for p in row["curve"]] == [4_096, 8_192]


@pytest.mark.parametrize("learner", ["best-d4"])
def test_the_dqn_goes_through_the_same_clock(monkeypatch, learner):
    monkeypatch.setattr(time_to_99, "FOUND", 0.0)
    row = time_to_99.time_to_threshold(learner, 0, every=6_000, cap_s=60, trials=5, steps=12_000)
    assert row["reached"] and row["steps"] == 6_000


# --- the plot's band: a step function per run, median and range over runs -------------------


def test_the_band_holds_each_runs_latest_score_and_waits_for_every_run():
    a = [{"train_s": 1.0, "found": 0.2}, {"train_s": 3.0, "found": 0.8}]
    b = [{"train_s": 2.0, "found": 0.4}]
    c = [{"train_s": 0.5, "found": 0.0}, {"train_s": 2.5, "found": 1.0}]
    lo, mid, hi = plot.band([a, b, c], np.array([0.7, 2.0, 2.7, 9.0]))
    assert np.isnan(lo[0]) and np.isnan(mid[0]) and np.isnan(hi[0]), "b has no score at 0.7 s"
    np.testing.assert_array_equal(lo[1:], [0.0, 0.2, 0.4])
    np.testing.assert_array_equal(mid[1:], [0.2, 0.4, 0.8])  # held, not interpolated
    np.testing.assert_array_equal(hi[1:], [0.4, 1.0, 1.0])


def test_the_band_check_catches_an_interpolated_curve():
    # the sibling: a linear interpolation would read 0.5 half-way between 0.2 and 0.8
    a = [{"train_s": 1.0, "found": 0.2}, {"train_s": 3.0, "found": 0.8}]
    assert plot.band([a], np.array([2.0]))[1, 0] == 0.2 != np.interp(2.0, [1, 3], [0.2, 0.8])


# --- the peers ---------------------------------------------------------------------------


def test_a_missing_peer_is_named_with_its_install_step(monkeypatch, capsys):
    monkeypatch.setattr(peers.importlib.util, "find_spec", lambda name: None)
    assert (
        peers.missing("sb3-ppo") == "sb3-ppo: stable-baselines3 is not installed (make setup-bench)"
    )
    assert peers.missing("sbx-dqn") == "sbx-dqn: sbx-rl is not installed (make setup-bench)"
    with pytest.raises(SystemExit) as stop:
        time_to_99.main(["--learners", "sb3-dqn", "--seeds", "0"])
    assert stop.value.code == 2
    assert "--learners: sb3-dqn: stable-baselines3 is not installed" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (["--plot", "curve.pdf"], "--plot: expected a .png file, got 'curve.pdf'"),
        (["--plot", "{file}/curve.png"], "--plot: cannot make the folder"),
        (["--cap", "0"], "--cap: expected seconds > 0, got 0.0"),
    ],
)
def test_bad_options_are_refused_before_any_training(tmp_path, capsys, options, message):
    (tmp_path / "file").write_text("")
    options = [o.format(file=tmp_path / "file") for o in options]
    with pytest.raises(SystemExit) as stop:
        time_to_99.main(["--learners", "pqn", *options])
    assert stop.value.code == 2 and message in capsys.readouterr().err


@pytest.fixture(scope="module")
def sb3():
    if reason := peers.missing("sb3-dqn"):
        pytest.skip(reason)
    import stable_baselines3

    return stable_baselines3


def test_the_vector_env_adapter_steps_like_sb3s_dummy_vec_env(sb3):
    """Our batched env through the adapter = SB3's DummyVecEnv over the single envs, bit for
    bit (same seeds, same actions), terminal observations and truncation flags included."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    from learning.env_ids import make_env

    env_id, kwargs = peers.env_spec()
    kwargs["max_steps"] = 7  # episodes end often: truncations and autoresets in 60 steps
    adapter = peers.vec_env_adapter(env_id, kwargs, 3)
    dummy = DummyVecEnv([lambda: make_env(env_id, kwargs) for _ in range(3)])
    adapter.seed(11)
    dummy.seed(11)
    obs_a, obs_d = adapter.reset(), dummy.reset()
    np.testing.assert_array_equal(obs_a, obs_d)
    actions = np.random.default_rng(0).integers(6, size=(60, 3))
    ends = truncations = 0
    for a in actions:
        obs_a, rew_a, done_a, info_a = adapter.step(a)
        obs_d, rew_d, done_d, info_d = dummy.step(a)
        np.testing.assert_array_equal(obs_a, obs_d)
        np.testing.assert_array_equal(rew_a, rew_d)
        np.testing.assert_array_equal(done_a, done_d)
        for e in np.flatnonzero(done_d):
            np.testing.assert_array_equal(info_a[e]["terminal_observation"],
                                          info_d[e]["terminal_observation"])  # fmt: skip
            assert info_a[e]["TimeLimit.truncated"] == info_d[e]["TimeLimit.truncated"]
            ends += 1
            truncations += info_d[e]["TimeLimit.truncated"]
    assert ends > 10 and truncations > 0


def test_the_adapter_comparison_catches_a_different_seed(sb3):
    from stable_baselines3.common.vec_env import DummyVecEnv

    from learning.env_ids import make_env

    env_id, kwargs = peers.env_spec()
    adapter = peers.vec_env_adapter(env_id, kwargs, 3)
    dummy = DummyVecEnv([lambda: make_env(env_id, kwargs) for _ in range(3)])
    adapter.seed(11)
    dummy.seed(12)
    assert not np.array_equal(adapter.reset(), dummy.reset())


def test_the_peer_policy_is_the_greedy_action_of_the_q_network(sb3):
    import torch

    model = peers.make_model("sb3-dqn", seed=0)
    obs = np.random.default_rng(1).uniform(-1, 1, size=(64, 18)).astype(np.float32)
    with torch.no_grad():
        greedy = model.q_net(torch.from_numpy(obs)).argmax(1).numpy()
    acts = peers.PeerPolicy(model, "sb3-dqn").act(obs, np.arange(64))
    np.testing.assert_array_equal(acts, greedy)
    assert len(set(acts.tolist())) > 1, "a constant policy would pass any argmax check"


@pytest.mark.parametrize("learner", ["sb3-dqn", "sb3-ppo", "sbx-dqn"])
def test_a_peers_scores_have_its_greedy_action_as_argmax(learner):
    """The episode memory ranks a peer's moves by these scores: their argmax must be the
    model's own greedy action (Q-values for the DQNs, the action logits for PPO)."""
    if reason := peers.missing(learner):
        pytest.skip(reason)
    obs = np.random.default_rng(1).uniform(-1, 1, size=(64, 18)).astype(np.float32)
    policy = peers.PeerPolicy(peers.make_model(learner, seed=0), learner)
    scores = policy.scores(obs)
    assert scores.shape == (64, 6)
    np.testing.assert_array_equal(scores.argmax(1), policy.act(obs, np.arange(64)))
    other = peers.PeerPolicy(peers.make_model(learner, seed=1), learner).scores(obs)
    assert not np.array_equal(other.argmax(1), scores.argmax(1)), "the sibling: another model"


def test_our_learners_and_the_peers_are_scored_with_the_memory_when_asked(monkeypatch, sb3):
    monkeypatch.setattr(time_to_99, "FOUND", 0.0)  # every first score clears the bar
    monkeypatch.setattr(time_to_99, "COLLISIONS", 1.0)
    names = []
    real = time_to_99.evaluate
    monkeypatch.setattr(time_to_99, "evaluate",
                        lambda env_id, policy, **kw: names.append(policy.name) or
                        real(env_id, policy, **kw))  # fmt: skip
    for learner in ("pqn", "sb3-dqn"):
        row = time_to_99.time_to_threshold(learner, 0, every=4_096, cap_s=60, trials=5,
                                           steps=8_192, acting="memory")  # fmt: skip
        assert row["acting"] == "memory"
    assert names == ["pqn+memory", "sb3-dqn+memory"]


def test_the_benchmark_writes_rows_and_the_plot(tmp_path, sb3):
    # --cap 2: SB3 stops at its first step past 2 s of training (scored there), which keeps
    # its one gradient step per env step out of the default suite's time; pqn's 4096 steps
    # are one rollout, scored once (at its sync point, or at the end of the budget)
    png = tmp_path / "t99.png"
    out = time_to_99.main(["--learners", "pqn", "sb3-dqn", "--seeds", "0", "--steps", "4096",
                           "--every", "4096", "--trials", "20", "--cap", "2",
                           "--plot", str(png), "--no-warm-up"])  # fmt: skip
    assert [(r["learner"], r["seed"]) for r in out["runs"]] == [("pqn", 0), ("sb3-dqn", 0)]
    pqn, sb3_dqn = out["runs"]
    assert [p["steps"] for p in pqn["curve"]] == [4096]
    assert len(sb3_dqn["curve"]) == 1 and 0 < sb3_dqn["curve"][0]["steps"] < 4096
    assert sb3_dqn["curve"][0]["train_s"] > 2, "scored past the cap ..."
    assert not sb3_dqn["reached"] and sb3_dqn["train_s"] is None, "... so not reached"
    for row in out["runs"]:
        assert row["reached"] is (row["train_s"] is not None)
        assert all(0 <= p["found"] <= 1 and 0 <= p["collisions"] <= 1 for p in row["curve"])
    assert out["cap_s"] == 2 and "sb3-dqn" not in out["left_out"]
    assert out["peers"]["sb3-dqn"]["zoo_entry"] == "hyperparams/dqn.yml LunarLander-v2"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000


def test_a_peer_is_scored_every_k_steps_and_once_at_the_end(sb3):
    row = time_to_99.time_to_threshold("sb3-dqn", 0, every=128, cap_s=600, trials=5, steps=384)
    assert [p["steps"] for p in row["curve"]] == [128, 256, 384], "384: the end, scored once"
    times = [p["train_s"] for p in row["curve"]]
    assert times == sorted(times) and row["wall_s"] > times[-1]


def test_a_peer_past_its_cap_is_scored_once_and_not_reached(monkeypatch, sb3):
    monkeypatch.setattr(time_to_99, "FOUND", 0.0)  # any score clears the bar ...
    row = time_to_99.time_to_threshold("sb3-dqn", 0, every=10_000, cap_s=0.0, trials=5,
                                       steps=20_000)  # fmt: skip
    assert not row["reached"], "... but the cap came first"
    assert len(row["curve"]) == 1 and row["curve"][0]["steps"] < 10_000


@pytest.mark.parametrize("learner", ["sb3-ppo", "sbx-dqn"])
def test_the_other_peers_go_through_the_same_clock(learner):
    if reason := peers.missing(learner):
        pytest.skip(reason)
    row = time_to_99.time_to_threshold(learner, 0, every=10_000, cap_s=0.0, trials=5, steps=20_000)
    assert len(row["curve"]) == 1 and not row["reached"]


def test_each_learner_is_scored_at_its_own_default_interval_unless_every_is_given(monkeypatch):
    seen = []
    monkeypatch.setattr(time_to_99, "time_to_threshold",
                        lambda learner, seed, every, *rest: seen.append((learner, every)) or
                        {"learner": learner, "seed": seed, "reached": False, "curve": []})  # fmt: skip
    out = time_to_99.main(["--learners", "pqn", "best-d4", "--seeds", "0", "--no-warm-up"])
    assert seen == [("pqn", 100_000), ("best-d4", 50_000)] and out["every"] == dict(seen)
    seen.clear()
    out = time_to_99.main(["--learners", "pqn", "best-d4", "--seeds", "0", "--every", "777",
                           "--no-warm-up"])  # fmt: skip
    assert seen == [("pqn", 777), ("best-d4", 777)]
    seen.clear()
    out = time_to_99.main(["--learners", "pqn", "best-d4", "--seeds", "0", "--acting", "memory",
                           "--no-warm-up"])  # fmt: skip
    assert seen == [("pqn", 8_192), ("best-d4", 5_000)] and out["acting"] == "memory"
    assert set(time_to_99.EVERY) == set(time_to_99.EVERY_MEMORY) == set(time_to_99.LEARNERS)


def test_every_learner_warms_up_once_untimed_before_the_timed_runs(monkeypatch):
    """One-off start-up falls on no learner's clock: each learner runs once, briefly, on
    the warm-up seed before any timed run; the sibling (--no-warm-up) runs none. The timed
    runs go seed by seed (a drift in machine speed falls on every learner alike) and are
    listed learner by learner."""
    seen = []

    def fake(learner, seed, every, cap_s, trials, steps=None, acting="greedy"):
        seen.append((learner, seed, steps))
        return {"learner": learner, "seed": seed, "reached": False, "curve": []}

    monkeypatch.setattr(time_to_99, "time_to_threshold", fake)
    out = time_to_99.main(["--learners", "pqn", "best-d4", "--seeds", "3", "4"])
    warm = [(name, time_to_99.WARM_SEED, time_to_99.WARM_STEPS) for name in ("pqn", "best-d4")]
    assert seen[:2] == warm and seen[2:] == [
        (n, s, None) for s in (3, 4) for n in ("pqn", "best-d4")
    ]
    listed = [(r["learner"], r["seed"]) for r in out["runs"]]
    assert listed == [(n, s) for n in ("pqn", "best-d4") for s in (3, 4)]
    assert set(out["warm_up_s"]) == {"pqn", "best-d4"}
    seen.clear()
    time_to_99.main(["--learners", "pqn", "best-d4", "--seeds", "3", "4", "--no-warm-up"])
    assert all(seed != time_to_99.WARM_SEED for _, seed, _ in seen) and len(seen) == 4

"""3-D UAV imitation (learning.imitation.uav) and the GridNav DQN navigator (.gridnav.dqn)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import torch

from learning.env_ids import make_env
from learning.evaluation.harness import QPolicy, run_trials, trial_seeds
from learning.imitation.fit import BCConfig, fit_policy
from learning.imitation.uav.data import LatticeExpert, collect, optimal_actions, training_seeds
from learning.imitation.uav.policy import (
    D4_KWARGS,
    ENV_ID,
    MOVE_CELL,
    N_ACTIONS,
    UavFeatures,
    UavImitationPolicy,
    UavPolicyNet,
    to_dqn_checkpoint,
)
from learning.imitation.uav.train import UavImitateConfig, imitate_uav
from sim.core.lattice import THESIS_MOVES

torch.set_num_threads(1)
SMALL_BC = BCConfig(hidden=(64, 64), dropout=0.0, lr=3e-3, batch_size=128, max_epochs=15,
                    patience=4, loss="optimal")  # fmt: skip
LAYOUTS = [
    ("d4", 0.5),
    ("d4", 0.2),
    ("clutter", 0.2),
    ("d3", 0.1),
]


class _Prefers(torch.nn.Module):
    """A fake policy net: fixed logits, ``action`` highest."""

    def __init__(self, features: UavFeatures, action: int) -> None:
        super().__init__()
        self.features = features
        self.logits = torch.arange(N_ACTIONS, dtype=torch.float32) * 0.1
        self.logits[action] = 10.0

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.logits.expand(len(x), -1)


def test_d4_kwargs_give_the_scenes_of_uavgrid_d4():
    a, b = make_env(ENV_ID, D4_KWARGS), make_env("mjpath/UavGrid-D4-v0")
    for seed in range(5):
        a.reset(seed=seed)
        b.reset(seed=seed)
        assert a.unwrapped.task.scene.digest() == b.unwrapped.task.scene.digest()


@pytest.mark.parametrize(("layout", "delta"), LAYOUTS)
def test_expert_reaches_every_goal_on_a_shortest_path_without_refusals(layout, delta):
    seeds = training_seeds(4 if layout == "d3" else 12, 0)
    data, stats = collect(seeds, None, UavFeatures(), beta=1.0, rng=np.random.default_rng(0),
                          env_kwargs={"layout": layout, "delta": delta})  # fmt: skip
    assert stats.success.all()
    assert np.array_equal(stats.moves, stats.optimal_steps)
    assert stats.refused.sum() == 0
    # every label is an optimal move, and there is one sample per step
    assert data.optimal[np.arange(len(data)), data.y].all()
    assert len(data) == stats.steps.sum()


def test_optimal_actions_go_one_move_closer_through_free_segments():
    env = make_env(ENV_ID, D4_KWARGS)
    env.reset(seed=3)
    task = env.unwrapped.task
    expert = LatticeExpert(task)
    here = tuple(task.index)
    opt = optimal_actions(task.plus, expert.dist, here)
    assert opt.any()
    for a in range(N_ACTIONS):
        env.reset(seed=3)
        env.step(a)
        moved = tuple(task.index) != here
        closer = moved and expert.dist[tuple(task.index)] == expert.dist[here] - 1
        assert opt[a] == closer, a


def test_features_follow_the_documented_layout():
    f = UavFeatures(rays=True, history=2, visits=True)
    assert f.size == 44 + 12 + 27
    env = make_env(ENV_ID, D4_KWARGS)
    seed = next(s for s in range(50) if env.reset(seed=s)[0][3 + MOVE_CELL[4]] == 0)
    obs, info = env.reset(seed=seed)  # a start whose forward neighbour is free
    policy = UavImitationPolicy(_Prefers(f, 4), mask_blocked=False)
    slots = np.array([0])
    policy.reset(0, env, obs, info)
    X = policy.observe(obs[None], slots)[0]
    assert np.array_equal(X[:44], obs)
    assert not X[44:56].any()  # no history yet
    assert X[56 + 13] == pytest.approx(1 / 3)  # the start, visited once
    # patch: 1 exactly where the robot sphere collides (outside = 1)
    task = env.unwrapped.task
    occ = np.pad(task.world.occupancy(), 1, constant_values=True)
    i, j, k = task.index
    assert np.array_equal(X[3:30], occ[i : i + 3, j : j + 3, k : k + 3].reshape(-1))
    for a in (4, 5):  # forward then back: the start is visited twice
        policy.commit(slots, np.array([a]))
        obs, *_ = env.step(a)
        X = policy.observe(obs[None], slots)[0]
    assert X[56 + 13] == pytest.approx(2 / 3)
    hist = X[44:56].reshape(2, 6)
    assert hist[0].argmax() == 4 and hist[1].argmax() == 5 and hist.sum() == 2


def test_move_cells_are_the_patch_neighbours_of_the_thesis_moves():
    for a, move in enumerate(THESIS_MOVES):
        offset = np.unravel_index(MOVE_CELL[a], (3, 3, 3))
        assert np.array_equal(np.array(offset) - 1, move)


def test_refused_move_is_not_repeated_with_mask_refused():
    env = make_env(ENV_ID, D4_KWARGS)
    slots = np.array([0])
    for mask_refused in (True, False):
        obs, info = env.reset(seed=0)  # start on x = 0: backward (5) leaves the workspace
        policy = UavImitationPolicy(
            _Prefers(UavFeatures(), 5), mask_blocked=False, mask_refused=mask_refused
        )
        policy.reset(0, env, obs, info)
        refused = []
        for _ in range(6):
            here = tuple(env.unwrapped.task.index)
            a = int(policy.act(obs[None], slots)[0])
            obs, *_ = env.step(a)
            if tuple(env.unwrapped.task.index) == here:
                refused.append((here, a))
        if mask_refused:
            assert len(refused) == len(set(refused)) > 0
        else:
            assert len(refused) == 6 and len(set(refused)) == 1
    obs, info = env.reset(seed=0)
    policy = UavImitationPolicy(_Prefers(UavFeatures(), 5), mask_blocked=True)
    policy.reset(0, env, obs, info)
    assert policy.act(obs[None], slots)[0] != 5  # the patch shows outside = 1


def test_training_seeds_avoid_the_evaluation_trials():
    held = np.concatenate([trial_seeds(0, r, 1000) for r in range(3)])
    seeds = training_seeds(5000, 0)
    assert len(np.unique(seeds)) == 5000
    assert not np.isin(seeds, held).any()
    assert np.array_equal(seeds, training_seeds(5000, 0))
    assert not np.isin(training_seeds(500, 1), seeds).any()


@pytest.fixture(scope="module")
def small_run():
    cfg = UavImitateConfig(algo="dagger", train_scenes=150, val_scenes=30, bc=SMALL_BC,
                           iterations=1, fresh_scenes=40)  # fmt: skip
    return imitate_uav(cfg)


def test_bc_on_a_small_dataset_learns_optimal_moves(small_run):
    held, _ = collect(trial_seeds(0, 0, 40), None, UavFeatures(), beta=1.0,
                      rng=np.random.default_rng(1))  # fmt: skip
    with torch.no_grad():
        pred = small_run.net(torch.from_numpy(held.X)).argmax(1).numpy()
    assert held.optimal[np.arange(len(pred)), pred].mean() > 0.9


def test_dagger_adds_expert_labelled_learner_states(small_run):
    rounds = small_run.rounds
    assert rounds[1]["total_samples"] > rounds[0]["total_samples"]
    data = small_run.data
    assert len(data.seeds) == 150 + 40
    assert data.optimal[np.arange(len(data)), data.y].all()
    assert (data.episode >= 150).sum() > 0


def test_exported_dqn_checkpoint_acts_like_the_policy(small_run, tmp_path):
    net = small_run.net
    path = tmp_path / "q.pt"
    to_dqn_checkpoint(net, str(path), ENV_ID, D4_KWARGS, {})
    qpolicy, payload = QPolicy.from_checkpoint(str(path))
    env = make_env(ENV_ID, payload["env_kwargs"])
    assert (payload["network"]["obs_dim"], payload["network"]["n_actions"]) == (44, 6)
    obs = np.stack([env.reset(seed=s)[0] for s in range(20)])
    obs[:, 30:] = np.random.default_rng(0).random((20, 14))  # rays: ignored by this policy
    unmasked = UavImitationPolicy(net, mask_blocked=False, mask_refused=False)
    with torch.no_grad():
        mine = net(torch.from_numpy(obs[:, :30].copy())).argmax(1).numpy()
    assert np.array_equal(qpolicy.act(obs, np.arange(20)), mine)
    # and through learning.evaluation.harness's rollouts: the same outcomes as collect's
    seeds = trial_seeds(0, 0, 30)
    trials = run_trials(ENV_ID, qpolicy, seeds, env_kwargs=D4_KWARGS)
    _, stats = collect(seeds, unmasked, net.features, beta=0.0,
                       rng=np.random.default_rng(0), label=False)  # fmt: skip
    assert [t.found for t in trials] == stats.success.tolist()


def test_policy_with_memory_runs_in_learning_evaluate(small_run):
    f = UavFeatures(history=2, visits=True)
    net = UavPolicyNet.for_env(make_env(ENV_ID, D4_KWARGS), f, (32,), 0.0)
    policy = UavImitationPolicy(net)
    seeds = trial_seeds(0, 0, 8)
    trials = run_trials(ENV_ID, policy, seeds, env_kwargs=D4_KWARGS, batch=4)
    _, stats = collect(seeds, UavImitationPolicy(net), f, beta=0.0,
                       rng=np.random.default_rng(0), label=False)  # fmt: skip
    assert [t.found for t in trials] == stats.success.tolist()
    assert [t.steps for t in trials] == stats.steps.tolist()


def test_policy_checkpoint_round_trip(small_run):
    net = small_run.net
    again = UavPolicyNet.from_checkpoint(net.checkpoint())
    x = torch.rand(16, net.features.size)
    with torch.no_grad():
        assert torch.equal(net(x), again(x))
    with pytest.raises(ValueError, match="format"):
        UavPolicyNet.from_checkpoint({"format": "other"})


def test_fit_policy_trains_any_logits_module():
    torch.manual_seed(0)  # the net's initial weights: not whatever the worker's last test left
    rng = np.random.default_rng(0)
    X = rng.random((400, 5)).astype(np.float32)
    y = (X[:, 0] > 0.5).astype(np.int8)
    opt = np.eye(2, dtype=bool)[y]
    net = torch.nn.Sequential(torch.nn.Linear(5, 16), torch.nn.ReLU(), torch.nn.Linear(16, 2))
    res = fit_policy(net, (X, y, opt), (X, y, opt), replace(SMALL_BC, max_epochs=100, patience=100))
    assert res.val_optimal_acc[res.best_epoch] > 0.9


def test_gridnav_dqn_navigator_round_trips_and_scores(tmp_path):
    from learning.imitation.gridnav.dqn import GRIDNAV_DQN, QNavNet, train_gridnav_dqn
    from learning.imitation.gridnav.eval import evaluate_navigator
    from sim.gridnav.maps import ObsSpec, map_seeds, maps_from_seeds

    spec = ObsSpec(history=2)
    base = replace(GRIDNAV_DQN, num_envs=2, learning_starts=200, buffer_size=2000,
                   checkpoint_interval=1000, hidden=(32,))  # fmt: skip
    net, summary = train_gridnav_dqn(spec, total_steps=1000, run_dir=tmp_path, base=base)
    assert summary["steps"] == 1000
    again = QNavNet.from_checkpoint(tmp_path / "checkpoint.safetensors")
    assert again.spec == spec
    x = torch.rand(8, spec.size)
    with torch.no_grad():
        assert torch.equal(net(x), again(x))
    maps = maps_from_seeds(map_seeds(999, 20))
    report = evaluate_navigator("dqn", maps, net=again, timing_repeats=5)
    assert 0.0 <= report["rollout"]["success_rate"] <= 1.0
    assert report["rollout"]["collisions_per_episode"] == 0  # masked rollouts never collide


def test_refused_block_flags_the_moves_refused_from_this_waypoint():
    f = UavFeatures(refused=True)
    assert f.size == 30 + 6 and not f.memoryless
    env = make_env(ENV_ID, D4_KWARGS)
    obs, info = env.reset(seed=0)
    policy = UavImitationPolicy(_Prefers(f, 5), mask_blocked=False, mask_refused=False)
    slots = np.array([0])
    policy.reset(0, env, obs, info)
    assert not policy.observe(obs[None], slots)[0, 30:].any()
    policy.commit(slots, np.array([5]))  # backward from x = 0: out of the workspace
    obs, *_ = env.step(5)
    assert policy.observe(obs[None], slots)[0, 30:].tolist() == [0, 0, 0, 0, 0, 1]


@pytest.fixture(scope="module")
def memory_run(tmp_path_factory):
    """A tiny DAgger run with history and visits through ``mjpath train``."""
    from mjpath.commands import train as cli

    run = tmp_path_factory.mktemp("uav") / "run"
    argv = ["--env", "mjpath/UavSensor-v0", "--algo", "dagger", "--train-scenes", "40",
            "--val-scenes", "10", "--dagger-iters", "1", "--fresh-scenes", "10", "--hidden", "32",
            "--epochs", "3", "--history", "2", "--visits", "--eval-trials", "5", "--out", str(run)]  # fmt: skip
    assert cli.main(argv) == 0
    return run


def test_mjpath_evaluate_scores_a_memory_checkpoint_as_its_own_evaluator(memory_run, tmp_path):
    # evaluate_uav rolls out the first repeat's trials of its eval_seed; mjpath evaluate
    # --repeats 1 --seed <same> runs the same trials with the same masked memory policy
    import json

    from learning.experiments.checkpoint_file import load_checkpoint
    from learning.imitation.uav.eval import evaluate_uav
    from mjpath.commands import evaluate as evaluate_cli

    report = json.loads((memory_run / "eval.json").read_text())  # mjpath train's, 5 trials
    assert report["trials"] == 5 and report["env_id"] == ENV_ID
    assert report["found_path_rate"] == report["heldout"]["rollout"]["found_path_rate"]
    assert {"rollout_unmasked", "heldout_expert_states", "timing"} <= report["heldout"].keys()
    net = UavPolicyNet.from_checkpoint(load_checkpoint(memory_run / "checkpoint.safetensors"))
    own = evaluate_uav(net, trials=30, eval_seed=0)["rollout"]
    out = tmp_path / "e.json"
    argv = ["--checkpoint", str(memory_run / "checkpoint.safetensors"), "--trials", "30",
            "--repeats", "1", "--seed", "0", "--json", str(out)]  # fmt: skip
    assert evaluate_cli.main(argv) == 0
    ev = json.loads(out.read_text())
    assert 0 < own["found_path_rate"] < 1 and own["collision_rate"] > 0  # figures that can differ
    assert ev["found_path_rate"] == own["found_path_rate"]
    assert ev["collision_rate"] == own["collision_rate"]
    assert ev["mean_path_ratio"] == pytest.approx(own["mean_path_ratio"])
    assert ev["policy"] == "dagger" and ev["env_kwargs"] == D4_KWARGS
    # another seed is other scenes: the equalities above are not vacuous
    argv[argv.index("--seed") + 1] = "1"
    assert evaluate_cli.main(argv) == 0
    assert json.loads(out.read_text())["found_path_rate"] != own["found_path_rate"]


def test_load_policy_restores_the_memory_policy(memory_run):
    from learning.evaluation.policies import load_policy

    policy, payload = load_policy(memory_run / "checkpoint.safetensors")
    assert isinstance(policy, UavImitationPolicy)
    assert policy.features == UavFeatures(history=2, visits=True)
    assert policy.mask_blocked and policy.mask_refused
    assert payload["env_id"] == ENV_ID and payload["spaces"] == {"obs_dim": 44, "n_actions": 6}


def test_render_films_a_memory_policy_checkpoint(memory_run, tmp_path, capsys):
    from learning.evaluation.harness import run_trials, trial_seeds
    from learning.evaluation.policies import load_policy
    from mjpath.commands import render as render_cli

    policy, payload = load_policy(memory_run / "checkpoint.safetensors")
    # a seed whose first trial the policy solves: a short flight keeps the video short
    seed = next(
        s for s in range(40)
        if run_trials(ENV_ID, policy, trial_seeds(s, 0, 1), env_kwargs=payload["env_kwargs"])[0].found
    )  # fmt: skip
    out = tmp_path / "v.mp4"
    argv = ["--checkpoint", str(memory_run / "checkpoint.safetensors"), "--episodes", "1",
            "--seed", str(seed), "--width", "64", "--height", "48", "--fps", "10", "--out", str(out)]  # fmt: skip
    rc = render_cli.main(argv)
    text = capsys.readouterr()
    if rc == 1 and "OpenGL" in text.err:
        pytest.skip(f"no off-screen GL: {text.err.strip()}")
    assert rc == 0 and out.stat().st_size > 0
    # the memory policy flew as in learning.evaluation.harness: it reached the goal in the video too
    assert "1 episodes (1 reached the goal)" in text.out


def test_wrong_env_for_a_uav_checkpoint_is_one_line_exit_1(memory_run, tmp_path, capsys):
    from mjpath.commands import evaluate as evaluate_cli
    from mjpath.commands import render as render_cli

    ckpt = ["--checkpoint", str(memory_run / "checkpoint.safetensors")]
    wrong = ["--env", "mjpath/UavGrid-D4-v0"]
    assert evaluate_cli.main([*ckpt, *wrong, "--trials", "2"]) == 1
    assert render_cli.main([*ckpt, *wrong, "--out", str(tmp_path / "v.mp4")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all("obs_dim=44" in e and "obs_dim=12" in e for e in err)
    assert not (tmp_path / "v.mp4").exists()

"""Expert datasets, map splits, behaviour cloning, DAgger and the navigation metrics."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from learning.imitation.fit import BCConfig
from learning.imitation.gridnav.data import Expert, NavDataset, expert_dataset, split_by_map
from learning.imitation.gridnav.eval import (
    dataset_accuracy,
    decision_timing,
    expert_navigator,
    learner_navigator,
    optimistic_navigator,
    random_navigator,
    rollout,
)
from learning.imitation.gridnav.policy import PolicyMLP
from learning.imitation.gridnav.train import DAggerConfig, collect_on_policy, dagger, train_bc
from sim.gridnav.maps import DOWN, RIGHT, GridMap, ObsSpec, map_seeds, maps_from_seeds
from tests.conftest import data_file

torch.set_num_threads(1)


@pytest.fixture(scope="module")
def maps() -> list[GridMap]:
    return maps_from_seeds(map_seeds(3, 150))


@pytest.fixture(scope="module")
def data(maps) -> NavDataset:
    return expert_dataset(maps, ObsSpec())


def test_expert_dataset_of_a_hand_built_map_equals_the_documented_layout():
    occ = np.zeros((10, 10), bool)
    occ[1, 0] = occ[1, 1] = True  # wall below the start: the only way is right first
    ds = expert_dataset([GridMap(occ, (0, 0), (2, 0))], ObsSpec(history=1))
    # path (0,0) (0,1) (0,2) (1,2) (2,2) (2,1) (2,0): 6 moves
    assert len(ds) == 6 and ds.y.dtype == np.int8 and ds.X.dtype == np.float32
    np.testing.assert_array_equal(ds.y, [RIGHT, RIGHT, DOWN, DOWN, 2, 2])
    np.testing.assert_array_equal(ds.X[0], [1, 1, 1, 1, 0, 0, 1, 1, 1, 2, 0, 0, 0, 0, 0])
    np.testing.assert_array_equal(ds.X[1], [1, 1, 1, 0, 0, 0, 1, 1, 0, 2, -1, 0, 0, 0, 1])
    np.testing.assert_array_equal(ds.optimal[0], [False, False, False, True])


def test_every_label_is_an_optimal_move(data):
    assert np.all(data.optimal[np.arange(len(data)), data.y])
    assert data.optimal.sum(axis=1).min() >= 1


def test_split_has_no_map_in_two_parts(data):
    tr, va, te = split_by_map(len(data.maps), (0.7, 0.15, 0.15), np.random.default_rng(0))
    assert len(np.intersect1d(tr, va)) == len(np.intersect1d(tr, te)) == 0
    assert len(np.intersect1d(va, te)) == 0
    assert len(tr) + len(va) + len(te) == len(data.maps)
    seeds = [{m.seed for m in data.subset_maps(p).maps} for p in (tr, va, te)]
    assert not (seeds[0] & seeds[1]) and not (seeds[0] & seeds[2]) and not (seeds[1] & seeds[2])
    sub = data.subset_maps(va)
    assert len(sub) == np.isin(data.map_ids, va).sum()


def test_saved_file_has_the_external_key_layout(data, tmp_path):
    path = tmp_path / "d.npz"
    data.save(path)
    ours = np.load(path)
    ext = np.load(data_file("robot_navigation/large_training_dataset.npz"))
    for key in ext.files:
        assert ours[key].dtype == ext[key].dtype, key
        assert ours[key].shape[1:] == ext[key].shape[1:], key
    assert ours["path_lengths"].sum() - len(data.maps) == len(ours["X_train"])
    back = NavDataset.load(path)
    np.testing.assert_array_equal(back.X, data.X)
    assert [m.seed for m in back.maps] == [m.seed for m in data.maps]


def test_bc_on_a_tiny_dataset_learns_past_a_threshold(data):
    tr, va, _ = split_by_map(len(data.maps), (0.8, 0.2, 0.0), np.random.default_rng(1))
    res = train_bc(data.subset_maps(tr), data.subset_maps(va), BCConfig(max_epochs=25, patience=25))
    acc = dataset_accuracy(
        res.net, data.subset_maps(va).X, data.subset_maps(va).y, data.subset_maps(va).optimal
    )
    # always-most-common-move scores ~0.3; a 3x3 view + goal delta MLP reaches ~0.9
    assert acc["optimal_acc"] > 0.8
    assert res.val_loss[res.best_epoch] < res.val_loss[0]


def test_dagger_adds_expert_labelled_learner_states(maps, data):
    net = PolicyMLP(ObsSpec()).eval()  # untrained: wanders off the expert's path
    expert = Expert(maps)
    new, _ = collect_on_policy(net, expert, maps, beta=0.0, steps=20, rng=np.random.default_rng(0))
    assert len(new) > len(data)
    # the labels are the expert's move from the learner's state
    pos = np.stack([new.X[:, 9], new.X[:, 10]], axis=1)  # goal delta -> position
    goals = np.array([maps[i].goal for i in new.map_ids])
    cells = goals - pos.astype(np.int64)
    np.testing.assert_array_equal(new.y, expert.act(new.map_ids, cells))
    assert np.all(new.optimal[np.arange(len(new)), new.y])
    tr, va, _ = split_by_map(len(maps), (0.8, 0.2, 0.0), np.random.default_rng(0))
    res = dagger(
        data.subset_maps(tr),
        data.subset_maps(va),
        BCConfig(max_epochs=3),
        DAggerConfig(iterations=1, beta=0.0),
    )
    assert len(res.data) > len(data.subset_maps(tr)) and res.rounds[0]["new_samples"] > 0


def test_success_metric_known_answers(maps):
    expert = Expert(maps)
    spec = ObsSpec()
    ex = rollout(expert_navigator(expert), maps, spec, expert=expert).summary()
    assert ex["success_rate"] == 1.0 and ex["path_efficiency"] == 1.0 and ex["spl"] == 1.0
    assert ex["collisions_per_episode"] == 0 and ex["on_policy_optimal_acc"] == 1.0
    rnd = rollout(
        random_navigator(np.random.default_rng(0)), maps, spec, max_steps=50, expert=expert
    ).summary()
    assert rnd["success_rate"] < 0.4 and rnd["collisions_per_episode"] > 1
    assert rnd["loop_rate"] > 0.5
    # free-space replanning on a finite solvable grid always arrives, rarely optimally
    opt = rollout(optimistic_navigator(), maps, spec, expert=expert).summary()
    assert opt["success_rate"] == 1.0 and 0.8 < opt["path_efficiency"] < 1.0


def test_masked_learner_never_collides(maps):
    net = PolicyMLP(ObsSpec()).eval()
    stats = rollout(learner_navigator(net, mask_blocked=True), maps[:40], ObsSpec(), 30)
    assert stats.collisions.sum() == 0


def test_decision_timing_measures_the_calls_it_names(maps, monkeypatch):
    # 0 < t < 1 held for any number. A fake clock that only the slowed calls advance (by
    # known amounts) makes the medians exact whatever the load (-n 2): each field must
    # hold its own call's time and no other's
    import types

    import planners.astar as astar_module
    from learning.imitation.gridnav import eval as imitation_eval
    from planners.astar import GridSearch

    now = [0.0]
    clock = types.SimpleNamespace(perf_counter=lambda: now[0])
    monkeypatch.setattr(imitation_eval, "time", clock)
    monkeypatch.setattr(astar_module, "time", clock)
    net = PolicyMLP(ObsSpec()).eval()
    base = decision_timing(net, maps[:5], repeats=5)
    assert all(base[k] == 0.0 for k in ("astar_search_s", "astar_call_s", "policy_decision_s",
                                        "observe_s"))  # fmt: skip
    search, decide = GridSearch._run, imitation_eval.policy_actions

    def slow_search(self, *args):
        now[0] += 0.02
        return search(self, *args)

    def slow_decide(*args):
        now[0] += 0.04
        return decide(*args)

    monkeypatch.setattr(GridSearch, "_run", slow_search)
    monkeypatch.setattr(imitation_eval, "policy_actions", slow_decide)
    slow = decision_timing(net, maps[:5], repeats=5)
    for key, added in (
        ("astar_search_s", 0.02),
        ("astar_call_s", 0.02),
        ("policy_decision_s", 0.04),
    ):
        assert slow[key] == pytest.approx(added, abs=1e-12), (key, slow[key])
    assert slow["observe_s"] == 0.0  # not a timed call of either
    n_states = len(maps[:5])
    assert slow["policy_batched_per_state_s"] == pytest.approx(0.04 / n_states, abs=1e-12)


def test_cli_dataset_writes_file_and_refuses_bad_spec(tmp_path):
    import mjpath.commands.dataset as cli

    out = tmp_path / "d.npz"
    assert cli.main(["--maps", "5", "--history", "2", "--out", str(out)]) == 0
    assert np.load(out)["X_train"].shape[1] == ObsSpec(history=2).size
    assert cli.main(["--maps", "5", "--view", "4", "--out", str(tmp_path / "bad.npz")]) == 1
    assert not (tmp_path / "bad.npz").exists()


@pytest.fixture(scope="module")
def cli_run(tmp_path_factory):
    """A tiny DAgger run through ``mjpath train --env mjpath/GridNav-v0``."""
    from mjpath.commands import train as cli

    run = tmp_path_factory.mktemp("gridnav") / "run"
    args = ["--env", "mjpath/GridNav-v0", "--train-maps", "80", "--eval-maps", "10",
            "--epochs", "8", "--eval-trials", "20", "--out", str(run)]  # fmt: skip
    assert cli.main(["--algo", "dagger", "--dagger-iters", "1", *args]) == 0
    return run, args


def test_cli_train_imitates_evaluates_and_rescores(cli_run, tmp_path):
    import json

    from mjpath.commands import train as cli

    run, args = cli_run
    report = json.loads((run / "eval.json").read_text())
    # the shared schema at the top, the learner's own benchmark under "heldout"
    assert {"found_path_rate", "collision_rate", "mean_path_ratio", "mean_return", "trials",
            "repeats", "env_id", "heldout"} <= report.keys()  # fmt: skip
    assert report["env_id"] == "mjpath/GridNav-v0" and report["trials"] == 20
    assert {"rollout", "rollout_unmasked", "test_split", "heldout_expert_states",
            "timing"} <= report["heldout"].keys()  # fmt: skip
    again = tmp_path / "again"
    ckpt = ["--env", "mjpath/GridNav-v0", "--checkpoint", str(run / "checkpoint.safetensors"),
            "--eval-maps", "10", "--eval-trials", "20", "--out", str(again)]  # fmt: skip
    assert cli.main(ckpt) == 0
    again_report = json.loads((again / "eval.json").read_text())
    # same maps and trials, same greedy policy
    assert again_report["heldout"]["rollout"] == report["heldout"]["rollout"]
    assert again_report["found_path_rate"] == report["found_path_rate"]
    bad = [a if a != str(run) else str(tmp_path / "bad") for a in args]
    assert cli.main(["--map-root", "4", "--eval-root", "4", *bad]) == 1
    assert cli.main(["--fresh-maps", "5", "--fresh-root", "999", *bad]) == 1
    assert not (tmp_path / "bad").exists()


def test_mjpath_evaluate_scores_an_imitation_checkpoint_as_its_own_rollouts(cli_run, tmp_path):
    # same trials (the maps env.reset(seed) draws for learning.evaluation.harness's trial seeds),
    # same masked greedy policy: the same found and collision figures, trial by trial
    import json

    from learning.evaluation.harness import evaluate, trial_seeds
    from learning.experiments.checkpoint_file import load_checkpoint
    from learning.imitation.gridnav.policy import GridNavPolicy
    from mjpath.commands import evaluate as evaluate_cli

    run, _ = cli_run
    out = tmp_path / "e.json"
    argv = ["--checkpoint", str(run / "checkpoint.safetensors"), "--trials", "40",
            "--repeats", "1", "--seed", "5", "--json", str(out)]  # fmt: skip
    assert evaluate_cli.main(argv) == 0
    report = json.loads(out.read_text())
    net = PolicyMLP.from_checkpoint(load_checkpoint(run / "checkpoint.safetensors"))
    maps = maps_from_seeds(trial_seeds(5, 0, 40))
    own = rollout(learner_navigator(net), maps, net.spec)
    assert 0 < own.success.mean() < 1  # a figure that can disagree
    assert report["found_path_rate"] == own.success.mean()
    assert report["collision_rate"] == (own.collisions > 0).mean() == 0  # masked
    assert report["mean_path_ratio"] == pytest.approx(own.summary()["mean_path_ratio"])
    assert report["policy"] == "dagger"
    # unmasked, collisions happen, and the env-side policy counts them the same way
    free = evaluate("mjpath/GridNav-v0", GridNavPolicy(net, mask_blocked=False), trials=40,
                    repeats=1, seed=5, env_kwargs={})  # fmt: skip
    loose = rollout(learner_navigator(net, mask_blocked=False), maps, net.spec)
    assert free.collision_rate == (loose.collisions > 0).mean() > 0
    assert free.found_path_rate == loose.success.mean()
    # other trials give other figures: the comparison above is not vacuous
    other = rollout(learner_navigator(net), maps_from_seeds(trial_seeds(6, 0, 40)), net.spec)
    assert other.success.tolist() != own.success.tolist()


def test_free_moves_read_from_the_view_equal_the_simulators(maps):
    from learning.imitation.gridnav.policy import free_moves_from_view
    from sim.gridnav.maps import GridNavSim

    rng = np.random.default_rng(0)
    for spec in (ObsSpec(), ObsSpec(view=5, history=2, visits=True)):
        sim = GridNavSim(maps[:40], spec)
        for _ in range(15):
            assert np.array_equal(free_moves_from_view(sim.observe(), spec), sim.free_moves())
            sim.step(rng.integers(0, 4, size=40))
    with pytest.raises(ValueError, match="view of 3"):
        free_moves_from_view(np.zeros((1, 3)), ObsSpec(view=1))


def test_wrong_env_for_a_gridnav_checkpoint_is_one_line_exit_1(cli_run, capsys):
    from mjpath.commands import evaluate as evaluate_cli

    run, _ = cli_run
    argv = ["--checkpoint", str(run / "checkpoint.safetensors"), "--env", "mjpath/UavGrid-D1-v0"]
    assert evaluate_cli.main([*argv, "--trials", "2"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "obs_dim=11" in err[0] and "mjpath/UavGrid-D1-v0" in err[0]


def test_dagger_on_fresh_maps_aggregates_their_samples(data):
    tr, va, _ = split_by_map(len(data.maps), (0.8, 0.2, 0.0), np.random.default_rng(0))
    train = data.subset_maps(tr)
    res = dagger(
        train,
        data.subset_maps(va),
        BCConfig(max_epochs=2),
        DAggerConfig(iterations=2, fresh_maps=15, fresh_root=7),
    )
    assert len(res.data.maps) == len(train.maps) + 30
    assert {m.seed for m in res.data.maps[-30:]} == set(range(7_000_000, 7_000_030))
    fresh = res.data.map_ids >= len(train.maps)
    assert fresh.any() and np.all(res.data.optimal[np.arange(len(res.data)), res.data.y])


def test_no_flat_imitation_modules_beside_the_package():
    """The wheel's package list is tests/test_packaging.py's; here: no shims beside it."""
    from pathlib import Path

    repo = Path(__file__).resolve().parents[1]
    assert (repo / "learning" / "imitation" / "gridnav" / "__init__.py").is_file()
    assert not list((repo / "learning").glob("imitation*.py"))


def test_gridnav_baselines_get_the_shared_report_too(tmp_path, capsys):
    import json

    from mjpath.commands import evaluate as evaluate_cli
    from mjpath.commands import train as cli

    target = tmp_path / "astar.json"
    argv = ["--planner", "astar", "--env", "mjpath/GridNav-v0", "--trials", "30", "--repeats", "2",
            "--json", str(target)]  # fmt: skip
    assert evaluate_cli.main(argv) == 0
    report = json.loads(target.read_text())
    # A* on the grid itself: every trial found, never refused, optimal length exactly
    assert report["found_path_rate"] == 1.0 and report["collision_rate"] == 0.0
    assert report["mean_path_ratio"] == 1.0 and report["policy"] == "astar"
    for algo, found in (("astar", 1.0), ("random", None)):
        run = tmp_path / algo
        args = ["--env", "mjpath/GridNav-v0", "--algo", algo, "--eval-maps", "10",
                "--eval-trials", "30", "--out", str(run)]  # fmt: skip
        assert cli.main(args) == 0
        out = json.loads((run / "eval.json").read_text())
        assert out["policy"] == algo and out["heldout"]["algo"] == algo
        if found is not None:
            assert out["found_path_rate"] == found == out["heldout"]["rollout"]["success_rate"]
        else:  # a random walk refuses moves and rarely arrives: the figures can differ from 1 and 0
            assert out["collision_rate"] > 0 and out["found_path_rate"] < 1
    assert evaluate_cli.main(["--planner", "prm", *argv[2:]]) == 1
    assert "only the astar baseline" in capsys.readouterr().err

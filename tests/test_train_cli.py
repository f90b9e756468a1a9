"""mjpath train and mjpath evaluate: run folders, exit codes, one-line errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from mjpath.commands import evaluate as evaluate_cli
from mjpath.commands import train as train_cli

REPO = Path(__file__).resolve().parents[1]

SMALL = ["--env", "CartPole-v1", "--preset", "thesis-a", "--steps", "600", "--no-progress",
         "--set", "learning_starts=100", "--set", "hidden=[16,16]", "--set", "checkpoint_interval=200",
         "--eval-trials", "4"]  # fmt: skip


def test_train_writes_a_complete_run_folder(tmp_path, capsys):
    out = tmp_path / "run"
    assert train_cli.main([*SMALL, "--out", str(out), "--seed", "3"]) == 0
    for name in ("config.json", "metrics.csv", "checkpoint.safetensors", "reward.png", "eval.json"):
        assert (out / name).is_file(), name
    config = json.loads((out / "config.json").read_text())
    assert config["seed"] == 3 and config["hidden"] == [16, 16] and config["total_steps"] == 600
    report = json.loads((out / "eval.json").read_text())  # strict JSON: NaN became null
    assert report["trials"] == 4 and report["env_id"] == "CartPole-v1"
    header = (out / "metrics.csv").read_text().splitlines()[0]
    assert header == "episode,step,return,length,epsilon,loss,success,collisions"
    assert "steps/s" in capsys.readouterr().err


def test_resume_of_a_finished_run_keeps_its_metrics(tmp_path):
    out = tmp_path / "run"
    assert train_cli.main([*SMALL, "--out", str(out), "--eval-trials", "0"]) == 0
    before = (out / "metrics.csv").read_text()
    assert (
        train_cli.main(["--out", str(out), "--resume", "--no-progress", "--eval-trials", "0"]) == 0
    )
    assert (out / "metrics.csv").read_text() == before


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--set", "learning_starts=100000"], "learning_starts"),
        (["--set", "no_such_key=1"], "unknown config key"),
    ],
)
def test_user_errors_exit_1_with_one_line(tmp_path, capsys, argv, message):
    assert train_cli.main([*SMALL, "--out", str(tmp_path / "r"), *argv]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0] and err[0].startswith("mjpath train: error:")
    assert not (tmp_path / "r" / "checkpoint.safetensors").exists()


def test_resume_without_a_run_folder_is_refused(tmp_path, capsys):
    assert train_cli.main(["--resume", "--out", str(tmp_path / "none")]) == 1
    assert "--resume needs" in capsys.readouterr().err


def test_bad_arguments_exit_2():
    with pytest.raises(SystemExit) as exc:
        train_cli.main(["--steps", "10", "--episodes", "10"])
    assert exc.value.code == 2


@pytest.mark.parametrize("env", ["mjpath/NoSuchEnv-v0", "this:Zen-v0"])
def test_an_unregistered_env_is_a_bad_argument(tmp_path, capsys, env):
    with pytest.raises(SystemExit) as exc:
        train_cli.main([*SMALL, "--out", str(tmp_path / "r"), "--env", env])
    err = capsys.readouterr().err.strip().splitlines()
    assert exc.value.code == 2 and len(err) == 1 and "argument --env" in err[0] and env in err[0]
    assert not (tmp_path / "r").exists()


def test_evaluate_cli_corrupt_and_mismatched_checkpoints(tmp_path, capsys):
    bad = tmp_path / "checkpoint.safetensors"
    bad.write_bytes(b"\x00garbage")
    assert evaluate_cli.main(["--checkpoint", str(bad), "--trials", "2"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not a readable checkpoint" in err[0]
    out = tmp_path / "run"
    assert train_cli.main([*SMALL, "--out", str(out), "--eval-trials", "0"]) == 0
    capsys.readouterr()
    assert (
        evaluate_cli.main(
            ["--checkpoint", str(out / "checkpoint.safetensors"), "--env", "mjpath/UavGrid-D1-v0"]
        )
        == 1
    )
    assert "obs_dim=4" in capsys.readouterr().err


def test_evaluate_cli_writes_the_report(tmp_path):
    target = tmp_path / "astar.json"
    argv = ["--planner", "astar", "--env", "mjpath/UavGrid-D1-v0", "--trials", "20", "--repeats", "2",
            "--json", str(target)]  # fmt: skip
    assert evaluate_cli.main(argv) == 0
    report = json.loads(target.read_text())
    for key in ("env_id", "trials", "repeats", "found_path_rate", "collision_rate", "mean_return",
                "mean_path_ratio", "mean_steps", "seconds"):  # fmt: skip
        assert key in report, key
    assert report["found_path_rate"] == 1.0 and len(report["repeats"]) == 2
    assert all({"found_path_rate", "collision_rate"} <= set(r) for r in report["repeats"])


def test_evaluate_help_names_every_planner_and_the_envs_they_serve(capsys):
    with pytest.raises(SystemExit) as exc:
        evaluate_cli.main(["--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert exc.value.code == 0
    assert all(name in text for name in evaluate_cli.PLANNERS)
    assert "ArmReach*: lattice" in text and "UavGrid: astar" in text


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--algo", "bc", "--env", "mjpath/UavGrid-D1-v0"], "not mjpath/UavGrid-D1-v0"),
        (["--algo", "dagger"], "give --env"),
        (
            ["--algo", "dagger", "--env", "mjpath/UavGrid-D4-v0", "--layout", "clutter"],
            "means layout='d4'",
        ),
    ],
)
def test_imitation_learners_refuse_envs_without_an_expert(tmp_path, capsys, argv, message):
    assert train_cli.main([*argv, "--out", str(tmp_path / "r")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0] and err[0].startswith("mjpath train: error:")
    assert not (tmp_path / "r").exists()


def test_train_dispatches_each_learner_and_lists_its_flags(capsys):
    for argv, flag in (
        ([], "--preset"),
        (["--algo", "bc", "--env", "mjpath/GridNav-v0"], "--train-maps"),
        (["--algo", "dqn", "--env", "mjpath/GridNav-v0"], "--train-maps"),
        (["--algo", "dagger", "--env", "mjpath/UavSensor-v0"], "--train-scenes"),
        (["--algo", "bc", "--env", "mjpath/UavGrid-D4-v0"], "--train-scenes"),
        (["--algo", "dqn", "--env", "mjpath/UavSensor-v0"], "--preset"),
        (["--env", "mjpath/UavSensor-v0", "--checkpoint", "c"], "--train-scenes"),  # re-score
    ):
        with pytest.raises(SystemExit) as exc:
            train_cli.main([*argv, "--help"])
        assert exc.value.code == 0 and flag in capsys.readouterr().out, argv


def test_gridnav_dqn_trains_through_train_and_loads_in_evaluate(tmp_path):
    out = tmp_path / "run"
    argv = ["--algo", "dqn", "--env", "mjpath/GridNav-v0", "--steps", "400", "--no-progress",
            "--set", "learning_starts=100", "--set", "num_envs=2", "--set", "buffer_size=1000",
            "--set", "hidden=[16]", "--set", "checkpoint_interval=200", "--eval-trials", "5",
            "--eval-maps", "5", "--history", "1", "--out", str(out)]  # fmt: skip
    assert train_cli.main(argv) == 0
    config = json.loads((out / "config.json").read_text())  # the DQN's own, which resume reads
    assert config["total_steps"] == 400 and config["env_kwargs"]["history"] == 1
    report = json.loads((out / "eval.json").read_text())
    assert report["policy"] == "dqn" and report["trials"] == 5
    assert report["heldout"]["rollout"]["maps"] == 5
    target = tmp_path / "e.json"
    ckpt = ["--checkpoint", str(out / "checkpoint.safetensors"), "--trials", "5", "--repeats", "1"]
    assert evaluate_cli.main([*ckpt, "--seed", "12345", "--json", str(target)]) == 0
    again = json.loads(target.read_text())
    assert again["found_path_rate"] == report["found_path_rate"]  # same trials, same greedy Q


def test_evaluate_refuses_a_checkpoint_of_no_policy_format(tmp_path, capsys):
    from learning.experiments.checkpoint_file import save_checkpoint

    path = tmp_path / "c.safetensors"
    save_checkpoint(path, {"format": "mjpath-dqn-resume-v2"})
    assert evaluate_cli.main(["--checkpoint", str(path), "--trials", "2"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "is not a policy checkpoint" in err[0]

"""TensorBoard events, the periodic evaluation and the append-only metrics.csv of a DQN run."""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest
import torch
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from learning.dqn.config import DQNConfig
from learning.dqn.presets import get_preset
from learning.dqn.train import train
from learning.dqn.train_log import EVAL_SEED
from learning.evaluation.batched import evaluate_batched
from learning.evaluation.harness import QPolicy
from learning.experiments import runs
from tests.oracles import read_metrics_csv

TINY = DQNConfig(
    env_id="CartPole-v1", total_steps=1_200, num_envs=2, hidden=(16, 16), batch_size=16,
    buffer_size=2_000, learning_starts=200, target_update_interval=100, checkpoint_interval=400,
    n_step=3, epsilon_decay=0.9, log_interval=150,
)  # fmt: skip
#: D1 on the vector env, evaluated (batched) at its last step
D1 = dataclasses.replace(
    get_preset("best-d1").config, total_steps=1_200, num_envs=4, hidden=(32, 32), batch_size=32,
    buffer_size=2_000, learning_starts=200, checkpoint_interval=400, log_interval=200,
    eval_interval=1_200, eval_trials=20, torch_threads=1,
)  # fmt: skip


def _scalars(run_dir) -> dict[str, list[tuple[int, float]]]:
    acc = EventAccumulator(str(run_dir), size_guidance={"scalars": 0})
    acc.Reload()
    return {tag: [(e.step, e.value) for e in acc.Scalars(tag)] for tag in acc.Tags()["scalars"]}


def _strip(rows):
    return [
        {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in r.items()}
        for r in rows
    ]


def test_tensorboard_points_are_the_means_of_their_window(tmp_path):
    """Each rollout point is the mean over exactly the episodes that ended since the
    previous point or sync point, at the log interval's crossings."""
    result = train(TINY, tmp_path / "run")
    scalars = _scalars(tmp_path / "run")
    for tag in ("train/loss", "train/mean_q", "train/epsilon", "time/steps_per_s",
                "rollout/ep_return", "rollout/ep_length", "rollout/success_rate"):  # fmt: skip
        assert tag in scalars, sorted(scalars)
    steps = [s for s, _ in scalars["train/epsilon"]]
    expected = [s for s in range(2, TINY.total_steps + 1, 2) if s // 150 != (s - 2) // 150]
    assert steps == expected
    rows = result.metrics
    syncs = list(range(0, TINY.total_steps, TINY.checkpoint_interval))
    for step, value in scalars["rollout/ep_length"]:
        start = max([p for p in [0, *steps] if p < step] + [q for q in syncs if q < step])
        window = [r["length"] for r in rows if start < r["step"] <= step]
        assert window and value == pytest.approx(np.mean(window), rel=1e-6)


def test_the_window_check_would_catch_a_missed_restart(tmp_path):
    """Sibling: means over the whole run so far (no restart) differ from the windows."""
    result = train(TINY, tmp_path / "run")
    lengths = _scalars(tmp_path / "run")["rollout/ep_length"]
    cumulative = [
        np.mean([r["length"] for r in result.metrics if r["step"] <= s]) for s, _ in lengths
    ]
    assert any(
        v != pytest.approx(c, rel=1e-6) for (_, v), c in zip(lengths, cumulative, strict=True)
    )


def test_logging_and_evaluating_do_not_change_the_run(tmp_path):
    quiet = train(D1)  # no run folder: no events, no evaluation
    logged = train(dataclasses.replace(D1, eval_interval=400), tmp_path / "run")
    assert _strip(quiet.metrics) == _strip(logged.metrics) and quiet.updates == logged.updates
    pairs = zip(
        quiet.q_network.state_dict().values(), logged.q_network.state_dict().values(), strict=True
    )
    assert all(torch.equal(x, y) for x, y in pairs)
    assert [s for s, _ in _scalars(tmp_path / "run")["eval/found_path_rate"]] == [400, 800, 1_200]


def test_the_periodic_evaluation_is_evaluate_batched_on_the_fixed_trials(tmp_path):
    result = train(D1, tmp_path / "run")
    scalars = _scalars(tmp_path / "run")
    report = evaluate_batched(D1.env_id, QPolicy(result.q_network, result.normaliser),
                              trials=D1.eval_trials, repeats=1, seed=EVAL_SEED, env_kwargs=D1.env_kwargs)  # fmt: skip
    (step, found), = scalars["eval/found_path_rate"]  # fmt: skip
    assert step == D1.total_steps
    assert found == pytest.approx(report.found_path_rate, abs=1e-7)
    assert scalars["eval/mean_return"][0][1] == pytest.approx(report.mean_return, rel=1e-6)


# --- metrics.csv: append-only, exact on resume ---------------------------------------------
class _Killed(Exception):
    pass


def test_metrics_csv_only_grows_during_a_run(tmp_path):
    seen: list[bytes] = []
    path = tmp_path / "run" / "metrics.csv"
    train(TINY, tmp_path / "run", on_sync=lambda step: seen.append(path.read_bytes()))
    seen.append(path.read_bytes())
    assert len(seen) == 3 and len(seen[0]) > len(runs._csv_text([], header=True))
    assert all(b.startswith(a) and len(b) > len(a) for a, b in itertools.pairwise(seen))


def test_resume_cuts_rows_written_past_the_sync_point(tmp_path):
    """A run killed after its sync point may have appended more rows (and a torn one):
    the resumed metrics.csv is still byte-identical to the uninterrupted run's."""
    train(TINY, tmp_path / "whole")

    def kill(step: int) -> None:
        if step >= 800:
            raise _Killed

    with pytest.raises(_Killed):
        train(TINY, tmp_path / "killed", on_sync=kill)
    with open(tmp_path / "killed" / "metrics.csv", "a") as f:
        f.write("99,1000,1.0,5,0.1,0.2,0,0\n100,10")  # rows past the sync point, torn
    train(TINY, tmp_path / "killed", resume=True)
    whole, resumed = (tmp_path / d / "metrics.csv" for d in ("whole", "killed"))
    assert resumed.read_bytes() == whole.read_bytes()
    assert len(list((tmp_path / "killed").glob("events.out.tfevents.*"))) == 2


def test_resume_metrics_csv_keeps_appends_and_replaces(tmp_path):
    rows = [dict(zip(runs.METRIC_FIELDS, (i, 10 * i, 1.5, 3, 0.5, 0.25, 1, 0), strict=True))
            for i in range(1, 5)]  # fmt: skip
    full = runs._csv_text(rows, header=True).encode()
    path = tmp_path / "metrics.csv"
    runs.write_metrics_csv(path, rows[:2])
    runs.resume_metrics_csv(path, rows)  # rows the file lacks are appended
    assert path.read_bytes() == full
    runs.append_metrics_csv(path, rows[:1])
    runs.resume_metrics_csv(path, rows)  # a row past them is cut
    assert path.read_bytes() == full
    path.write_text("something else\n")
    runs.resume_metrics_csv(path, rows)  # not ours: replaced
    assert path.read_bytes() == full
    assert read_metrics_csv(path)[3]["step"] == 40.0

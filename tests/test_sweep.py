"""Grids on Ray: the same bytes as the serial path, a killed worker resumed exactly, a Tune
search whose best configuration trains from its preset file, bad grids refused up front.

One local Ray with 2 CPUs serves the module (``xdist_group``: one worker runs it all, so
the ~10-20 s start-up is paid once). Cells are tiny D1/D2 trainings (1200 env steps, a
sync point every 300).
"""

from __future__ import annotations

import json
import os
import signal
import threading
import time
from pathlib import Path

import pytest

ray = pytest.importorskip("ray")

from learning.dqn.preset_file import load_preset_file  # noqa: E402
from learning.experiments import runs  # noqa: E402
from learning.experiments.sweep import (  # noqa: E402
    SweepError,
    grid_cells,
    init_ray,
    load_grid,
    run_on_ray,
    run_serial,
)
from learning.experiments.tune import Search, run_search, write_best  # noqa: E402
from mjpath.cli import main as mjpath  # noqa: E402

pytestmark = pytest.mark.xdist_group("ray")

TINY = {"total_steps": 1200, "total_episodes": None, "learning_starts": 100, "checkpoint_interval": 300,
        "buffer_size": 2000, "batch_size": 32, "hidden": [32, 32], "torch_threads": 1}  # fmt: skip
GRID = {"presets": ["best-d1", "best-d2"], "seeds": [0, 1], "variants": [TINY], "trials": 5}
#: row fields that depend on the machine or the attempt, not on the training
CLOCK = {
    "train_wall_time_s",
    "load_average",
    "run_dir",
    "seconds",
    "attempts",
    "worker_pid",
    "resumed",
}


@pytest.fixture(scope="module")
def local_ray():
    if ray.is_initialized():
        ray.shutdown()
    init_ray(None, num_cpus=2)
    yield ray
    ray.shutdown()


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    """The grid run in this process, one cell after another: the reference."""
    root = tmp_path_factory.mktemp("serial")
    cells = grid_cells(GRID, root)
    return cells, run_serial(cells)


def _same(row: dict) -> str:
    """The row without clock fields, as JSON text (NaN == NaN there)."""
    return json.dumps({k: v for k, v in row.items() if k not in CLOCK}, sort_keys=True)


def _files(run_dir: Path) -> tuple[bytes, bytes]:
    return (run_dir / "metrics.csv").read_bytes(), (run_dir / runs.CHECKPOINT_NAME).read_bytes()


def test_a_grid_on_ray_returns_what_the_serial_run_measured(local_ray, serial, tmp_path):
    cells, reference = serial
    on_ray = grid_cells(GRID, tmp_path)
    seen: list[int] = []
    rows = run_on_ray(on_ray, max_retries=0, on_row=lambda i, row: seen.append(i))
    assert sorted(seen) == [0, 1, 2, 3]  # progress over every finished task
    assert [_same(r) for r in rows] == [_same(r) for r in reference]
    for a, b in zip(cells, on_ray, strict=True):
        assert _files(a.run_dir) == _files(b.run_dir), a.label
    assert {r["worker_pid"] for r in rows} != {os.getpid()}  # they ran in Ray workers
    # the comparison can fail: another seed gives other bytes
    assert _files(cells[0].run_dir) != _files(cells[1].run_dir)
    assert _same(reference[0]) != _same(reference[1])


def test_a_killed_worker_is_retried_and_resumes_to_the_same_bytes(local_ray, serial, tmp_path):
    cells, reference = serial
    cell = grid_cells({**GRID, "presets": ["best-d1"], "seeds": [0]}, tmp_path)[0]
    out: dict = {}
    thread = threading.Thread(target=lambda: out.update(rows=run_on_ray([cell], max_retries=2)))
    thread.start()
    attempts, resume = cell.run_dir / "attempts.json", cell.run_dir / runs.RESUME_NAME
    deadline = time.monotonic() + 120
    while not (attempts.is_file() and resume.is_file()) and time.monotonic() < deadline:
        time.sleep(0.02)  # past the first sync point
    assert resume.is_file(), "the cell never reached a sync point"
    killed = json.loads(attempts.read_text())["pids"][0]  # the pid the task reported
    os.kill(killed, signal.SIGKILL)
    steps_at_kill = runs.load_policy_checkpoint(cell.run_dir / runs.CHECKPOINT_NAME)[2]["steps"]
    thread.join(timeout=180)
    row = out["rows"][0]
    assert row["attempts"] == 2 and row["resumed"] and row["worker_pid"] != killed
    assert json.loads(attempts.read_text())["pids"] == [killed, row["worker_pid"]]
    assert 0 < steps_at_kill < row["train_steps"]  # killed mid-training, after a sync point
    assert _files(cell.run_dir) == _files(cells[0].run_dir)  # == the uninterrupted run
    assert _same(row) == _same(reference[0])


def test_a_tune_search_writes_a_preset_file_that_train_reproduces(local_ray, tmp_path):
    space = {"learning_rate": ("loguniform", [1e-4, 3e-3]), "gamma": ("uniform", [0.5, 0.95])}
    fixed = tuple(
        f"{k}={json.dumps(v)}"
        for k, v in TINY.items()
        if k not in ("total_steps", "checkpoint_interval")
    )
    search = Search("best-d1", space, samples=4, out=tmp_path / "tune", steps=600, eval_every=200,
                    eval_trials=3, overrides=fixed)  # fmt: skip
    summary = run_search(search)
    assert len(summary["trials"]) == 4 and all(t["error"] is None for t in summary["trials"])
    assert len({t["params"]["learning_rate"] for t in summary["trials"]}) == 4  # drawn per trial
    best = tmp_path / "best.json"
    write_best(search, summary, best)
    preset = load_preset_file(best)
    assert preset.config.learning_rate == summary["best"]["params"]["learning_rate"]
    run = tmp_path / "train"
    argv = [
        "train",
        "--preset-file",
        str(best),
        "--out",
        str(run),
        "--eval-trials",
        "0",
        "--no-progress",
    ]
    assert mjpath(argv) == 0
    # the preset file is the whole trial: training from it gives the trial's final checkpoint
    trial = Path(summary["best"]["checkpoint"])
    assert (run / runs.CHECKPOINT_NAME).read_bytes() == (trial / runs.CHECKPOINT_NAME).read_bytes()
    assert tune_restorable(tmp_path / "tune" / "tune")


@pytest.mark.parametrize("early_stopping", [True, False], ids=["asha", "fifo"])
def test_asha_stops_the_trial_with_the_lower_found_rate_at_its_first_rung(local_ray, tmp_path,
                                                                          early_stopping):  # fmt: skip
    """The search's scheduler, on two trials that report fixed found rates every 300 env
    steps, one after the other: ASHA ends the weaker at its first rung (600 steps); without
    it (the sibling) both run their 1200 steps, so the check sees a scheduler that stops nothing."""
    from ray import tune

    from learning.experiments.tune import METRIC, asha_scheduler

    def trainable(config):
        for step in range(300, 1201, 300):
            tune.report({METRIC: config["found"], "env_steps": step})

    tuner = tune.Tuner(
        trainable,
        param_space={"found": tune.grid_search([1.0, 0.0])},
        tune_config=tune.TuneConfig(metric=METRIC, mode="max", max_concurrent_trials=1,
                                    scheduler=asha_scheduler(1200, 600) if early_stopping else None),
        run_config=tune.RunConfig(storage_path=str(tmp_path), name="asha", verbose=0),
    )  # fmt: skip
    steps = {r.config["found"]: r.metrics["env_steps"] for r in tuner.fit()}
    assert steps == ({1.0: 1200, 0.0: 600} if early_stopping else {1.0: 1200, 0.0: 1200})


def tune_restorable(path: Path) -> bool:
    from ray import tune

    return tune.Tuner.can_restore(str(path))


def test_reproduce_on_ray_writes_the_serial_reproduce_json_and_table(local_ray, tmp_path):
    from mjpath.commands import reproduce

    args = ["--quick", "--only", "D1", "--presets", "best-d1", "--seeds", "11", "--trials", "5"]
    out = {}
    for name, extra in (("serial", []), ("ray", ["--ray"])):
        assert reproduce.main([*args, *extra, "--runs", str(tmp_path / name)]) == 0
        out[name] = json.loads((tmp_path / name / "reproduce.json").read_text())
        table = (tmp_path / name / "RESULTS.md").read_text()
        out[name + "_rows"] = [x for x in table.splitlines() if x.startswith("| D1 |")]
    rows = {k: out[k]["results"]["D1"]["best-d1"] for k in ("serial", "ray")}
    assert [_same(r) for r in rows["ray"]] == [_same(r) for r in rows["serial"]]
    assert out["ray"]["results"]["D1"]["_figures"] == out["serial"]["results"]["D1"]["_figures"]
    # the table's measured columns agree; only the wall time and load columns may differ
    strip = lambda row: row.split(" | ")[:9]  # noqa: E731
    assert [strip(r) for r in out["ray_rows"]] == [strip(r) for r in out["serial_rows"]]
    assert rows["ray"][0]["worker_pid"] != os.getpid()


@pytest.mark.parametrize(
    ("grid", "word"),
    [
        ({"presets": ["best-zz"]}, "best-zz"),
        ({"presets": ["best-d1"], "variants": [{"learning_rat": 1e-3}]}, "learning_rat"),
        ({"presets": ["best-d1"], "variants": [{"gamma": 2.0}]}, "gamma"),
        ({"presets": ["best-d1"], "variants": [{"env_id": "mjpath/Nope-v0"}]}, "Nope"),
        ({"presets": ["best-d1"], "seed": [0]}, "seed"),
        ({"experiments": ["D9"]}, "D9"),
        ({"presets": ["best-d1"], "seeds": [0.5]}, "seeds"),
    ],
    ids=["preset", "field", "value", "env", "grid-key", "experiment", "seeds"],
)
def test_a_bad_grid_fails_in_one_line_before_ray_starts(grid, word, tmp_path, monkeypatch):
    import learning.experiments.sweep

    def no_ray(*_a, **_k):
        raise AssertionError("Ray was started for a bad grid")

    monkeypatch.setattr(learning.experiments.sweep, "init_ray", no_ray)
    path = tmp_path / "grid.json"
    path.write_text(json.dumps(grid))
    with pytest.raises(SweepError, match=word) as info:
        load_grid(path, tmp_path / "runs")
    assert str(path) in str(info.value) and "\n" not in str(info.value)
    assert not (tmp_path / "runs").exists()


@pytest.mark.slow
def test_a_killed_tune_trial_restarts_from_its_checkpoint_to_the_same_bytes(local_ray, tmp_path):
    """FailureConfig: the trial's actor is killed mid-run (the pid it reports); Tune restarts
    it from its last checkpoint and it ends where an uninterrupted run ends, byte for byte."""
    from learning.dqn.train import train
    from learning.experiments.tune import trial_config

    fixed = tuple(
        f"{k}={json.dumps(v)}"
        for k, v in TINY.items()
        if k not in ("total_steps", "checkpoint_interval")
    )
    search = Search("best-d1", {"learning_rate": ("loguniform", [1e-4, 3e-3])}, samples=2,
                    out=tmp_path / "tune", steps=2400, eval_every=300, eval_trials=3, overrides=fixed)  # fmt: skip
    out: dict = {}
    thread = threading.Thread(target=lambda: out.update(summary=run_search(search)))
    thread.start()
    killed, deadline = None, time.monotonic() + 300
    while killed is None and time.monotonic() < deadline:
        for path in (tmp_path / "tune" / "tune").glob("*/result.json"):
            reports = [json.loads(x) for x in path.read_text().splitlines() if x.strip()]
            if reports and 0 < reports[-1]["env_steps"] < 1200:
                killed = reports[-1]["pid"]
                os.kill(killed, signal.SIGKILL)
                break
        time.sleep(0.05)
    thread.join(timeout=300)
    assert killed is not None, "no trial reported in time"
    summary = out["summary"]
    assert all(t["final"] and t["error"] is None for t in summary["trials"])
    resumed = 0
    for path in (tmp_path / "tune" / "tune").glob("*/result.json"):
        reports = [json.loads(x) for x in path.read_text().splitlines() if x.strip()]
        resumed += any(r["resumed"] for r in reports)
    assert resumed == 1  # the killed trial, and only it, came back from a checkpoint
    for trial in summary["trials"]:
        train(trial_config(search.base_config(), trial["params"]), tmp_path / "ref")
        assert _files(tmp_path / "ref") == _files(Path(trial["checkpoint"]))


@pytest.mark.slow
def test_an_interrupted_search_says_so_and_resumes_with_tuner_restore(tmp_path):
    """Ctrl-C (SIGINT) after the first reports: exit 130, no best.json; ``--resume``
    (``Tuner.restore``) finishes every trial from where it stopped."""
    import subprocess
    import sys

    space = tmp_path / "space.json"
    space.write_text('{"learning_rate": {"loguniform": [1e-4, 3e-3]}}')
    fixed = [x for k, v in TINY.items() if k not in ("total_steps", "checkpoint_interval")
             for x in ("--set", f"{k}={json.dumps(v)}")]  # fmt: skip
    argv = [sys.executable, "-m", "mjpath", "tune", "--preset", "best-d1", "--space", str(space),
            "--samples", "3", "--steps", "2400", "--eval-every", "300", "--eval-trials", "3",
            "--out", str(tmp_path / "tune"), "--ray", *fixed]  # fmt: skip
    first = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and not any(
        p.stat().st_size for p in (tmp_path / "tune" / "tune").glob("*/result.json")
    ):
        time.sleep(0.1)
    first.send_signal(signal.SIGINT)
    _, err = first.communicate(timeout=120)
    assert first.returncode == 130 and "resume with --resume" in err
    assert not (tmp_path / "tune" / "best.json").exists()
    second = subprocess.run([*argv, "--resume"], capture_output=True, text=True, timeout=600)
    assert second.returncode == 0, second.stderr[-2000:]
    summary = json.loads((tmp_path / "tune" / "tune" / "search.json").read_text())
    assert len(summary["trials"]) == 3 and all(t["final"] for t in summary["trials"])
    assert load_preset_file(tmp_path / "tune" / "best.json").config.total_steps == 2400


def test_the_driver_of_a_ray_sweep_checks_a_grid_without_loading_torch(tmp_path):
    """Only the workers train: the driver's command and grid check leave torch unloaded (it
    cost ~2 s of every --ray sweep's start-up, before any task could run)."""
    import subprocess
    import sys

    path = tmp_path / "grid.json"
    path.write_text(json.dumps(GRID))
    probe = (
        "import sys\nfrom pathlib import Path\nimport mjpath.commands.sweep\n"
        "from learning.experiments.sweep import load_grid\n"
        f"cells = load_grid(Path({str(path)!r}), Path({str(tmp_path / 'runs')!r}))\n"
        "print(len(cells), 'torch' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-1000:]
    assert out.stdout.split() == ["4", "False"]
    # the probe can see torch: importing the trainer in the same way does load it
    probe = probe.replace("import mjpath.commands.sweep", "import learning.experiments.cell")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120)
    assert out.stdout.split() == ["4", "True"]

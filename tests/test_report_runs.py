"""``mjpath report RUN_DIR`` on every folder the project writes, each from a tiny real run:
a DQN run, a DAgger run, a sweep, a reproduce folder and a tune search. Each page has that
run's table (its eval.json figures, one row per cell; a search's trials) and its curves
(metrics.csv, inline SVG), and every link resolves."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from learning.experiments.report import check_report
from mjpath.cli import main as mjpath

TINY = {"total_steps": 1200, "total_episodes": None, "learning_starts": 100, "checkpoint_interval": 600,
        "buffer_size": 2000, "batch_size": 32, "hidden": [16, 16], "torch_threads": 1, "num_envs": 4}  # fmt: skip


def _page(run: Path, capsys) -> str:
    assert mjpath(["report", str(run)]) == 0, capsys.readouterr().err
    page = run / "index.html"
    assert capsys.readouterr().out.strip() == str(page)
    assert check_report(page) == []
    return page.read_text()


def _rows(text: str, table: str) -> list[list[str]]:
    """The cells of each body row of ``<table id=table>``."""
    body = re.search(rf'<table id="{table}">(.*?)</table>', text, re.S).group(1)
    return [re.findall(r"<td>(.*?)</td>", tr) for tr in body.split("</tr>")[1:] if "<td>" in tr]


def _pct(x: float) -> str:
    return f"{100 * x:.1f}"


def test_a_dqn_run_shows_its_evaluation_and_training_curves(tmp_path, capsys):
    run = tmp_path / "dqn"
    argv = ["train", "--env", "CartPole-v1", "--preset", "thesis-a", "--steps", "600", "--no-progress",
            "--set", "learning_starts=100", "--set", "hidden=[16,16]", "--eval-trials", "4",
            "--out", str(run)]  # fmt: skip
    assert mjpath(argv) == 0
    capsys.readouterr()
    text = _page(run, capsys)
    report = json.loads((run / "eval.json").read_text())
    (row,) = _rows(text, "evaluations")
    assert row[:4] == ["dqn", report["policy"], "CartPole-v1", "4"]
    assert _pct(report["found_path_rate"]) in row and str(report["train_steps"]) in row
    assert "Training curves (metrics.csv)" in text
    assert text.count('<svg class="curve"') >= 2  # return and success (loss once learning)
    assert 'src="reward.png"' in text


def test_a_dagger_run_shows_the_learners_own_eval_json(tmp_path, capsys):
    run = tmp_path / "dagger"
    argv = ["train", "--algo", "dagger", "--env", "mjpath/GridNav-v0", "--train-maps", "30",
            "--eval-maps", "10", "--epochs", "2", "--dagger-iters", "1", "--eval-trials", "10",
            "--eval-repeats", "1", "--no-progress", "--out", str(run)]  # fmt: skip
    assert mjpath(argv) == 0
    capsys.readouterr()
    text = _page(run, capsys)  # was "nothing to report"
    report = json.loads((run / "eval.json").read_text())
    (row,) = _rows(text, "evaluations")
    assert row[:5] == [
        "dagger",
        "dagger",
        "mjpath/GridNav-v0",
        "10",
        _pct(report["found_path_rate"]),
    ]
    held = report["heldout"]["rollout"]["success_rate"]
    assert "held-out success %" in text and _pct(held) in row


def test_a_sweep_folder_shows_one_row_per_cell_and_each_cells_curves(tmp_path, capsys):
    grid = tmp_path / "grid.json"
    grid.write_text(json.dumps({"presets": ["best-d1"], "seeds": [0, 1], "variants": [TINY],
                                "trials": 3}))  # fmt: skip
    runs = tmp_path / "sweep"
    assert mjpath(["sweep", "--grid", str(grid), "--runs", str(runs)]) == 0
    capsys.readouterr()
    text = _page(runs, capsys)
    rows = _rows(text, "evaluations")
    cells = sorted(p.parent.name for p in runs.glob("*/eval.json"))
    assert len(cells) == 2 and [r[0] for r in rows] == cells
    for r in rows:
        report = json.loads((runs / r[0] / "eval.json").read_text())
        assert r[3] == "3" and r[4] == _pct(report["found_path_rate"])
    assert all(f"{c}: return" in text for c in cells)  # each cell's curve
    assert 'href="sweep.json"' in text and 'href="SUMMARY.md"' in text


def test_a_reproduce_folder_shows_its_cells_and_figures(tmp_path, capsys):
    runs = tmp_path / "reproduce"
    argv = ["reproduce", "--quick", "--only", "A", "--presets", "best-a", "--trials", "3",
            "--runs", str(runs)]  # fmt: skip
    assert mjpath(argv) == 0
    capsys.readouterr()
    text = _page(runs, capsys)
    rows = _rows(text, "evaluations")
    assert [r[0] for r in rows] == ["A__best-a__0"] and rows[0][3] == "3"
    assert 'src="figures/A__best-a__reward.png"' in text and 'href="RESULTS.md"' in text
    assert "A__best-a__0: return" in text


def test_an_unreadable_metrics_csv_is_one_line_and_no_page(tmp_path, capsys):
    run = tmp_path / "run"
    run.mkdir()
    (run / "metrics.csv").write_bytes(b"step,return\n\xff\xfe\n")
    assert mjpath(["report", str(run)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "metrics.csv" in err[0] and not (run / "index.html").exists()


@pytest.mark.xdist_group("ray")  # one worker runs every Ray test, one Ray at a time
def test_a_tune_search_folder_shows_its_trials_and_best_preset(tmp_path, capsys):
    ray = pytest.importorskip("ray")
    space = tmp_path / "space.json"
    space.write_text(json.dumps({"learning_rate": {"loguniform": [1e-4, 3e-3]}}))
    out = tmp_path / "tune"
    fixed = [x for k, v in TINY.items() if k not in ("total_steps", "checkpoint_interval")
             for x in ("--set", f"{k}={json.dumps(v)}")]  # fmt: skip
    argv = ["tune", "--preset", "best-d1", "--space", str(space), "--samples", "2", "--steps", "400",
            "--eval-every", "200", "--eval-trials", "3", "--out", str(out), *fixed]  # fmt: skip
    try:
        assert mjpath(argv) == 0
    finally:
        if ray.is_initialized():
            ray.shutdown()
    capsys.readouterr()
    text = _page(out, capsys)
    summary = json.loads((out / "tune" / "search.json").read_text())
    rows = _rows(text, "search")
    assert len(rows) == len(summary["trials"]) == 2
    assert sorted(r[-1] for r in rows).count("best") == 1
    best = json.loads((out / "best.json").read_text())
    assert "Preset file: best.json" in text and best["name"] in text

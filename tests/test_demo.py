"""`make demo` end to end on a tiny budget: every artifact it promises is written."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys

import pytest

from learning.dqn.presets import get_preset
from learning.experiments.report import check_report
from learning.pqn.presets import get_pqn_preset
from sim.render.gl import gl_available
from tests.conftest import REPO


def test_demo_writes_table_reports_plot_and_videos(tmp_path):
    out = tmp_path / "demo"
    done = subprocess.run(
        [sys.executable, str(REPO / "scripts" / "demo.py"), "--out", str(out), "--steps", "6000",
         "--trials", "6", "--physics-trials", "2"],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    gl, _ = gl_available()
    assert done.returncode == (0 if gl else 1), done.stderr[-2000:]
    if not gl:  # exit 1 for the missing GL, and for nothing else
        errors = [x for x in done.stderr.splitlines() if x.startswith("error:")]
        assert errors and all(x.startswith("error: videos not written:") for x in errors), errors
        assert "Traceback" not in done.stderr, done.stderr[-2000:]
        assert "error: arm video not written:" in done.stdout
    table = json.loads((out / "reliability.json").read_text())
    rows = {r["policy"]: r for r in table["rows"]}
    assert set(rows) == {"pqn", "astar", "rrt_connect"}
    # A* on occupancy: every trial is found or has a refused (clipping) move; trial 2 of
    # these six clips a cylinder, so the row is not the optimum's 100 % by construction
    astar = rows["astar"]
    assert astar["found_path_rate"] + astar["collision_rate"] == 1.0
    assert 0.0 < astar["collision_rate"] and astar["mean_path_ratio"] == 1.0
    assert rows["astar"]["physics_found_path_rate"] == 1.0
    assert (out / "paths.png").stat().st_size > 10_000
    assert (out / "replay_astar.json").exists() and (
        out / "train" / "checkpoint.safetensors"
    ).exists()
    if gl:
        assert (out / "compare.mp4").stat().st_size > 10_000
        assert (out / "astar.mp4").exists()
        assert (out / "point_vs_quadrotor.mp4").stat().st_size > 10_000
    assert "everything is in" in done.stdout
    # the arm part: its table, one execution report per planner, the film
    assert "| lattice " in (out / "arm_table.md").read_text()
    assert json.loads((out / "arm_replay_lattice.json").read_text())["n_contacts"] == 0
    if gl:
        assert (out / "arm_compare.mp4").stat().st_size > 10_000
        assert (out / "arm_frame.png").exists()
    page = out / "index.html"  # the report: every file it links is there
    assert check_report(page) == [] and '<table id="reliability">' in page.read_text()
    assert 'src="train/reward.png"' in page.read_text()
    if gl:
        assert 'src="compare.mp4"' in page.read_text()


def test_render_records_two_policy_episodes_from_a_checkpoint(tmp_path):
    if not gl_available()[0]:
        import pytest

        pytest.skip(f"no OpenGL context: {gl_available()[1]}")
    import dataclasses

    from learning.dqn.presets import get_preset
    from learning.dqn.train import train

    cfg = dataclasses.replace(get_preset("best-d1").config, total_steps=3000, learning_starts=500)
    train(cfg, tmp_path / "run")
    out = tmp_path / "policy.mp4"
    done = subprocess.run(
        [sys.executable, "-m", "mjpath", "render", "--checkpoint",
         str(tmp_path / "run" / "checkpoint.safetensors"), "--episodes", "2", "--out", str(out),
         "--width", "160", "--height", "120", "--speed", "4"],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "2 episodes" in done.stdout and out.stat().st_size > 1000
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint")
    failed = subprocess.run(
        [sys.executable, "-m", "mjpath", "render", "--checkpoint", str(bad),
         "--out", str(tmp_path / "x.mp4")],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert failed.returncode == 1 and "checkpoint" in failed.stderr
    assert not (tmp_path / "x.mp4").exists()


def _demo_script():
    spec = importlib.util.spec_from_file_location("demo", REPO / "scripts" / "demo.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_demo_trains_pqn_d4_on_its_budget_and_any_other_preset_on_its_own():
    """``pqn-d4`` on 409,600 steps (a third of its own budget), unless --steps says; another
    preset, or the DQN's default, on its own budget; an unknown preset is a ValueError."""
    demo = _demo_script()
    preset, cfg = demo.training_config("pqn", None, None, 0)
    assert (preset, cfg.total_steps, cfg.seed) == ("pqn-d4", 409_600, 0)
    assert get_pqn_preset("pqn-d4").total_steps == 1_200_000  # the budget is the demo's own
    assert demo.training_config("pqn", "pqn-d4", 6000, 3)[1].total_steps == 6000
    d3 = demo.training_config("pqn", "pqn-d3", None, 0)[1]
    assert d3.total_steps == get_pqn_preset("pqn-d3").total_steps
    preset, dqn = demo.training_config("dqn", None, None, 1)
    assert (preset, dqn.total_steps) == ("best-d4", get_preset("best-d4").config.total_steps)
    with pytest.raises(ValueError, match="pqn-d9"):
        demo.training_config("pqn", "pqn-d9", None, 0)

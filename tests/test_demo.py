"""`make demo` end to end on a tiny budget: every artifact it promises is written."""

from __future__ import annotations

import json
import subprocess
import sys

from learning.experiments.report import check_report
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

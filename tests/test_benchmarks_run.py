"""Every benchmark runs for real, at a tiny budget, through ``mjpath bench NAME ... --json F``.

``tests/test_bench_command.py`` tests the verb's plumbing with stand-ins; this file runs
each module under ``mjpath/benchmarks/`` itself, with the small options each documents
(the defaults are the published runs and are not touched here), and checks that the JSON
holds the figures that benchmark reports: present, finite numbers. A benchmark added
without an entry in ``TINY`` fails :func:`test_every_benchmark_has_a_tiny_budget`, and
its own run fails too. The numbers are not compared with targets: at these sizes they
are noise.
"""

from __future__ import annotations

import json
import math

import pytest

from mjpath.cli import main as mjpath
from mjpath.commands import bench
from sim.render.gl import gl_available

GL = gl_available()[0]
UAV_PLANNERS = ("astar", "astar26", "rrt_connect", "rrt", "prm")
VECTOR = ("list_steps_per_s", "sync_steps_per_s", "vector_steps_per_s", "vector_over_list",
          "vector_over_sync", "list_reset_share", "vector_reset_share")  # fmt: skip
FPS = ("arm_fps_median", "uav_fps_median", "arm_fps_mean", "uav_fps_mean", "ratio")

#: name -> (tiny options, figures as key paths into its JSON, ":" between keys, figures that need GL)
TINY: dict[str, tuple[list[str], list[str], list[str]]] = {
    "arm": (
        ["--frames", "2"],
        [
            "lattice_build_s",
            "lattice_points",
            "replay_realtime_factor",
            "replay_sim_s",
            "replay_wall_s",
            "path_waypoints",
        ],
        [f"{pair}:{k}" for pair in ("film", "full") for k in FPS],
    ),
    "clutter": (
        ["--steps", "5", "--rounds", "1", "--sizes", "1", "2"],
        [
            f"{v}/n{n}:{k}"
            for v in ("point", "quadrotor")
            for n in (1, 2)
            for k in ("raw_us_per_world_step", "batch_overhead")
        ]
        + ["point/n1:env_overhead", "quadrotor/n1:env_overhead"],
        [],
    ),
    "dqn": (
        [
            "--steps",
            "96",
            "--rounds",
            "1",
            "--best-d4-steps",
            "96",
            "--warm-up-steps",
            "48",
            "--collection-steps",
            "4",
            "--learning-starts",
            "32",
        ],
        [
            "ours_steps_per_s",
            "ours_list_steps_per_s",
            "best_d4:vector_s_per_100k",
            "best_d4:list_s_per_100k",
            "best_d4:speedup",
            "collection:list_steps_per_s",
            "collection:sync_vector_env_steps_per_s",
            "collection:vector_env_steps_per_s",
            "collection:ratio",
            "collection:vector_over_list",
        ],
        [],
    ),
    "envs": (
        ["--steps", "50", "--repeats", "1", "--resets", "3", "--other-steps", "20"],
        [
            "reference_steps_per_s",
            "uav_d4_steps_per_s",
            "ratio",
            "reset_ms_d4_delta_0.5",
            "reset_ms_d4_delta_0.1",
            *(
                f"other_steps_per_s:{env_id}"
                for env_id in (
                    "mjpath/UavGrid-D1-v0",
                    "mjpath/UavGrid-D4T1-v0",
                    "mjpath/UavSensor-v0",
                    "mjpath/CartPole-v0",
                    "mjpath/ArmReach-v0",
                )
            ),
        ],
        [],
    ),
    "evaluate_batched": (
        ["--trials", "4", "--repeats", "1"],
        ["sequential_seconds", "batched_seconds", "speedup", "found_path_rate"],
        [],
    ),
    "planners_grid": (
        ["--map", "arena.map", "--lattice-n", "9", "--cube", "3", "--repeats", "1"],
        [
            "movingai:ours_alt8:median_ms",
            "movingai:ours_alt8:total_s",
            "movingai:ours_alt8:preprocess_s",
            "movingai:ours_plain_astar:median_ms",
            "movingai:scipy_dijkstra_full:median_ms",
            "movingai:networkx_astar:median_ms",
            "lattice3d:conn26:median_ms",
            "lattice3d:conn6:median_ms",
        ],
        [],
    ),
    "planners_uav": (
        ["--scenes", "1"],
        [
            f"delta_{d}:{p}:{k}"
            for d in (0.5, 0.1)
            for p in UAV_PLANNERS
            for k in ("median_ms", "found")
        ],
        [],
    ),
    "quadrotor": (
        ["--seeds", "1", "--repeats", "1"],
        [
            "quadrotor_loop_x_realtime",
            "quadrotor_total_x_realtime",
            "point_loop_x_realtime",
            "point_total_x_realtime",
            "point_over_quadrotor_wall",
            "flights_per_vehicle",
        ],
        [],
    ),
    "render": (
        ["--frames", "4", "--video-frames", "3"],
        ["replay_realtime_factor", "replay_sim_s", "replay_wall_s", "path_waypoints"],
        [
            "render_fast_fps_median",
            "render_fast_fps_mean",
            "render_high_fps_median",
            "video_frames",
            "video_render_fps",
            "encode_x_realtime",
            "video_total_x_realtime",
        ],
    ),
    "sweep": (
        ["--steps", "300", "--learning-starts", "100", "--seeds", "2", "--trials", "2"],
        [
            "sizes:0:serial_s",
            "sizes:0:ray_s",
            "sizes:0:ratio",
            "sizes:0:init_s",
            "sizes:0:first_task_s",
            "sizes:0:worker_import_s",
        ],
        [],
    ),
    "time_to_99": (
        [
            "--learners",
            "pqn",
            "--seeds",
            "0",
            "--steps",
            "8192",
            "--every",
            "4096",
            "--trials",
            "5",
        ],
        ["every:pqn", "trials", "eval_seed", "threshold:found", "threshold:collisions"],
        [],
    ),
    "vector_env": (
        ["--env-steps", "16", "--rounds", "1", "--sizes", "1", "2", "--resets", "8"],
        [f"{w}:{n}:{k}" for w in ("d4-default", "best-d4-env") for n in (1, 2) for k in VECTOR]
        + [
            f"reset_costs:{k}_us"
            for k in ("single new", "single kept", "vector new", "vector kept")
        ],
        [],
    ),
    "world": (
        ["--points", "200", "--repeats", "1"],
        [
            "raw_mujoco_points_per_s",
            "world_collides_points_per_s",
            "collides_over_raw",
            "segment_free_per_s",
            "segments_free_batched_per_s",
            "set_obstacles_ms",
            *(f"occupancy_31cubed_ms:{layout}" for layout in ("d3", "d4", "clutter")),
        ],
        [],
    ),
}
#: Ray's start-up (twice: the ``--ray`` sweep and its overhead probe, each in a fresh
#: process) is what this benchmark measures: ~45 s on 2 cores whatever the grid's size
SLOW = {"sweep"}
#: the figures that are checks, not timings: they hold at any budget
CHECKS = {
    "evaluate_batched": lambda r: r["identical_reports"] is True,
    "planners_grid": lambda r: (
        r["movingai"]["ours_alt8"]["queries"] == 130
        and all(v["mismatches"] == 0 for k, v in r["movingai"].items() if k != "map")
    ),
}


def _figure(result: dict, path: str):
    value = result
    for key in path.split(":"):
        if isinstance(value, list):  # a list's entries are named by their index
            assert int(key) < len(value), f"{path}: no entry {key} in {value!r:.200}"
            value = value[int(key)]
            continue
        assert isinstance(value, dict) and key in value, f"{path}: no {key!r} in {value!r:.200}"
        value = value[key]
    return value


def _numbers(value) -> list[float]:
    if isinstance(value, bool):
        return []
    if isinstance(value, int | float):
        return [value]
    if isinstance(value, dict):
        return [x for v in value.values() for x in _numbers(v)]
    if isinstance(value, list):
        return [x for v in value for x in _numbers(v)]
    return []


def _case(name: str):
    marks = [pytest.mark.slow, pytest.mark.xdist_group("ray")] if name in SLOW else []
    return pytest.param(name, marks=marks, id=name)


def test_every_benchmark_has_a_tiny_budget():
    assert sorted(TINY) == bench.available(), "give a new benchmark its tiny options in TINY"


@pytest.fixture
def torch_threads():
    """The DQN benchmark sets torch's thread count; later tests in this worker get theirs back."""
    torch = pytest.importorskip("torch")
    before = torch.get_num_threads()
    yield
    torch.set_num_threads(before)


@pytest.mark.parametrize("name", [_case(name) for name in bench.available()])
def test_benchmark_runs_at_a_tiny_budget_and_writes_its_figures(name, tmp_path, torch_threads):
    if name not in TINY:
        pytest.fail(f"{name} has no tiny-budget entry in TINY")
    if name == "planners_grid":
        pytest.importorskip("networkx")
    options, figures, gl_figures = TINY[name]
    out = tmp_path / "bench.json"
    assert mjpath(["bench", name, *options, "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    assert set(result) == {"machine", name}
    numbers = _numbers(result[name])
    assert numbers and all(math.isfinite(x) for x in numbers)
    for path in figures + (gl_figures if GL else []):
        value = _figure(result[name], path)
        assert isinstance(value, int | float) and not isinstance(value, bool), (path, value)
        assert math.isfinite(value) and value >= 0, (path, value)
    assert CHECKS.get(name, lambda _r: True)(result[name])

"""``mjpath bench``: --json holds each benchmark's numbers; options reach the one benchmark."""

from __future__ import annotations

import json
import os
import types

import pytest

from mjpath.commands import bench
from mjpath.machine import git_commit, machine_facts


@pytest.fixture
def fake_benchmarks(monkeypatch):
    """Two stand-in benchmark modules: one with options of its own, one without."""
    modules = {
        "mjpath.benchmarks.tuned": types.SimpleNamespace(main=lambda argv=None: {"argv": argv}),
        "mjpath.benchmarks.plain": types.SimpleNamespace(main=lambda: {"steps_per_s": 123.0}),
    }
    monkeypatch.setattr(bench, "available", lambda: ["plain", "tuned"])
    monkeypatch.setattr(bench.importlib, "import_module", modules.__getitem__)


def test_json_holds_the_numbers_each_benchmark_returned(fake_benchmarks, tmp_path):
    out = tmp_path / "bench.json"
    assert bench.main(["all", "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    assert result.pop("machine")["cores"] == os.cpu_count()
    assert result == {"plain": {"steps_per_s": 123.0}, "tuned": {"argv": []}}


def test_options_after_the_name_reach_that_benchmark(fake_benchmarks, tmp_path):
    out = tmp_path / "bench.json"
    assert bench.main(["tuned", "--steps", "60000", "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    assert result.pop("machine") and result == {"tuned": {"argv": ["--steps", "60000"]}}


def test_json_carries_the_machine_its_versions_and_the_commit(fake_benchmarks, tmp_path):
    out = tmp_path / "bench.json"
    assert bench.main(["plain", "--json", str(out)]) == 0
    machine = json.loads(out.read_text())["machine"]
    assert {"cpu_model", "cores", "cores_usable", "simd", "ram_gib"} <= set(machine)
    assert machine["load_average_1min"] >= 0 and machine["load_average_1min_end"] >= 0
    assert machine["versions"] == machine_facts()["versions"]
    assert machine["versions"]["mujoco"] and machine["versions"]["python"]
    assert machine["git_commit"] == git_commit()


def test_no_benchmark_takes_the_machine_record_s_name():
    assert "machine" not in bench.available()


def test_an_option_a_benchmark_does_not_take_is_one_line_and_no_file(
    fake_benchmarks, tmp_path, capsys
):
    out = tmp_path / "bench.json"
    with pytest.raises(SystemExit) as exit_info:
        bench.main(["plain", "--steps", "5", "--json", str(out)])
    assert exit_info.value.code != 0 and not out.exists()
    err = capsys.readouterr().err.strip()
    assert "plain takes no options" in err and "\n" not in err


def test_planners_grid_without_its_map_says_so_in_one_line_and_still_writes_json(
    monkeypatch, tmp_path, capsys
):
    monkeypatch.setenv("MJPATH_DATA", str(tmp_path / "empty"))
    out = tmp_path / "bench.json"
    small = ["--lattice-n", "9", "--cube", "3", "--repeats", "1"]
    assert bench.main(["planners_grid", *small, "--json", str(out)]) == 0
    lines = capsys.readouterr().out.splitlines()
    skipped = [line for line in lines if "skipped" in line]
    assert len(skipped) == 1 and "AcrosstheCape.map" in skipped[0] and "MJPATH_DATA" in skipped[0]
    result = json.loads(out.read_text())["planners_grid"]
    assert set(result["movingai"]) == {"map", "skipped"}
    assert result["lattice3d"]["conn26"]["median_ms"] > 0
    assert lines[-1].startswith("targets: 3-D queries")  # no MovingAI target claimed


def test_planners_grid_finds_its_map_in_the_checkout(monkeypatch):
    from mjpath.benchmarks import planners_grid

    monkeypatch.delenv("MJPATH_DATA", raising=False)
    grid, scen = planners_grid.movingai_files()
    assert grid.parent.parts[-3:] == ("tests", "data", "movingai") and scen.is_file()

"""``mjpath bench``: --json holds each benchmark's numbers; options reach the one benchmark."""

from __future__ import annotations

import json
import types

import pytest

from mjpath.commands import bench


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
    assert json.loads(out.read_text()) == {"plain": {"steps_per_s": 123.0}, "tuned": {"argv": []}}


def test_options_after_the_name_reach_that_benchmark(fake_benchmarks, tmp_path):
    out = tmp_path / "bench.json"
    assert bench.main(["tuned", "--steps", "60000", "--json", str(out)]) == 0
    assert json.loads(out.read_text()) == {"tuned": {"argv": ["--steps", "60000"]}}


def test_an_option_a_benchmark_does_not_take_is_one_line_and_no_file(
    fake_benchmarks, tmp_path, capsys
):
    out = tmp_path / "bench.json"
    with pytest.raises(SystemExit) as exit_info:
        bench.main(["plain", "--steps", "5", "--json", str(out)])
    assert exit_info.value.code != 0 and not out.exists()
    err = capsys.readouterr().err.strip()
    assert "plain takes no options" in err and "\n" not in err

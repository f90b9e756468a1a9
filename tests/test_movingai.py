"""MovingAI .map/.scen reading, benchmark agreement, and the mjpath movingai CLI."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from planners.movingai import (
    MovingAIFormatError,
    parse_map,
    read_map,
    read_scenario,
    solve_scenario,
    summarize,
)
from tests import conftest

SMALL = [
    ("random-32-32-10.map", "random-32-32-10-random-1.scen"),
    ("random-32-32-20.map", "random-32-32-20-random-1.scen"),
    ("arena.map", "arena.map.scen"),
    ("rmtst01.map", "rmtst01.map.scen"),
]


def data_file(name: str) -> Path:
    """``tests/data/movingai/<name>``; fails (never skips) when it is missing."""
    return conftest.data_file(f"movingai/{name}")


def cli_main():
    """``main`` of ``mjpath movingai``."""
    from mjpath.commands.movingai import main

    return main


@pytest.mark.parametrize("landmarks", [0, 8])
@pytest.mark.parametrize(("map_name", "scen_name"), SMALL)
def test_small_maps_match_optimal_lengths(map_name, scen_name, landmarks):
    grid = read_map(data_file(map_name))
    queries = read_scenario(data_file(scen_name))
    results = solve_scenario(grid, queries, landmarks=landmarks)
    bad = [r for r in results if not r.matches]
    assert not bad, bad[:3]
    assert len(results) == len(queries) > 100


def test_across_the_cape_sample_matches():
    grid = read_map(data_file("AcrosstheCape.map"))
    queries = read_scenario(data_file("AcrosstheCape.map.scen"))
    assert grid.occupancy.shape == (768, 768) and len(queries) == 2940
    sample = queries[:: len(queries) // 200]
    results = solve_scenario(grid, sample)
    assert summarize(results)["mismatches"] == 0
    assert len(results) >= 200


def test_rmtst01_unreachable_queries_are_recognised():
    grid = read_map(data_file("rmtst01.map"))
    queries = read_scenario(data_file("rmtst01.map.scen"))
    unreachable = [q for q in queries if not q.expected_reachable]
    assert unreachable, "the GPPC file marks some queries unreachable with length 0"
    results = solve_scenario(grid, unreachable)
    assert all(r.matches and not r.success for r in results)


def test_T_and_water_are_blocked_and_random_32_32_20_has_a_T():
    grid = parse_map("type octile\nheight 2\nwidth 4\nmap\n.GST\n@OW.\n", "tiny.map")
    np.testing.assert_array_equal(grid.occupancy, [[0, 0, 0, 1], [1, 1, 1, 0]])
    text = data_file("random-32-32-20.map").read_text()
    assert "T" in text.split("map\n", 1)[1]
    grid = read_map(data_file("random-32-32-20.map"))
    rows = text.split("map\n", 1)[1].splitlines()
    r = next(i for i, row in enumerate(rows) if "T" in row)
    assert grid.occupancy[r, rows[r].index("T")]


def write_case(tmp_path: Path, length: str = "0") -> tuple[Path, Path]:
    m = tmp_path / "wall.map"
    m.write_text("type octile\nheight 3\nwidth 5\nmap\n..@..\n..@..\n..@..\n")
    s = tmp_path / "wall.map.scen"
    s.write_text(
        "version 1\n"
        "0\twall.map\t5\t3\t0\t0\t4\t2\t" + length + "\n"
        "0\twall.map\t5\t3\t0\t0\t1\t1\t1.41421356\n"
    )
    return m, s


def test_unreachable_query_with_zero_length_matches(tmp_path):
    m, s = write_case(tmp_path)
    results = solve_scenario(read_map(m), read_scenario(s))
    assert [r.success for r in results] == [False, True]
    assert all(r.matches for r in results)
    m, s = write_case(tmp_path, length="5.0")  # claims a path through the wall
    assert not solve_scenario(read_map(m), read_scenario(s))[0].matches


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("type octile\nheight 2\nwidth 2\nmap\n..\n", "expected 2 rows"),
        ("type octile\nheight 2\nwidth 2\nmap\n..\n...\n", "has 3 cells"),
        ("type octile\nheight 1\nwidth 2\nmap\n.x\n", "unknown terrain"),
        ("type octile\nwidth 2\nmap\n..\n", "height"),
    ],
)
def test_malformed_maps_raise(text, match):
    with pytest.raises(MovingAIFormatError, match=match):
        parse_map(text, "bad.map")


def test_query_on_blocked_cell_is_a_format_error(tmp_path):
    m, s = write_case(tmp_path)
    s.write_text("version 1\n0\twall.map\t5\t3\t2\t0\t4\t2\t3\n")
    with pytest.raises(MovingAIFormatError, match="blocked"):
        solve_scenario(read_map(m), read_scenario(s))


def test_cli_good_file_writes_json(tmp_path, capsys):
    out = tmp_path / "out" / "summary.json"
    rc = cli_main()(
        [
            "--map",
            str(data_file(SMALL[0][0])),
            "--scen",
            str(data_file(SMALL[0][1])),
            "--json",
            str(out),
        ]
    )
    assert rc == 0
    summary = json.loads(out.read_text())
    for key in ("queries", "mismatches", "median_ms", "p99_ms", "total_s"):
        assert key in summary
    assert summary["queries"] == 461 and summary["mismatches"] == 0
    assert "0 mismatches" in capsys.readouterr().out
    assert [p.name for p in out.parent.iterdir()] == ["summary.json"]  # no temp files left


def test_cli_corrupted_lengths_exit_nonzero(tmp_path, capsys):
    scen = data_file(SMALL[0][1]).read_text().splitlines()
    fields = scen[1].split("\t")
    fields[8] = str(float(fields[8]) + 1.0)
    scen[1] = "\t".join(fields)
    bad = tmp_path / "corrupt.scen"
    bad.write_text("\n".join(scen) + "\n")
    out = tmp_path / "s.json"
    rc = cli_main()(["--map", str(data_file(SMALL[0][0])), "--scen", str(bad), "--json", str(out)])
    assert rc == 1
    assert "MISMATCH line 2" in capsys.readouterr().out
    assert json.loads(out.read_text())["mismatches"] == 1


def test_cli_corrupted_map_exits_2_without_json(tmp_path, capsys):
    rows = data_file(SMALL[0][0]).read_text().splitlines()
    bad = tmp_path / "corrupt.map"
    bad.write_text("\n".join(rows[:-3]) + "\n")  # truncated: rows missing
    out = tmp_path / "s.json"
    rc = cli_main()(["--map", str(bad), "--scen", str(data_file(SMALL[0][1])), "--json", str(out)])
    assert rc == 2
    err = capsys.readouterr().err
    assert "expected 32 rows" in err and "Traceback" not in err
    assert not out.exists() and list(tmp_path.iterdir()) == [bad]


def test_cli_missing_file_is_one_clear_message_exit_2(tmp_path):
    out = tmp_path / "s.json"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "mjpath",
            "movingai",
            "--map",
            str(tmp_path / "nope.map"),
            "--scen",
            "x.scen",
            "--json",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert "No such file" in proc.stderr and "nope.map" in proc.stderr
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert not out.exists()

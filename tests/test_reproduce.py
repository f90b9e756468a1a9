"""The experiment registry's targets, the DQN table, and reproduce's promise to leave
the committed results alone unless asked."""

from __future__ import annotations

import hashlib
import json
import math
import os

from learning.experiments.registry import EXPERIMENTS, get_experiment, target_met
from learning.experiments.results_table import (
    SECTION,
    merge_section,
    publish_section,
    render_section,
)
from mjpath.commands import reproduce
from mjpath.machine import git_commit
from tests.conftest import REPO


def _row(found, collided, ratio=1.0, ret=0.0, seconds=100.0):
    return {"found_path_rate": found, "collision_rate": collided, "mean_path_ratio": ratio,
            "mean_return": ret, "train_wall_time_s": seconds, "train_steps": 1000,
            "train_episodes": 10, "load_average": 1.0}  # fmt: skip


HEADER = {"quick": False, "date": "today", "seconds": 60.0, "seeds": [0], "trials": 10,
          "repeats": 1, "eval_seed": 0, "note": "test"}  # fmt: skip


def test_target_met_reads_every_clause_of_the_d4_target():
    d4 = get_experiment("D4-T2")
    assert target_met(d4, [_row(0.995, 0.005), _row(0.99, 0.0)]) == "met"
    assert target_met(d4, [_row(0.98, 0.005)]) == "missed (found)"
    assert target_met(d4, [_row(0.995, 0.02, seconds=130)]) == "missed (collisions, time)"
    assert target_met(d4, [_row(0.995, 0.0, ratio=1.2)]) == "missed (path ratio)"
    # no found path: no ratio to judge, only the found clause fails
    assert target_met(d4, [_row(0.0, 0.0, ratio=math.nan)]) == "missed (found)"


def test_cartpole_is_judged_on_the_greedy_return():
    a = get_experiment("A")
    assert target_met(a, [_row(0.0, 0.0, ratio=None, ret=200.0)]) == "met"
    assert target_met(a, [_row(0.0, 0.0, ratio=None, ret=150.0)]) == "missed (return)"


def test_the_table_has_a_met_column_and_the_budget():
    text = render_section({"D1": {"best-d1": [_row(1.0, 0.0)], "_figures": []}}, HEADER)
    line = next(x for x in text.splitlines() if x.startswith("| D1 |"))
    assert line.endswith("| met |") and "1k steps, 10 ep., 1 seed" in line


def _dqn_section(text: str) -> str:
    start = text.index(SECTION)
    return text[start : text.index("\n## ", start + 1) + 1]


def test_merging_one_row_keeps_every_other_row_of_the_committed_table():
    old = _dqn_section((REPO / "RESULTS.md").read_text())
    rows = lambda s: [x for x in s.splitlines() if x.startswith("| ") and "`" in x]  # noqa: E731
    new = render_section(
        {"D1": {"best-d1": [_row(0.5, 0.25)], "_figures": ["D1__best-d1__reward.png"]}},
        HEADER, "docs/results/dqn",
    )  # fmt: skip
    merged = merge_section(old, new)
    assert len(rows(merged)) == len(rows(old))  # replaced, not added or dropped
    changed = [(a, b) for a, b in zip(rows(old), rows(merged), strict=True) if a != b]
    assert len(changed) == 1 and changed[0][0].startswith("| D1 | `best-d1` |")
    assert "50.0 ± 0.0 %" in changed[0][1]
    # everything outside the table row and the D1 figure block is kept
    assert merged.count("### ") == old.count("### ") and merged.count("![") == old.count("![")
    assert merged.endswith("\n\n") and "D1__thesis-d1__reward.png" in merged
    assert "Rows D1 `best-d1` merged from a later run." in merged
    # a cell the old table lacks is inserted after its experiment's rows, not appended
    lines = rows(merge_section(old, new.replace("`best-d1`", "`other`")))
    i = next(i for i, x in enumerate(lines) if "`other`" in x)
    assert lines[i - 1].startswith("| D1 |") and lines[i + 1].startswith("| D2 |")


def test_a_partial_reproduce_leaves_results_and_docs_byte_identical(tmp_path):
    watched = [REPO / "RESULTS.md", *sorted((REPO / "docs").rglob("*"))]
    digest = lambda: {p: hashlib.sha256(p.read_bytes()).hexdigest() for p in watched if p.is_file()}  # noqa: E731
    before = digest()
    args = ["--quick", "--only", "D1", "--presets", "best-d1", "--seeds", "11", "--trials", "5"]
    assert reproduce.main([*args, "--runs", str(tmp_path / "r")]) == 0
    assert digest() == before
    machine = json.loads((tmp_path / "r" / "reproduce.json").read_text())["header"]["machine"]
    assert machine["cores"] == os.cpu_count() and machine["simd"] and machine["cpu_model"]
    assert machine["load_average_1min_end"] >= 0
    assert machine["versions"]["torch"] and machine["versions"]["mujoco"]
    assert machine["git_commit"] == git_commit()
    assert sorted(p.name for p in (REPO / "docs").rglob("*")) == sorted(p.name for p in watched[1:])
    local = (tmp_path / "r" / "RESULTS.md").read_text()
    assert local.count("| D1 | `best-d1` |") == 1 and "](figures/D1__best-d1__reward.png)" in local
    assert (tmp_path / "r" / "figures" / "D1__best-d1__reward.png").is_file()
    # --publish into a copy merges the row and keeps the copy's other rows
    copy = tmp_path / "RESULTS.md"
    copy.write_bytes((REPO / "RESULTS.md").read_bytes())
    figs = tmp_path / "docs"
    assert reproduce.main([*args, "--runs", str(tmp_path / "r2"), "--publish",
                           "--results", str(copy), "--figures", str(figs)]) == 0  # fmt: skip
    published = copy.read_text()
    old_rows = [x for x in (REPO / "RESULTS.md").read_text().splitlines() if x.startswith("| D")]
    assert sum(x.startswith("| D") for x in published.splitlines()) == len(old_rows)
    assert published.split("## DQN: reading the table")[1] == (REPO / "RESULTS.md").read_text().split(
        "## DQN: reading the table")[1]  # fmt: skip
    assert (
        figs / "D1__best-d1__reward.png"
    ).is_file() and "](docs/D1__best-d1__reward.png)" in published


def test_publish_appends_a_section_to_a_file_without_one(tmp_path):
    path = tmp_path / "R.md"
    path.write_text("# Results\n\n## Other\n\nkept\n")
    publish_section(
        render_section({"D1": {"best-d1": [_row(1.0, 0.0)], "_figures": []}}, HEADER), path
    )
    text = path.read_text()
    assert text.startswith("# Results\n\n## Other\n\nkept\n") and "| D1 | `best-d1` |" in text


def test_every_experiment_names_presets_that_exist():
    from learning.dqn.presets import PRESETS

    for exp in EXPERIMENTS:
        assert set(exp.presets) <= set(PRESETS), exp.key

"""reproduce.py's target check and table: met/missed from the mean over seeds."""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

_spec = importlib.util.spec_from_file_location(
    "reproduce", Path(__file__).resolve().parents[1] / "scripts" / "reproduce.py"
)
reproduce = importlib.util.module_from_spec(_spec)
sys.modules["reproduce"] = reproduce  # dataclasses resolve their module
_spec.loader.exec_module(reproduce)


def _row(found, collided, ratio=1.0, ret=0.0, seconds=100.0):
    return {"found_path_rate": found, "collision_rate": collided, "mean_path_ratio": ratio,
            "mean_return": ret, "train_wall_time_s": seconds, "train_steps": 1000,
            "train_episodes": 10, "load_average": 1.0}  # fmt: skip


def test_target_met_reads_every_clause_of_the_d4_target():
    d4 = next(e for e in reproduce.EXPERIMENTS if e.key == "D4-T2")
    assert reproduce.target_met(d4, [_row(0.995, 0.005), _row(0.99, 0.0)]) == "met"
    assert reproduce.target_met(d4, [_row(0.98, 0.005)]) == "missed (found)"
    assert reproduce.target_met(d4, [_row(0.995, 0.02, seconds=130)]) == "missed (collisions, time)"
    assert reproduce.target_met(d4, [_row(0.995, 0.0, ratio=1.2)]) == "missed (path ratio)"
    # no found path: no ratio to judge, only the found clause fails
    assert reproduce.target_met(d4, [_row(0.0, 0.0, ratio=math.nan)]) == "missed (found)"


def test_cartpole_is_judged_on_the_greedy_return():
    a = next(e for e in reproduce.EXPERIMENTS if e.key == "A")
    assert reproduce.target_met(a, [_row(0.0, 0.0, ratio=None, ret=200.0)]) == "met"
    assert reproduce.target_met(a, [_row(0.0, 0.0, ratio=None, ret=150.0)]) == "missed (return)"


def test_the_table_has_a_met_column_and_the_budget():
    header = {"quick": False, "date": "today", "seconds": 60.0, "seeds": [0], "trials": 10,
              "repeats": 1, "eval_seed": 0, "note": "test"}  # fmt: skip
    text = reproduce.render_section({"D1": {"best-d1": [_row(1.0, 0.0)], "_figures": []}}, header)
    line = next(x for x in text.splitlines() if x.startswith("| D1 |"))
    assert line.endswith("| met |") and "1k steps, 10 ep., 1 seed" in line

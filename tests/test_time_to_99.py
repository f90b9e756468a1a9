"""``mjpath bench time_to_99``: the clock stops at the first evaluation that clears the bar."""

from __future__ import annotations

import pytest

from mjpath.benchmarks import time_to_99


def test_a_run_that_clears_the_bar_stops_there_and_excludes_the_evaluations(monkeypatch):
    monkeypatch.setattr(time_to_99, "FOUND", 0.0)  # any evaluation clears it: the first one
    row = time_to_99.time_to_threshold("pqn", 0, every=4_096, cap_s=60, trials=5, steps=16_384)
    assert row["reached"] and row["steps"] == row["curve"][0]["steps"] == 4_096
    assert len(row["curve"]) == 1, "training stopped at the bar"
    assert 0 < row["train_s"] <= row["train_with_eval_s"] <= row["wall_s"]


def test_a_bar_never_cleared_is_not_reached_and_scores_the_last_checkpoint(monkeypatch):
    monkeypatch.setattr(time_to_99, "FOUND", 1.01)  # the sibling: nothing clears it
    row = time_to_99.time_to_threshold("pqn", 0, every=4_096, cap_s=60, trials=5, steps=8_192)
    assert not row["reached"] and row["train_s"] is None
    assert [p["steps"] for p in row["curve"]] == [4_096, 8_192]


@pytest.mark.parametrize("learner", ["best-d4"])
def test_the_dqn_goes_through_the_same_clock(monkeypatch, learner):
    monkeypatch.setattr(time_to_99, "FOUND", 0.0)
    row = time_to_99.time_to_threshold(learner, 0, every=6_000, cap_s=60, trials=5, steps=12_000)
    assert row["reached"] and row["steps"] == 6_000

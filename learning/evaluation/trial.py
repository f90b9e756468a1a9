"""One trial's record, the unit every scorer of the reliability harness returns.

A leaf (it imports nothing of the project): the harness (:mod:`learning.evaluation.harness`)
aggregates these records and the planner baselines (:mod:`learning.evaluation.planner_policies`)
produce them, so neither has to import the other for it.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class TrialResult:
    """One trial's outcome."""

    seed: int
    found: bool
    collided: bool
    ret: float
    steps: int
    moves: float  #: moves made (steps minus those refused by an obstacle or the wall); planners: length / delta
    optimal_steps: float  #: lattice-optimal moves from the start (nan if unknown)
    waypoints: list[list[float]] = field(default_factory=list)  #: visited positions (m)

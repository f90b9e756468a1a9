"""Physics-validated reliability: fly a batch of paths and count what really happened.

:func:`evaluate_paths` flies each ``(scene, path)`` with :func:`sim.flight.replay.replay`
on one reused World and gives the figures (``physics_found_path_rate``,
``physics_collision_rate``, ...) that ``scripts/evaluate.py --mode dynamic``
reports beside the lattice figures (:mod:`learning.evaluation.harness`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from sim.core.scene import Scene
from sim.core.world import World
from sim.flight.loop import OnWarning
from sim.flight.replay import ReplayConfig, Vehicle, replay
from sim.flight.wind import check_wind

_DEFAULT = ReplayConfig()  # frozen: one shared default is safe


@dataclass(frozen=True)
class PhysicsReliability:
    """Physics figures of a batch of paths (one per trial).

    A trial *finds a path* in physics when a path was given and flying it reaches
    the goal without a single obstacle contact; it *collides* when the flight
    touches an obstacle. Trials without a path (the planner or policy failed)
    count as neither found nor collided, like the lattice figures.

    Attributes:
        n_trials: trials evaluated.
        physics_found_path_rate: found / n_trials.
        physics_collision_rate: collided / n_trials.
        reached_goal_rate: reached the goal, contacts or not / n_trials.
        mean_rms_deviation, mean_min_clearance: over trials that had a path (m).
        summaries: per trial, :meth:`ReplayReport.summary` (None without a path).
    """

    n_trials: int
    physics_found_path_rate: float
    physics_collision_rate: float
    reached_goal_rate: float
    mean_rms_deviation: float
    mean_min_clearance: float
    summaries: tuple[dict[str, Any] | None, ...]

    def to_dict(self) -> dict[str, Any]:
        out = {k: getattr(self, k) for k in self.__dataclass_fields__ if k != "summaries"}
        out["summaries"] = list(self.summaries)
        return out


def evaluate_paths(
    trials: Iterable[tuple[Scene, np.ndarray | None]],
    cfg: ReplayConfig = _DEFAULT,
    *,
    world: World | None = None,
    vehicle: str | Vehicle = Vehicle.POINT,
    wind: float = 0.0,
) -> PhysicsReliability:
    """Fly each ``(scene, path)``; ``path`` None or empty means no path was found.

    ``vehicle`` as :func:`sim.flight.replay.replay`; ``cfg`` may be a quadrotor config then.

    ``wind`` > 0: every flight in the sensing task's gusts of that intensity (m/s;
    :mod:`sim.flight.wind`), flight ``i`` with wind seed ``i``.

    One World is reused for the whole batch (:meth:`World.set_obstacles`).
    MuJoCo warnings are recorded per trial, never raised, so one bad trial does
    not end an evaluation.
    """
    check_wind(wind)
    cfg = replace(cfg, on_warning=OnWarning.RECORD)

    def flights() -> Iterator[Any]:
        nonlocal world
        for i, (scene, path) in enumerate(trials):
            if path is None or len(path) == 0:
                yield None
                continue
            if world is None:
                world = World(scene)
            flown = replace(cfg, wind=wind, wind_seed=i) if wind > 0 else cfg
            yield replay(scene, path, flown, world=world, vehicle=vehicle)

    return batch_figures(flights(), "evaluate_paths")


def batch_figures(reports: Iterable[Any], who: str) -> PhysicsReliability:
    """The figures of one batch: one replay report per trial (None: no path was found).

    Any report with ``reached_goal``, ``collided``, ``warnings``, ``rms_deviation``,
    ``min_clearance`` and ``summary()`` counts (the UAV's, the quadrotor's, the arm's).
    ``reports`` is consumed one at a time (a generator keeps one flight in memory).
    """
    summaries: list[dict[str, Any] | None] = []
    found = collided = reached = 0
    devs, clears = [], []
    for report in reports:
        if report is None:
            summaries.append(None)
            continue
        summaries.append(report.summary())
        reached += report.reached_goal
        collided += report.collided
        found += report.reached_goal and not report.collided and not report.warnings
        devs.append(report.rms_deviation)
        clears.append(report.min_clearance)
    n = len(summaries)
    if n == 0:
        raise ValueError(f"{who}: no trials given")
    return PhysicsReliability(
        n_trials=n,
        physics_found_path_rate=found / n,
        physics_collision_rate=collided / n,
        reached_goal_rate=reached / n,
        mean_rms_deviation=float(np.mean(devs)) if devs else math.nan,
        mean_min_clearance=float(np.mean(clears)) if clears else math.nan,
        summaries=tuple(summaries),
    )

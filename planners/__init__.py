"""Classical planners: grid A*, MovingAI files, OMPL sampling planners, smoothing.

Planners know nothing of MuJoCo and return :class:`planners.base.PlanResult`.
Names are re-exported lazily so ``import planners.base`` does not load numba or OMPL
(``astar`` itself is not re-exported: it would shadow the module; use
``from planners.astar import astar``).
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "PlanResult": "planners.base",
    "GridCost": "planners.astar",
    "GridSearch": "planners.astar",
    "distance_field": "planners.astar",
    "grid_moves": "planners.astar",
    "valid_connectivities": "planners.astar",
    "warm_up": "planners.astar",
    "MovingAIMap": "planners.movingai",
    "ScenarioQuery": "planners.movingai",
    "read_map": "planners.movingai",
    "read_scenario": "planners.movingai",
    "solve_scenario": "planners.movingai",
    "SamplingConfig": "planners.sampling",
    "SamplingPlanner": "planners.sampling",
    "plan": "planners.sampling",
    "densify": "planners.smoothing",
    "shortcut_greedy": "planners.smoothing",
    "shortcut_random": "planners.smoothing",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module 'planners' has no attribute {name!r}")
    return getattr(importlib.import_module(_EXPORTS[name]), name)


def __dir__() -> list[str]:
    return __all__

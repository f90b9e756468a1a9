"""The one result type every planner returns.

Planners know nothing of MuJoCo: they take an occupancy array or a validity
callable and return a :class:`PlanResult`. They never print, plot, or touch the
global random state.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass(frozen=True)
class PlanResult:
    """Outcome of one planning query.

    Attributes:
        path: ``(N, d)`` float array of waypoints, start first and goal last;
            ``(0, d)`` when no path was found. Grid planners give cell indices,
            continuous planners give coordinates in the caller's units.
        success: True when ``path`` joins start to goal.
        cost: path cost in the planner's metric (``inf`` on failure).
        expanded: nodes expanded (grid search) or vertices added (sampling).
        time_s: wall-clock planning time in seconds.
        planner: planner name, e.g. ``"astar"`` or ``"rrt_connect"``.
        settings: the settings that produced this result (JSON-serialisable).
    """

    path: np.ndarray
    success: bool
    cost: float
    expanded: int
    time_s: float
    planner: str
    settings: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.path.ndim != 2:
            raise ValueError(f"path must be (N, d), got shape {self.path.shape}")
        if self.success and len(self.path) == 0:
            raise ValueError("a successful PlanResult needs at least one waypoint")

    @property
    def length(self) -> float:
        """Euclidean length of the polyline through ``path`` (0 for < 2 points)."""
        if len(self.path) < 2:
            return 0.0
        return float(np.linalg.norm(np.diff(self.path, axis=0), axis=1).sum())

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form: waypoints as nested lists."""
        return {
            "planner": self.planner,
            "success": self.success,
            "cost": self.cost if np.isfinite(self.cost) else None,
            "expanded": self.expanded,
            "time_s": self.time_s,
            "settings": self.settings,
            "path": self.path.tolist(),
        }

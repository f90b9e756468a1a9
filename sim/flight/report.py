"""What the two UAV vehicles share: the report of a flight, its path check, its settings.

:class:`ReplayReport` is what :func:`sim.flight.replay.replay` returns for the point
mass; :class:`sim.flight.replay_quadrotor.QuadrotorReplayReport` extends it with what
only a rotorcraft has. :func:`flight_setup` checks a path against its scene the same
way for both, and :func:`uav_report_fields` fills the shared fields from a
:class:`sim.flight.loop.FlightLog`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from sim.core.pathfile import PathFileError, as_waypoints
from sim.core.scene import Scene
from sim.core.world import World
from sim.flight.loop import (
    Contact,
    FlightFigures,
    FlightLog,
    OnWarning,
    ReplayError,
    flight_summary,
    polyline_distance,
)


class FlightSettings(Protocol):
    """The settings every UAV flight has, whatever flies it (metres, seconds)."""

    goal_tolerance: float
    settle_speed: float
    extra_time: float
    start_tolerance: float
    clearance_every: int
    on_warning: OnWarning


@dataclass(frozen=True)
class ReplayReport(FlightFigures):
    """What happened when a path was flown.

    Attributes:
        t: ``(T,)`` time (s) of each recorded step (0 first, every physics step).
        qpos, qvel: ``(T, 3)`` UAV position (m) and velocity (m/s).
        ctrl: ``(T, 3)`` actuator forces (N) applied from that time on.
        reference: ``(T, 3)`` reference position (m) of the controller.
        planned: ``(K, 3)`` the planned waypoints flown (as given).
        reached_goal: ended within ``goal_tolerance`` of the scene's goal.
        time_to_goal: first time (s) within ``goal_tolerance`` of the goal
            (``nan`` if never).
        rms_deviation, max_deviation: distance (m) of the flown positions from the
            planned polyline.
        min_clearance: smallest signed surface distance (m) to any obstacle seen
            along the flight (negative: penetration;
            :data:`sim.flight.loop.NO_OBSTACLES_CLEARANCE`, 10 m, when no obstacles).
        contacts: every UAV-obstacle contact deeper than ``CONTACT_TOLERANCE``.
        warnings: MuJoCo warning counters that fired (empty when clean).
        duration: planned duration (s) of the reference trajectory.
        wall_s: wall-clock time (s) of the simulation loop.
    """

    t: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray
    ctrl: np.ndarray
    reference: np.ndarray
    planned: np.ndarray
    reached_goal: bool
    time_to_goal: float
    rms_deviation: float
    max_deviation: float
    min_clearance: float
    contacts: tuple[Contact, ...]
    warnings: dict[str, int]
    duration: float
    wall_s: float

    def summary(self) -> dict[str, Any]:
        """The scalar figures, JSON-ready (no trajectory arrays)."""
        return flight_summary(self)

    def to_dict(self) -> dict[str, Any]:
        """Summary plus every contact, the planned path and the trajectory."""
        return {
            **self.summary(),
            "contacts": [c.to_dict() for c in self.contacts],
            "planned": self.planned.tolist(),
            "trajectory": {
                "t": self.t.tolist(),
                "qpos": self.qpos.tolist(),
                "qvel": self.qvel.tolist(),
                "ctrl": self.ctrl.tolist(),
            },
        }


def flight_setup(
    scene: Scene, path: Any, start_tolerance: float, world: World | None
) -> tuple[np.ndarray, World]:
    """The checked ``(N, 3)`` waypoints and a World on ``scene`` (reused when given).

    Raises ReplayError for a malformed path or one that does not begin at the start.
    """
    try:
        waypoints = as_waypoints(path, "path")
    except PathFileError as exc:  # the same rule as the path file's; a replay's own error
        raise ReplayError(str(exc)) from None
    gap = float(np.linalg.norm(waypoints[0] - np.asarray(scene.start)))
    if gap > start_tolerance:
        raise ReplayError(
            f"path: first waypoint {waypoints[0].tolist()} is {gap:.3g} m from the "
            f"scene's start {list(scene.start)}"
        )
    if world is None:
        world = World(scene)
    elif world.scene is not scene:
        world.set_obstacles(scene)
    return waypoints, world


def uav_report_fields(
    log: FlightLog,
    *,
    qpos: np.ndarray,
    qvel: np.ndarray,
    ctrl: np.ndarray,
    reference: np.ndarray,
    planned: np.ndarray,
    goal: np.ndarray,
    goal_tolerance: float,
    duration: float,
) -> dict[str, Any]:
    """The :class:`ReplayReport` fields of a UAV flight, as keyword arguments.

    ``qpos`` ``(T, 3)`` (m) is the flown position, the other arrays as the report's;
    the deviation is measured from ``planned`` and the goal test uses ``qpos[-1]``.
    """
    dev = polyline_distance(qpos, planned)
    final = qpos[-1] - goal
    return {
        "t": log.t,
        "qpos": qpos,
        "qvel": qvel,
        "ctrl": ctrl,
        "reference": reference,
        "planned": planned,
        "reached_goal": bool(float(final @ final) <= goal_tolerance**2),
        "time_to_goal": log.time_to_goal,
        "rms_deviation": float(np.sqrt(np.mean(dev**2))),
        "max_deviation": float(dev.max()),
        "min_clearance": log.min_clearance,
        "contacts": log.contacts,
        "warnings": log.warnings,
        "duration": duration,
        "wall_s": log.wall_s,
    }

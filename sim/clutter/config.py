"""Configuration of the clutter task (:class:`ClutterConfig`) and its density presets.

Density is a count: obstacles per square metre of the workspace's floor, so a
6 m x 6 m workspace at ``medium`` (0.25 / m^2) holds round(0.25 * 36) = 9 obstacles.
Named levels are :data:`DENSITY_LEVELS`; a number in ``[0, MAX_DENSITY]`` is taken as is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from enum import StrEnum
from typing import Any

#: obstacles per m^2 of floor for the named densities
DENSITY_LEVELS = {"none": 0.0, "low": 0.1, "medium": 0.25, "high": 0.5}
MAX_DENSITY = 1.5


class ClutterConfigError(ValueError):
    """A clutter option is out of range; the message starts with the field's name."""


class Vehicle(StrEnum):
    POINT = "point"
    QUADROTOR = "quadrotor"


@dataclass(frozen=True)
class ClutterConfig:
    """Every option of the clutter task (lengths m, times s, speeds m/s).

    Attributes:
        vehicle: ``"point"`` (0.5 kg sphere, PD as MuJoCo actuators) or
            ``"quadrotor"`` (Crazyflie class, SE(3) controller).
        density: ``"none" | "low" | "medium" | "high"`` or obstacles per m^2 of floor.
        workspace: sides of the box ``[0, w]`` the lattice covers.
        cell: lattice step; must divide every side.
        control_dt: control interval (one action); a whole number of 2 ms substeps.
        max_steps: actions before truncation.
        goal_tolerance: success when the vehicle centre is this close to the goal.
        max_range: ray range; readings are divided by it.
        n_azimuth: rays per elevation cone.
        elevations_deg: elevation of each cone of rays (deg); up and down are added.
        edge_margin: extra radius (m) added to the vehicle's in ``edge_free`` and in
            the layouts' solvability check, so a lattice route has room for tracking error.
        clear_radius: no obstacle comes closer (horizontally) than this to start or goal.
        tree_radius: range of tree (full-height cylinder) radii.
        box_edge: range of box footprint edges; heights uniform in ``box_height``.
        box_height: range of box heights (boxes stand on the floor z = 0).
        wind: gust intensity (m/s); 0 = still air (:mod:`sim.sensing.wind`).
        mass_error: relative mass error, uniform in ``[-e, e]`` per episode.
        thrust_error: relative thrust-coefficient error, uniform in ``[-e, e]`` per
            episode (point: all three actuators; quadrotor: each rotor drawn apart).
        range_noise: std (m) of the range noise.
        dropout: probability that a ray gives no return.
        latency: 0 or 1 control interval of actuation delay.
        progress_weight: reward per cell of distance to the goal gained.
        step_penalty: reward subtracted every step.
        collision_penalty: reward subtracted on the contact that ends an episode.
        goal_bonus: reward added at the goal.
        max_tries: layouts drawn before a reset gives up.
    """

    vehicle: str = "point"
    density: str | float = "medium"
    workspace: tuple[float, float, float] = (6.0, 6.0, 2.0)
    cell: float = 0.25
    control_dt: float = 0.1
    max_steps: int = 400
    goal_tolerance: float = 0.25
    max_range: float = 2.0
    n_azimuth: int = 16
    elevations_deg: tuple[float, ...] = (-30.0, 0.0, 30.0)
    edge_margin: float = 0.05
    clear_radius: float = 0.6
    tree_radius: tuple[float, float] = (0.1, 0.25)
    box_edge: tuple[float, float] = (0.3, 0.8)
    box_height: tuple[float, float] = (0.5, 2.0)
    wind: float = 0.0
    mass_error: float = 0.0
    thrust_error: float = 0.0
    range_noise: float = 0.0
    dropout: float = 0.0
    latency: int = 0
    progress_weight: float = 1.0
    step_penalty: float = 0.01
    collision_penalty: float = 10.0
    goal_bonus: float = 10.0
    max_tries: int = 200

    def __post_init__(self) -> None:
        try:
            Vehicle(self.vehicle)
        except ValueError:
            raise ClutterConfigError(
                f"vehicle: expected 'point' or 'quadrotor', got {self.vehicle!r}"
            ) from None
        self.obstacles_per_m2  # noqa: B018  (validates density)
        if len(self.workspace) != 3 or min(self.workspace) <= 0:
            raise ClutterConfigError(f"workspace: three sides > 0, got {self.workspace}")
        _positive(self, "cell", "control_dt", "goal_tolerance", "max_range", "clear_radius")
        for side in self.workspace:
            steps = side / self.cell
            if abs(steps - round(steps)) > 1e-6 or round(steps) < 4:
                raise ClutterConfigError(
                    f"cell: {self.cell} m must divide each workspace side {self.workspace} "
                    "into at least 4 steps"
                )
        substeps = self.control_dt / 0.002
        if abs(substeps - round(substeps)) > 1e-6:
            raise ClutterConfigError(
                f"control_dt: must be a whole number of 0.002 s substeps, got {self.control_dt}"
            )
        for name in ("max_steps", "n_azimuth", "max_tries"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ClutterConfigError(f"{name}: must be an integer >= 1, got {value!r}")
        for name in ("wind", "mass_error", "thrust_error", "range_noise", "edge_margin"):
            value = getattr(self, name)
            if (
                isinstance(value, bool)
                or not isinstance(value, int | float)
                or not (math.isfinite(value) and value >= 0)
            ):
                raise ClutterConfigError(f"{name}: must be a finite number >= 0, got {value!r}")
        for name in ("mass_error", "thrust_error"):
            if getattr(self, name) >= 0.5:
                raise ClutterConfigError(f"{name}: must be < 0.5, got {getattr(self, name)}")
        if not (isinstance(self.dropout, int | float) and 0 <= self.dropout <= 1):
            raise ClutterConfigError(f"dropout: must be in [0, 1], got {self.dropout!r}")
        if self.latency not in (0, 1) or isinstance(self.latency, bool):
            raise ClutterConfigError(
                f"latency: must be 0 or 1 control interval, got {self.latency!r}"
            )
        for name in ("tree_radius", "box_edge", "box_height"):
            low, high = getattr(self, name)
            if not 0 < low <= high:
                raise ClutterConfigError(f"{name}: need 0 < low <= high, got {(low, high)}")
        if self.box_height[1] > self.workspace[2] + 1e-9:
            raise ClutterConfigError(
                f"box_height: at most the workspace height {self.workspace[2]}, "
                f"got {self.box_height}"
            )

    @property
    def obstacles_per_m2(self) -> float:
        """The density as obstacles per m^2 of floor."""
        d = self.density
        if isinstance(d, str):
            if d not in DENSITY_LEVELS:
                raise ClutterConfigError(
                    f"density: expected one of {sorted(DENSITY_LEVELS)} or a number, got {d!r}"
                )
            return DENSITY_LEVELS[d]
        if isinstance(d, bool) or not isinstance(d, int | float) or not (0 <= d <= MAX_DENSITY):
            raise ClutterConfigError(
                f"density: a number of obstacles per m^2 must be in [0, {MAX_DENSITY}], got {d!r}"
            )
        return float(d)

    @property
    def n_obstacles(self) -> int:
        """Obstacles per layout: round(density * floor area)."""
        return round(self.obstacles_per_m2 * self.workspace[0] * self.workspace[1])

    @property
    def substeps(self) -> int:
        """2 ms physics steps per control interval."""
        return round(self.control_dt / 0.002)


def _positive(cfg: ClutterConfig, *names: str) -> None:
    for name in names:
        value = getattr(cfg, name)
        if (
            isinstance(value, bool)
            or not isinstance(value, int | float)
            or not (math.isfinite(value) and value > 0)
        ):
            raise ClutterConfigError(f"{name}: must be a finite number > 0, got {value!r}")


def config_from(config: ClutterConfig | None = None, **overrides: Any) -> ClutterConfig:
    """``config`` (default :class:`ClutterConfig`) with ``overrides``; unknown keys name themselves."""
    known = {f.name for f in fields(ClutterConfig)}
    unknown = sorted(set(overrides) - known)
    if unknown:
        raise ClutterConfigError(f"{unknown[0]}: not an option of the clutter task")
    base = config or ClutterConfig()
    values = {f.name: getattr(base, f.name) for f in fields(ClutterConfig)}
    for key in ("workspace", "elevations_deg", "tree_radius", "box_edge", "box_height"):
        if key in overrides:
            overrides[key] = tuple(overrides[key])
    values.update(overrides)
    return ClutterConfig(**values)

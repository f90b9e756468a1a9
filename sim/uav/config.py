"""Configuration of the UAV waypoint task: modes, :class:`UavGridConfig` and the presets.

Presets (thesis table 3.6; ids registered in :mod:`sim.envs`; the spec is the
docstring of :class:`sim.envs.uav_grid.UavGridEnv`):

=========  ==============================  ======  ======  ==============================  =====
preset     id                              lambda  delta   obstacles                       steps
=========  ==============================  ======  ======  ==============================  =====
D1         mjpath/UavGrid-D1-v0            0.5     0.125   none                            100
D2         mjpath/UavGrid-D2-v0            2.0     0.1     none                            300
D3         mjpath/UavGrid-D3-v0            3.0     0.1     one 1.5 m cube                  300
D4         mjpath/UavGrid-D4-v0            3.0     0.5     two cylinders, height lambda    300
D4T1       mjpath/UavGrid-D4T1-v0          3.0     0.1     two cylinders (training T1)     300
SENSOR     mjpath/UavSensor-v0             3.0     0.2     clutter, density 0.1            300
=========  ==============================  ======  ======  ==============================  =====

D4's default is the thesis' training T2 (delta 0.5, table 3.12); T1 (delta 0.1) is
its own id, or ``gymnasium.make("mjpath/UavGrid-D4-v0", delta=0.1)``.
Choices where the thesis is silent: Theta = 0.3 m, robot radius 0.05 m,
sigma = delta / 2 (the goal waypoint itself: waypoints are delta apart).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from sim.core.layouts import Layout, LayoutConfig


class ObsMode(StrEnum):
    THESIS = "thesis"
    RELATIVE = "relative"
    SENSOR = "sensor"


class RewardMode(StrEnum):
    THESIS = "thesis"
    PROGRESS = "progress"


class StepMode(StrEnum):
    KINEMATIC = "kinematic"
    DYNAMIC = "dynamic"


@dataclass(frozen=True)
class UavGridConfig:
    """Every parameter of the UAV task (lengths m, times s).

    Attributes:
        side: workspace edge lambda.
        delta: waypoint lattice step; must divide ``side``.
        layout: obstacle layout (:class:`sim.core.layouts.Layout`).
        cube_edge: D3 cube edge e (thesis: 1.5).
        cylinder_radius: D4 cylinder radius Theta (thesis: not given; 0.3).
        n_cylinders: D4 cylinder count (thesis: 2).
        density: clutter layouts: obstacle volume / workspace volume.
        robot_radius: UAV sphere radius (thesis: not given; 0.05).
        sigma: success tolerance on the goal distance; None = delta / 2.
        max_steps: actions per episode before truncation (thesis: 100 D1, 300 D2-D4).
        goal_reward: reward at the goal (eq. 3.4: 10).
        step_penalty: per-step penalty away from the goal (eq. 3.4: 1).
        distance_weight: weight of the distance penalty (eq. 3.4: 1/10).
        obs_mode: ``thesis``, ``relative`` or ``sensor``.
        reward_mode: ``thesis`` or ``progress``.
        progress_step_cost: ``progress`` mode: cost of every step.
        collision_penalty: ``progress`` mode: extra cost of an obstacle collision.
        mode: ``kinematic`` or ``dynamic``.
        flight_time: ``dynamic`` mode: seconds flown per action.
        kp: ``dynamic`` mode: stiffness (N/m) of :class:`sim.uav.control.UavController`;
            its damping is critical for the UAV mass (:attr:`UavGridTask.control`).
        ray_range: ``sensor`` mode: rangefinder range.
        observe_blocked: append the six refused-move flags to the observation.
        vehicle: ``dynamic`` mode: ``point`` (the PD point mass) or ``quadrotor`` (the
            rotor-level quadrotor, :mod:`sim.uav.quadrotor_move`; give it
            ``robot_radius=0.065``, its own, so the lattice is checked for it).
        max_tries: layouts drawn per reset before giving up (:class:`LayoutError`).
        layout_episodes: episodes one drawn layout serves (a training-speed option;
            1 = a new layout every reset). Unseeded resets keep the obstacles for up
            to this many episodes and draw only a new start and goal.
    """

    side: float = 3.0
    delta: float = 0.5
    layout: Layout = Layout.D4
    cube_edge: float = 1.5
    cylinder_radius: float = 0.3
    n_cylinders: int = 2
    density: float = 0.1
    robot_radius: float = 0.05
    sigma: float | None = None
    max_steps: int = 300
    goal_reward: float = 10.0
    step_penalty: float = 1.0
    distance_weight: float = 0.1
    obs_mode: ObsMode = ObsMode.THESIS
    reward_mode: RewardMode = RewardMode.THESIS
    progress_step_cost: float = 0.01
    collision_penalty: float = 0.1
    mode: StepMode = StepMode.KINEMATIC
    flight_time: float = 1.0
    kp: float = 30.0
    ray_range: float = 1.0
    observe_blocked: bool = False
    max_tries: int = 200
    layout_episodes: int = 1
    vehicle: str = "point"

    def __post_init__(self) -> None:
        for name, enum in (
            ("layout", Layout),
            ("obs_mode", ObsMode),
            ("reward_mode", RewardMode),
            ("mode", StepMode),
        ):
            try:
                object.__setattr__(self, name, enum(getattr(self, name)))
            except ValueError:
                choices = [e.value for e in enum]
                raise ValueError(
                    f"{name}: expected one of {choices}, got {getattr(self, name)!r}"
                ) from None
        for name in ("side", "delta", "robot_radius", "flight_time", "kp", "ray_range"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name}: must be > 0, got {getattr(self, name)}")
        if self.vehicle not in ("point", "quadrotor"):
            raise ValueError(f"vehicle: expected 'point' or 'quadrotor', got {self.vehicle!r}")
        if self.vehicle == "quadrotor" and self.mode is not StepMode.DYNAMIC:
            raise ValueError("vehicle: 'quadrotor' flies moves only in mode='dynamic'")
        if self.max_steps < 1:
            raise ValueError(f"max_steps: must be >= 1, got {self.max_steps}")
        episodes = self.layout_episodes
        if isinstance(episodes, bool) or not isinstance(episodes, int | np.integer) or episodes < 1:
            raise ValueError(f"layout_episodes: must be an integer >= 1, got {episodes!r}")
        if self.sigma is not None and not self.sigma >= 0:
            raise ValueError(f"sigma: must be >= 0, got {self.sigma}")
        if self.layout is Layout.CLUTTER and self.obs_mode is not ObsMode.SENSOR:
            raise ValueError(
                "obs_mode: the clutter layout has a varying obstacle count; "
                "only obs_mode='sensor' describes it"
            )
        if self.observe_blocked and self.obs_mode is ObsMode.SENSOR:
            raise ValueError("observe_blocked: only for obs_mode 'thesis' or 'relative'")

    @property
    def tolerance(self) -> float:
        """sigma (m): the given one, or delta / 2."""
        return self.delta / 2 if self.sigma is None else self.sigma

    def layout_config(self) -> LayoutConfig:
        return LayoutConfig(
            side=self.side,
            delta=self.delta,
            robot_radius=self.robot_radius,
            cube_edge=self.cube_edge,
            cylinder_radius=self.cylinder_radius,
            n_cylinders=self.n_cylinders,
            density=self.density,
            max_tries=self.max_tries,
        )


PRESETS: dict[str, UavGridConfig] = {
    "D1": UavGridConfig(side=0.5, delta=0.125, layout=Layout.EMPTY, max_steps=100),
    "D2": UavGridConfig(side=2.0, delta=0.1, layout=Layout.EMPTY),
    "D3": UavGridConfig(side=3.0, delta=0.1, layout=Layout.D3),
    "D4": UavGridConfig(side=3.0, delta=0.5, layout=Layout.D4),
    "D4T1": UavGridConfig(side=3.0, delta=0.1, layout=Layout.D4),
    "SENSOR": UavGridConfig(
        side=3.0, delta=0.2, layout=Layout.CLUTTER, obs_mode=ObsMode.SENSOR, density=0.1
    ),
}

"""Scripted controllers for ``mjpath/Cubli-v0``: the yardstick a learned policy is measured by.

The cube advances one face (one edge, 0.15 m) each time the wheel is spun up cw
past the 227 rad/s that the tip needs (``models/cubli/cubli.xml``) and then braked.
Two controllers do that with the env's own five actions:

* :class:`ThresholdController` (closed loop, the yardstick): ``SPEED_UP`` until the
  observed wheel speed (observation 0) is at least ``brake_speed`` cw, then
  ``BRAKE`` for ``brake_steps`` control steps, then again. With the defaults it is
  a function of the observation alone, so it is a policy of the same kind a DQN
  learns.
* :class:`PeriodicController` (open loop, the issue's "crude cycle"):
  ``spin_steps`` x ``SPEED_UP`` then ``brake_steps`` x ``BRAKE``, repeated; its
  fastest reliable period is the margin figure of the env spec.

:func:`rollout` runs one episode and keeps the trajectory; :func:`face_turns`
counts the quarter turns of the cube from its roll angle. The measured figures
(fastest period, faces/s, distance at the step limit) are in the docstring of
:mod:`sim.envs.cubli`; ``scripts/cubli_margin.py`` measures them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import gymnasium as gym
import numpy as np

from sim.cubli.physics import BRAKE, SPEED_UP

#: Closed-loop defaults: braking once the wheel turns >= 280 rad/s cw. On the thesis
#: task (seeds 0-99) every threshold in [270, 340] rad/s reaches y_goal in 225-226 control
#: steps with a one-step brake; 250 and 260 need two brake steps, <= 240 do not tip.
BRAKE_SPEED, BRAKE_STEPS = 280.0, 1


class Controller(Protocol):
    """An episode-long controller: ``reset()`` at the start, then one action per observation."""

    def reset(self) -> None: ...

    def __call__(self, obs: np.ndarray) -> int: ...


@dataclass
class ThresholdController:
    """Spin up until ``|wheel| >= brake_speed`` (cw), then brake for ``brake_steps`` steps.

    Attributes:
        brake_speed: wheel speed (rad/s, magnitude, cw) at which to brake.
        brake_steps: control steps the brake is held (>= 1).
        brake: when False the controller never brakes (a check that the tip tests fail).
    """

    brake_speed: float = BRAKE_SPEED
    brake_steps: int = BRAKE_STEPS
    brake: bool = True

    def __post_init__(self) -> None:
        if self.brake_steps < 1:
            raise ValueError(f"brake_steps: must be >= 1, got {self.brake_steps}")
        self._left = 0

    def reset(self) -> None:
        self._left = 0

    def __call__(self, obs: np.ndarray) -> int:
        if self._left > 0:
            self._left -= 1
            return BRAKE
        # observation 0 is the wheel speed relative to the cube; cw is negative
        if self.brake and -float(obs[0]) >= self.brake_speed:
            self._left = self.brake_steps - 1
            return BRAKE
        return SPEED_UP


@dataclass
class PeriodicController:
    """Open loop: ``spin_steps`` x ``SPEED_UP``, then ``brake_steps`` x ``BRAKE``, repeated."""

    spin_steps: int
    brake_steps: int

    def __post_init__(self) -> None:
        if self.spin_steps < 1 or self.brake_steps < 1:
            raise ValueError(
                f"spin_steps and brake_steps must be >= 1, got {self.spin_steps}, {self.brake_steps}"
            )
        self._t = 0

    @property
    def period(self) -> int:
        """Control steps per cycle."""
        return self.spin_steps + self.brake_steps

    def reset(self) -> None:
        self._t = 0

    def __call__(self, obs: np.ndarray) -> int:
        t, self._t = self._t, self._t + 1
        return SPEED_UP if t % self.period < self.spin_steps else BRAKE


@dataclass(frozen=True)
class Rollout:
    """One episode of a controller.

    Attributes:
        obs: ``(T + 1, 6)`` observations, the reset one first.
        actions: ``(T,)`` actions taken.
        rewards: ``(T,)`` rewards.
        success: the episode ended with ``info["is_success"]`` (y >= y_goal).
        failed: it terminated without success (left the rolling plane or rolled back).
        control_dt: seconds per control step.
    """

    obs: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    success: bool
    failed: bool
    control_dt: float

    @property
    def steps(self) -> int:
        return len(self.actions)

    @property
    def seconds(self) -> float:
        return self.steps * self.control_dt

    @property
    def distance(self) -> float:
        """Final y minus start y (m)."""
        return float(self.obs[-1, 1] - self.obs[0, 1])

    @property
    def faces(self) -> int:
        """Net quarter turns forward (towards +y) at the end of the episode."""
        return int(face_turns(self.obs[:, 3])[-1])


def rollout(env: gym.Env, controller: Controller, seed: int | None = None) -> Rollout:
    """Run ``controller`` on ``env`` from ``env.reset(seed=seed)`` until the episode ends."""
    obs, _ = env.reset(seed=seed)
    controller.reset()
    observations, actions, rewards = [obs], [], []
    while True:
        a = controller(obs)
        obs, reward, terminated, truncated, info = env.step(a)
        observations.append(obs)
        actions.append(a)
        rewards.append(reward)
        if terminated or truncated:
            break
    success = bool(info["is_success"])
    return Rollout(
        obs=np.asarray(observations, np.float64),
        actions=np.asarray(actions, np.int64),
        rewards=np.asarray(rewards, np.float64),
        success=success,
        failed=bool(terminated) and not success,
        control_dt=float(env.unwrapped.n_substeps * env.unwrapped.model.opt.timestep),
    )


def face_turns(phi: np.ndarray) -> np.ndarray:
    """Quarter turns forward so far, ``(T,)`` ints, from roll angles ``phi`` (rad, ``(T,)``).

    A tip towards +y turns phi by -pi/2 (the env spec); ``phi`` is wrapped to [0, 2 pi),
    so it is unwrapped first. Rounds to the nearest face, so mid-tip angles count as
    the face the cube is closer to.
    """
    turned = -(np.unwrap(np.asarray(phi, np.float64)) - float(phi[0]))
    return np.rint(turned / (math.pi / 2)).astype(np.int64)


__all__ = [
    "BRAKE_SPEED",
    "BRAKE_STEPS",
    "Controller",
    "PeriodicController",
    "Rollout",
    "ThresholdController",
    "face_turns",
    "rollout",
]

"""A Cubli policy against the scripted controller (experiment B's yardstick).

Both roll on the same trials (env seeds from :func:`learning.evaluation.harness.trial_seeds`).
Per policy: the share of greedy episodes that reach ``y_goal`` and, over those,
the mean time to get there (s, steps x control period, so envs with another
``control_dt`` compare fairly). The yardstick is
:class:`sim.cubli.scripted.ThresholdController` on the env with its thesis
defaults (the finest control period, 0.05 s); ``speed_ratio`` = the scripted
time / the policy's time (1 = as fast, the target asks >= 0.8).
:func:`margin` measures the scripted figures of the env spec and :func:`compare_checkpoints`
puts checkpoints beside the controller (``mjpath results cubli``).
:func:`faces_forward` counts what a policy that never reaches ``y_goal`` still does:
the faces it tips forward in an episode (the thesis' "some complete turns").
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from learning.env_ids import make_env
from learning.evaluation.harness import Policy, QPolicy, run_trials, trial_seeds
from learning.experiments.checkpoint_file import CheckpointError
from sim.cubli.physics import BRAKE, CUBE_EDGE
from sim.cubli.scripted import Controller, PeriodicController, ThresholdController, rollout

CUBLI = "mjpath/Cubli-v0"


class ControllerPolicy:
    """A :mod:`sim.cubli.scripted` controller per env slot, as an evaluation policy."""

    def __init__(
        self, make: type[Controller] = ThresholdController, name: str = "scripted"
    ) -> None:
        self.make, self.name = make, name
        self.slots: dict[int, Controller] = {}

    def reset(self, slot: int, env: gym.Env, obs: np.ndarray, info: dict[str, Any]) -> None:
        self.slots[slot] = self.make()
        self.slots[slot].reset()

    def act(self, obs: np.ndarray, slots: np.ndarray) -> np.ndarray:
        return np.array([self.slots[s](o) for s, o in zip(slots, obs, strict=True)], np.int64)


@dataclass(frozen=True)
class RollReport:
    """Greedy rollouts of one policy: ``trials`` x ``repeats`` episodes."""

    policy: str
    env_kwargs: dict[str, Any]
    episodes: int
    reach_rate: float  #: share of episodes that reached y_goal
    reach_rate_per_repeat: list[float]
    mean_time_s: float  #: mean time to y_goal over the episodes that reached it (nan if none)
    mean_steps: float  #: the same in control steps
    control_dt: float
    faces: list[int]  #: net faces tipped forward in each episode (:func:`faces_forward`)


def control_period(env_kwargs: Mapping[str, Any] | None = None) -> float:
    """Seconds per control step of the Cubli env built with ``env_kwargs``."""
    env = make_env(CUBLI, env_kwargs)
    base = env.unwrapped
    dt = float(base.n_substeps * base.model.opt.timestep)
    env.close()
    return dt


def roll(
    policy: Policy,
    env_kwargs: Mapping[str, Any] | None = None,
    *,
    trials: int = 100,
    repeats: int = 3,
    seed: int = 0,
) -> RollReport:
    """Reach rate and time to y_goal of ``policy`` on ``repeats`` x ``trials`` seeded episodes."""
    dt = control_period(env_kwargs)
    rates, steps, faces = [], [], []
    for r in range(repeats):
        results = run_trials(CUBLI, policy, trial_seeds(seed, r, trials), env_kwargs=env_kwargs,
                             record_waypoints=True)  # fmt: skip
        rates.append(float(np.mean([t.found for t in results])))
        steps += [t.steps for t in results if t.found]
        # a face turn moves the cube one edge along y (tests/test_cubli.py)
        faces += [round((t.waypoints[-1][1] - t.waypoints[0][1]) / CUBE_EDGE) for t in results]
    mean_steps = float(np.mean(steps)) if steps else math.nan
    return RollReport(policy.name, dict(env_kwargs or {}), trials * repeats, float(np.mean(rates)),
                      rates, mean_steps * dt, mean_steps, dt, faces)  # fmt: skip


def compare_to_scripted(
    policy: Policy,
    env_kwargs: Mapping[str, Any] | None = None,
    *,
    trials: int = 100,
    repeats: int = 3,
    seed: int = 0,
    scripted: RollReport | None = None,
) -> dict[str, Any]:
    """``policy`` on its env and the scripted controller on the thesis env, same trials.

    ``scripted``: the controller's report from an earlier call with the same trials
    (it is rolled again when None). Returns a JSON-ready dict: both
    :class:`RollReport` s and ``speed_ratio``.
    """
    learned = roll(policy, env_kwargs, trials=trials, repeats=repeats, seed=seed)
    if scripted is None:
        scripted = roll(ControllerPolicy(), None, trials=trials, repeats=repeats, seed=seed)
    elif scripted.episodes != trials * repeats:
        raise ValueError(f"scripted: {scripted.episodes} episodes, not {trials} x {repeats}")
    return {
        "policy": asdict(learned),
        "scripted": asdict(scripted),
        "speed_ratio": scripted.mean_time_s / learned.mean_time_s,
    }


def faces_forward(
    policy: Policy, env_kwargs: Mapping[str, Any] | None = None, *, trials: int = 100, seed: int = 0
) -> np.ndarray:
    """Net faces tipped forward in each of ``trials`` greedy episodes, ``(trials,)`` ints.

    Counted from the cube's travel (``info["position"]``): a face turn moves it one edge
    along y (``CUBE_EDGE``, 0.15 m), so faces = round((y_end - y_start) / edge), negative
    for a cube that rolled back. The episodes of :func:`roll`'s first repeat, which
    reports the same counts as ``RollReport.faces``.
    """
    return np.asarray(roll(policy, env_kwargs, trials=trials, repeats=1, seed=seed).faces, np.int64)


__all__ = [
    "ControllerPolicy",
    "RollReport",
    "compare_to_scripted",
    "control_period",
    "faces_forward",
    "roll",
]


def margin(seeds: int, sweep_seeds: int, spins: range, brakes: range) -> dict:
    """The scripted controller on the thesis task: reach rate, steps and seconds to y_goal over
    ``seeds`` episodes, the brake period, faces per second, the distance at the step limit;
    and the open-loop cycle over ``spins`` x ``brakes`` (steps each) on ``sweep_seeds`` episodes."""
    env = gym.make(CUBLI)
    rolls = [rollout(env, ThresholdController(), seed=s) for s in range(seeds)]
    reached = [r for r in rolls if r.success]
    steps = [r.steps for r in reached]
    periods = np.concatenate([np.diff(np.flatnonzero(r.actions == BRAKE)) for r in rolls])
    dt = rolls[0].control_dt
    long = rollout(gym.make(CUBLI, y_goal=1e3), ThresholdController(), seed=0)
    sweep = []
    for spin in spins:
        for brake in brakes:
            rs = [rollout(env, PeriodicController(spin, brake), seed=s) for s in range(sweep_seeds)]
            ok = [r.steps for r in rs if r.success]
            sweep.append({"spin": spin, "brake": brake, "period": spin + brake,
                          "reach_rate": len(ok) / sweep_seeds, "max_steps": max(ok) if ok else None})  # fmt: skip
    reliable = [row for row in sweep if row["reach_rate"] == 1.0]
    fastest = min(reliable, key=lambda row: (row["max_steps"], row["period"])) if reliable else None
    return {
        "seeds": seeds,
        "sweep_seeds": sweep_seeds,
        "control_dt_s": dt,
        "reach_rate": len(reached) / seeds,
        "steps_to_goal": [min(steps), float(np.mean(steps)), max(steps)] if steps else None,
        "time_to_goal_s": float(np.mean([r.seconds for r in reached])) if reached else None,
        "brake_period_steps": sorted({int(p) for p in periods}),
        "faces_per_s": 1.0 / (float(np.median(periods)) * dt),
        "at_step_limit": {"steps": long.steps, "faces": long.faces, "distance_m": long.distance},
        "open_loop_sweep": sweep,
        "open_loop_fastest_reliable": fastest,
    }


def compare_checkpoints(paths: list, trials: int, repeats: int, seed: int) -> dict:
    """Each Cubli checkpoint's greedy policy against the scripted controller on the same
    ``repeats`` x ``trials`` episodes, with the faces it tips forward in them.

    Every checkpoint is loaded first, so a bad one fails before any rollout.

    Raises:
        CheckpointError: an unusable checkpoint, or one of another env.
    """
    policies = []
    for path in paths:
        try:
            policy, payload = QPolicy.from_checkpoint(str(path))
        except (ValueError, KeyError) as exc:
            raise CheckpointError(f"{path}: {exc}") from None
        if payload["env_id"] != CUBLI:
            raise CheckpointError(f"{path} is a {payload['env_id']} policy, not {CUBLI}")
        policies.append((path, policy, payload["env_kwargs"]))
    spec = {"trials": trials, "repeats": repeats, "seed": seed}
    scripted = roll(ControllerPolicy(), None, **spec)
    out: dict = {"checkpoints": []}
    for path, policy, env_kwargs in policies:
        row = compare_to_scripted(policy, env_kwargs, **spec, scripted=scripted)
        faces = np.asarray(row["policy"]["faces"])  # the same episodes' travel
        row["faces_forward"] = {"mean": float(faces.mean()), "max": int(faces.max()),
                                "episodes_with_a_face": float(np.mean(faces > 0)),
                                "counts": np.bincount(faces - faces.min()).tolist(),
                                "min": int(faces.min())}  # fmt: skip
        out["checkpoints"].append({"checkpoint": str(path), **row})
    return out

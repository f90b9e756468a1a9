"""Named DQN configurations: the thesis' tables and our tuned ones.

Thesis presets take alpha, gamma, eps_max, eps_min, eps_decay, delta and the episode
budgets from chapter 3 (tables 3.5, 3.9, 3.12; section texts for the budgets and
step limits) and the network widths from tables 3.4 and 3.8 (with a linear head,
see :mod:`learning.networks`). Where the thesis is silent we chose, for every
thesis preset alike:

* vanilla DQN target (no Double DQN), Huber loss (the thesis writes the squared
  error of eq. 2.5; Huber is the clipped-gradient form Mnih et al. 2015 use);
* batch 64, replay 50 000 transitions, 1 000 steps before learning, hard target
  copy every 1 000 env steps, gradient-norm clip 10 (Keras-era DQN defaults);
* 4 envs stepped together with one gradient step per vector step, i.e. one update
  per 4 transitions (the Nature-DQN ratio); the per-episode epsilon decay counts
  episodes over all envs, so the schedule per episode is the thesis' one;
* Experiment A: no network is given; we use table 3.8's 64-64. Experiment B: no
  hyper-parameters are given; we use table 3.9's and the ~2000 episodes of fig. 3.3.
* D4: the thesis gives no step limit; "executed in the same way as the previous
  one" (D3), so 300.

``best-*`` presets are ours: Double DQN, dueling head, n-step returns, linear
exploration, wider nets, more envs, and the envs' ``obs_mode="relative"`` /
``reward_mode="progress"`` / ``observe_blocked`` (UavGrid) / ``observe_joints`` (ArmReach)
options where they help (numbers in RESULTS.md).
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from learning.dqn_config import (
    DQNConfig,
    EpsilonSchedule,
    ProgressPotential,
    config_from_dict,
    config_to_dict,
)


@dataclass(frozen=True)
class Preset:
    """A named configuration with where it comes from.

    Attributes:
        name: preset id (``thesis-d1``, ``best-d4``, ...).
        config: the full DQN configuration (env id and kwargs included).
        source: "thesis table 3.9", "ours", ...
        thesis_result: the figure the thesis reports for this setting (for RESULTS.md).
    """

    name: str
    config: DQNConfig
    source: str
    thesis_result: str = ""
    notes: str = ""


_THESIS_COMMON = dict(
    double_dqn=False,
    batch_size=64,
    buffer_size=50_000,
    learning_starts=1_000,
    target_update_interval=1_000,
    max_grad_norm=10.0,
    num_envs=4,
    train_freq=1,
    gradient_steps=1,
    epsilon_schedule=EpsilonSchedule.MULTIPLICATIVE,
    total_steps=None,
)


def _thesis(
    env_id: str, episodes: int, env_kwargs: Mapping[str, Any] | None = None, **values
) -> DQNConfig:
    return DQNConfig(
        env_id=env_id,
        env_kwargs=dict(env_kwargs or {}),
        total_episodes=episodes,
        **{**_THESIS_COMMON, **values},
    )


_D_THESIS = dict(
    hidden=(64, 64),
    learning_rate=1e-3,
    gamma=0.99,
    epsilon_start=1.0,
    epsilon_end=0.01,
    epsilon_decay=0.9995,
)  # table 3.9
_C_THESIS = dict(hidden=(64, 64, 32), learning_rate=1e-3, epsilon_end=0.01, epsilon_decay=0.9995)

#: Our common recipe for the navigation tasks (tuned on D4, see RESULTS.md).
_BEST_NAV = dict(
    hidden=(256, 256),
    dueling=True,
    double_dqn=True,
    n_step=3,
    gamma=0.97,
    learning_rate=5e-4,
    batch_size=256,
    buffer_size=200_000,
    learning_starts=5_000,
    num_envs=16,
    train_freq=1,
    gradient_steps=1,
    target_update_interval=2_000,
    epsilon_schedule=EpsilonSchedule.LINEAR,
    epsilon_start=1.0,
    epsilon_end=0.02,
    exploration_fraction=0.4,
    checkpoint_interval=100_000,
    torch_threads=2,
)
#: The UAV lattice tasks (D1-D4) on top of that: geodesic progress instead of the env's
#: Euclidean one, a short horizon (gamma 0.8: with a geodesic potential the shaped
#: reward alone points along a shortest path, and the action gaps are ~3x those of
#: gamma 0.97), and mirror/relabel augmentation of replayed transitions
#: (learning.shaping, learning.symmetry; measurements in RESULTS.md).
#: Batch 512 at lr 1e-3 with 24 envs (one update per 24 transitions) and an averaged
#: policy (policy_ema) lifted D4 T2 from ~96-97 % to ~98 % found at the same 300k steps.
#: D3 and D4 also observe the six refused-move flags (``observe_blocked``): collisions
#: fall to ~0; 2 torch threads (best-nav) pay for D4's 560k steps in ~2 minutes.
_BEST_UAV = dict(
    _BEST_NAV,
    gamma=0.8,
    progress_potential=ProgressPotential.GEODESIC,
    symmetry_augmentation=True,
    batch_size=512,
    learning_rate=1e-3,
    num_envs=24,
    policy_ema=0.005,
)
# collision_penalty 1.0 (env default 0.1): on D4 T2, seed 0, 1000 trials, collisions were 3.9 %
# (penalty 0.1, 150k steps) and 0.6 % (penalty 1.0, 300k steps) at ~92 % found (RESULTS.md notes)
_NAV_KWARGS = dict(obs_mode="relative", reward_mode="progress", collision_penalty=1.0)

PRESETS: dict[str, Preset] = {
    p.name: p
    for p in [
        Preset(
            "thesis-a",
            _thesis(
                "mjpath/CartPole-v0",
                150,
                hidden=(64, 64),
                learning_rate=1e-3,
                gamma=0.95,
                epsilon_start=1.0,
                epsilon_end=0.01,
                epsilon_decay=0.95,
            ),
            "thesis 3.1 (text)",
            "average reward 195 after ~100 episodes",
        ),
        Preset(
            "thesis-b",
            _thesis("mjpath/Cubli-v0", 2000, **_D_THESIS),
            "thesis 3.2 (none given; table 3.9 values)",
            "some complete turns in phi after ~2000 episodes",
        ),
        Preset(
            "thesis-c-t1",
            _thesis(
                "mjpath/ArmReach-v0",
                5000,
                {"delta": 0.01},
                gamma=0.2,
                epsilon_start=0.7,
                **_C_THESIS,
            ),
            "thesis table 3.5 T1",
            "reaches sigma",
        ),
        Preset(
            "thesis-c-t2",
            _thesis(
                "mjpath/ArmReach-v0",
                5000,
                {"delta": 0.01},
                gamma=0.9,
                epsilon_start=0.5,
                **_C_THESIS,
            ),
            "thesis table 3.5 T2",
            "reaches sigma",
        ),
        Preset(
            "thesis-c-t3",
            _thesis(
                "mjpath/ArmReach-v0",
                5000,
                {"delta": 0.05},
                gamma=0.95,
                epsilon_start=0.5,
                **_C_THESIS,
            ),
            "thesis table 3.5 T3",
            "reaches sigma in each episode (best of three)",
        ),
        Preset(
            "thesis-d1",
            _thesis("mjpath/UavGrid-D1-v0", 2000, {"max_steps": 100}, **_D_THESIS),
            "thesis table 3.9",
            "path found; final average reward 3.94, 2 min 34 s",
        ),
        Preset(
            "thesis-d2",
            _thesis("mjpath/UavGrid-D2-v0", 3000, {"max_steps": 300}, **_D_THESIS),
            "thesis table 3.9",
            "path found; final average reward -36.72, 31 min 20 s",
        ),
        Preset(
            "thesis-d3",
            _thesis("mjpath/UavGrid-D3-v0", 3000, {"max_steps": 300}, **_D_THESIS),
            "thesis table 3.9",
            "path found; final average reward -55.76, 2 h 37 min",
        ),
        Preset(
            "thesis-d4-t1",
            _thesis("mjpath/UavGrid-D4-v0", 3000, {"delta": 0.1, "max_steps": 300}, **_D_THESIS),
            "thesis table 3.12 T1",
            "81 % found, 16.1 % collisions",
        ),
        Preset(
            "thesis-d4-t2",
            _thesis(
                "mjpath/UavGrid-D4-v0",
                3000,
                {"delta": 0.5, "max_steps": 300},
                **{
                    **_D_THESIS,
                    "learning_rate": 2e-3,
                    "gamma": 0.95,
                    "epsilon_start": 0.5,
                    "epsilon_decay": 0.9975,
                },
            ),
            "thesis table 3.12 T2",
            "94.2 % found, 8.5 % collisions, 7 min 14 s",
        ),
        # --- ours ---------------------------------------------------------------------
        Preset(
            "best-a",
            DQNConfig(
                env_id="mjpath/CartPole-v0",
                total_steps=None,
                total_episodes=150,
                hidden=(128, 128),
                double_dqn=True,
                gamma=0.99,
                learning_rate=1e-3,
                batch_size=128,
                buffer_size=50_000,
                learning_starts=1_000,
                num_envs=1,
                train_freq=1,
                # the budget counts episodes, not seconds: 4 updates per step, 3-step
                # returns and a faster target copy took seed 0 from a greedy mean of 73
                # to 200 (the cap) after 150 episodes (RESULTS.md)
                gradient_steps=4,
                n_step=3,
                target_update_interval=250,
                epsilon_schedule=EpsilonSchedule.MULTIPLICATIVE,
                epsilon_decay=0.95,
                epsilon_end=0.01,
            ),
            "ours",
        ),
        Preset(
            "best-b",
            DQNConfig(
                env_id="mjpath/Cubli-v0",
                # the thesis task and reward; the policy also sees the servo set point and phi
                # folded onto one face (env options). Seed 0, 100 greedy episodes, time to
                # y_goal (the scripted controller: 11.3 s): thesis obs 14.2 s, + set point
                # 14.5 s, + folded phi 12.0 s. Seed 1 of that never tipped (it rocked ccw, as
                # the thesis' agent did); the wheel potential (shaping_gamma = gamma) fixed it
                # (RESULTS.md, B)
                env_kwargs={
                    "observe_set_point": True,
                    "observe_tip": True,
                    "observe_y": False,
                    "w_wheel": 1.0,
                    "shaping_gamma": 0.97,
                },
                total_steps=150_000,
                hidden=(128, 128),
                dueling=True,
                double_dqn=True,
                n_step=3,
                gamma=0.97,
                learning_rate=5e-4,
                batch_size=128,
                buffer_size=100_000,
                learning_starts=5_000,
                num_envs=8,
                train_freq=1,
                gradient_steps=1,
                target_update_interval=2_000,
                epsilon_schedule=EpsilonSchedule.LINEAR,
                epsilon_start=1.0,
                epsilon_end=0.02,
                exploration_fraction=0.3,
                checkpoint_interval=1_000_000,
                torch_threads=1,
            ),
            "ours",
        ),
        Preset(
            "best-c",
            DQNConfig(
                env_id="mjpath/ArmReach-v0",
                # the thesis' observation has no joint angles (see sim.envs.arm_reach); seed 0,
                # 1000 greedy goals: 56.4 % thesis obs, 75.4 % + joints, 91.1 % + progress
                # reward, 96.7 % + the goal offset in steps and the UAV learner, 99.3 % + the
                # joint-lattice geodesic progress at gamma 0.5 (0.8: 99.1 %; RESULTS.md)
                env_kwargs={
                    "delta": 0.05,
                    "observe_joints": True,
                    "observe_offset": True,
                    "reward_mode": "progress",
                },
                total_steps=300_000,
                **{**_BEST_UAV, "gamma": 0.5, "symmetry_augmentation": False},
            ),
            "ours",
        ),
        Preset(
            "best-d1",
            DQNConfig(
                env_id="mjpath/UavGrid-D1-v0",
                env_kwargs=dict(_NAV_KWARGS),
                total_steps=30_000,
                **{**_BEST_UAV, "learning_starts": 2_000, "hidden": (128, 128)},
            ),
            "ours",
        ),
        Preset(
            "best-d2",
            DQNConfig(
                env_id="mjpath/UavGrid-D2-v0",
                env_kwargs=dict(_NAV_KWARGS),
                total_steps=200_000,
                **_BEST_UAV,
            ),
            "ours",
        ),
        Preset(
            "best-d3",
            DQNConfig(
                env_id="mjpath/UavGrid-D3-v0",
                env_kwargs={**_NAV_KWARGS, "observe_blocked": True},
                total_steps=300_000,
                **_BEST_UAV,
            ),
            "ours",
        ),
        Preset(
            "best-d4",
            DQNConfig(
                env_id="mjpath/UavGrid-D4-v0",
                # layout_episodes 4: a new layout every 4th episode cuts a reset from 0.52 to
                # 0.18 ms (400k: 98.7 % found with reuse, 98.6 % without; seed 0); with
                # learning.td_step's cheaper update that buys 560k steps in ~110 s (RESULTS.md)
                env_kwargs={
                    **_NAV_KWARGS,
                    "delta": 0.5,
                    "max_steps": 100,
                    "observe_blocked": True,
                    "layout_episodes": 4,
                },
                total_steps=560_000,
                # gamma 0.5: 98.6 / 98.9 % found against 0.8's 98.1 / 98.7 % (seed 0, two
                # trial sets; RESULTS.md tuning notes)
                **{**_BEST_UAV, "gamma": 0.5},
            ),
            "ours",
        ),
        Preset(
            "best-d4-t1",
            DQNConfig(
                env_id="mjpath/UavGrid-D4-v0",
                env_kwargs={**_NAV_KWARGS, "delta": 0.1, "max_steps": 300, "observe_blocked": True},
                # 400k steps: 96.3 % found; 800k: 98.3 % (seed 0, 3 x 1000; RESULTS.md)
                total_steps=800_000,
                **_BEST_UAV,
            ),
            "ours",
        ),
    ]
}


def get_preset(name: str) -> Preset:
    """The preset called ``name``; a ValueError lists the known names otherwise."""
    try:
        return PRESETS[name]
    except KeyError:
        raise ValueError(f"unknown preset {name!r}; known: {', '.join(PRESETS)}") from None


def _parse_value(text: str) -> Any:
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def apply_overrides(cfg: DQNConfig, overrides: Sequence[str]) -> DQNConfig:
    """``cfg`` with ``key=value`` overrides; values are JSON (strings may be bare).

    ``env_kwargs.NAME=value`` sets one env keyword. Unknown keys are a ValueError.
    """
    raw = config_to_dict(cfg)
    names = {f.name for f in dataclasses.fields(DQNConfig)}
    for item in overrides:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ValueError(f"--set expects key=value, got {item!r}")
        value = _parse_value(text)
        if key.startswith("env_kwargs."):
            raw["env_kwargs"] = {**raw["env_kwargs"], key.split(".", 1)[1]: value}
        elif key in names:
            raw[key] = value
        else:
            raise ValueError(f"unknown config key {key!r}; known: {', '.join(sorted(names))}")
    return config_from_dict(raw)


def preset_table() -> list[dict[str, Any]]:
    """One row per preset with the values RESULTS.md and the report list."""
    rows = []
    for p in PRESETS.values():
        c = p.config
        rows.append(
            {
                "preset": p.name,
                "env": c.env_id,
                "env_kwargs": dict(c.env_kwargs),
                "source": p.source,
                "alpha": c.learning_rate,
                "gamma": c.gamma,
                "eps": f"{c.epsilon_start}->{c.epsilon_end}",
                "decay": c.epsilon_decay
                if c.epsilon_schedule == EpsilonSchedule.MULTIPLICATIVE
                else f"linear {c.exploration_fraction}",
                "budget": f"{c.total_episodes} ep"
                if c.total_episodes
                else f"{c.total_steps} steps",
                "net": "x".join(map(str, c.hidden)) + (" dueling" if c.dueling else ""),
                "double": c.double_dqn,
                "n_step": c.n_step,
                "envs": c.num_envs,
            }
        )
    return rows


__all__ = ["PRESETS", "Preset", "apply_overrides", "get_preset", "preset_table"]

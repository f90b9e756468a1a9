"""Named DQN configurations: the thesis' tables and our tuned ones.

Thesis presets take alpha, gamma, eps_max, eps_min, eps_decay, delta and the episode
budgets from chapter 3 (tables 3.5, 3.9, 3.12; section texts for the budgets and
step limits) and the network widths from tables 3.4 and 3.8 (with a linear head,
see :mod:`learning.dqn.networks`). Where the thesis is silent we chose, for every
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

import json
from collections.abc import Mapping, Sequence
from typing import Any

from learning.dqn.config import (
    DQNConfig,
    EpsilonSchedule,
    Preset,
    config_from_dict,
    config_to_dict,
)
from learning.dqn.presets_tuned import TUNED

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
        *TUNED,
    ]
}


#: What ``mjpath train --help`` lists, per experiment: the thesis' presets, then the one to
#: pick (``best-d4`` beside ``best-d4-margin``: the default and the demo's, half the time).
FRONT: dict[str, tuple[str, ...]] = {
    "A  CartPole": ("thesis-a", "best-a"),
    "B  Cubli": ("thesis-b", "best-b"),
    "C  ArmReach": ("thesis-c-t1", "thesis-c-t2", "thesis-c-t3", "best-c"),
    "C  among boxes": ("best-c-boxes-refusal",),
    "D1 UAV 0.5 m": ("thesis-d1", "best-d1"),
    "D2 UAV 2 m": ("thesis-d2", "best-d2"),
    "D3 UAV one box": ("thesis-d3", "best-d3"),
    "D4 T2 delta 0.5": ("thesis-d4-t2", "best-d4-margin", "best-d4"),
    "D4 T1 delta 0.1": ("thesis-d4-t1", "best-d4-t1-margin"),
}
#: The research's steps, superseded: name -> (the preset that replaced it, what the step was).
#: ``--preset NAME`` still trains each with its config unchanged (checkpoints and published
#: figures name them); ``mjpath train --experimental`` lists them.
EXPERIMENTAL: dict[str, tuple[str, str]] = {
    "best-c-boxes": ("best-c-boxes-refusal", "best-c among boxes: bump flags, box potential"),
    "best-c-boxes-swept": ("best-c-boxes-refusal", "+ the swept step rule, 5 mm of room"),
    "best-c-boxes-swept-repair": ("best-c-boxes-refusal", "+ the potential repaired for that rule"),
    "best-c-boxes-last-move": ("best-c-boxes-refusal", "+ the previous action observed"),
    "best-c-boxes-memory": ("best-c-boxes-refusal", "+ acting with the episode memory"),
    "best-d4-t1": ("best-d4-t1-margin", "D4 T1 without the expert margin loss"),
}


def front_listing() -> str:
    """The preset lines of ``mjpath train --help``: one line per experiment."""
    width = max(map(len, FRONT))
    return "\n".join(f"  {exp:<{width}}  {', '.join(names)}" for exp, names in FRONT.items())


def experimental_listing() -> str:
    """The superseded presets, one a line: name, what replaced it, where it came from."""
    width = max(map(len, EXPERIMENTAL))
    return "\n".join(
        f"  {name:<{width}}  {EXPERIMENTAL[name][1]} (-> {EXPERIMENTAL[name][0]})"
        for name in PRESETS
        if name in EXPERIMENTAL
    )


def get_preset(name: str) -> Preset:
    """The preset called ``name``; a ValueError lists the known names otherwise."""
    try:
        return PRESETS[name]
    except KeyError:
        front = ", ".join(n for names in FRONT.values() for n in names)
        raise ValueError(
            f"unknown preset {name!r}; known: {front} (and the superseded ones of "
            "mjpath train --experimental)"
        ) from None


def _parse_value(text: str) -> Any:
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def apply_overrides(cfg: DQNConfig, overrides: Sequence[str]) -> DQNConfig:
    """``cfg`` with ``key=value`` overrides; values are JSON (strings may be bare).

    ``env_kwargs.NAME=value`` sets one env keyword. Unknown keys are a ValueError.
    """
    return config_from_dict(set_fields(config_to_dict(cfg), overrides))


def set_fields(raw: dict[str, Any], overrides: Sequence[str]) -> dict[str, Any]:
    """A config's JSON form with ``--set key=value`` overrides applied (any learner's config:
    the keys it has are the fields; ``env_kwargs.NAME=value`` sets one env keyword)."""
    raw = {**raw, "env_kwargs": dict(raw.get("env_kwargs", {}))}
    names = set(raw)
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
    return raw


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


__all__ = [
    "EXPERIMENTAL",
    "FRONT",
    "PRESETS",
    "Preset",
    "apply_overrides",
    "experimental_listing",
    "front_listing",
    "get_preset",
    "preset_table",
]

"""PQN's presets: one per UavGrid task of the thesis (D1-D4, T1), ``--algo pqn --preset NAME``.

Each row's figures and the command that measured them are in RESULTS.md's first table
(``docs/results/pqn.md`` has the tuning). The env kwargs are the DQN's for the same task
(:mod:`learning.dqn.presets_tuned`), so the two learners are scored on the same envs.
"""

from __future__ import annotations

from learning.dqn.presets_tuned import BEST_D4_KWARGS, BEST_D4_T1_KWARGS, NAV_KWARGS
from learning.pqn.config import PQNConfig

#: what every PQN preset shares (defaults of PQNConfig otherwise)
_BASE = dict(num_envs=128, rollout_steps=16, hidden=(256, 256))
#: pqn-d4's recipe (the comment above its row), which pqn-t1 shares
_D4_RECIPE = dict(_BASE, num_envs=256, minibatches=8, hidden=(512, 512),
                  exploration_fraction=0.25, epsilon_end=0.01, expert_margin_weight=3.0,
                  policy_ema=0.003, episode_memory=True)  # fmt: skip

#: Measured on seed 3 (never tuned on), 3 x 1000 trials of eval seed 2024, 2026-12-23, 2 cores:
#: pqn-d1 100.0 % found in 4 s of training, pqn-d2 99.9 % in 12 s, pqn-d3 99.8 % (0.1 %
#: collisions) in 82 s; pqn-d4 and pqn-t1 on seeds 3-5 (greedy 99.1-99.2 % and 98.6-98.9 %,
#: in 47-52 s and 206-261 s): docs/results/pqn.md.
PQN_PRESETS: dict[str, PQNConfig] = {
    "pqn-d1": PQNConfig(env_id="mjpath/UavGrid-D1-v0", env_kwargs=dict(NAV_KWARGS),
                        total_steps=100_000, **_BASE),
    "pqn-d2": PQNConfig(env_id="mjpath/UavGrid-D2-v0", env_kwargs=dict(NAV_KWARGS),
                        total_steps=300_000, **_BASE),
    "pqn-d3": PQNConfig(env_id="mjpath/UavGrid-D3-v0",
                        env_kwargs={**NAV_KWARGS, "observe_blocked": True},
                        total_steps=1_000_000, expert_margin_weight=1.0, checkpoint_interval=500_000,
                        **{**_BASE, "num_envs": 256, "minibatches": 8}),
    # tuned on seed 0 (eval seed 2024, 1 x 1000): 2M steps 98.9 %; + the expert margin 98.7 %;
    # + 8 minibatches 99.0 %; + 256 envs 99.0 % (docs/results/pqn.md); then on seeds 0-2
    # (eval seed 77, greedy, scored every 100k steps): epsilon to 0.01 over the first quarter
    # and 1.5M steps reach 99 % on 3 of 3 seeds at 0.9-1.3M steps, the 2M schedule above on
    # 1 of 3 (at 1.6M)
    # + the averaged policy (policy_ema 0.003, about 85k steps' memory; 0.002-0.01 tried): its
    # greedy score over the last 0.4M steps is 99.21 % on seeds 0-2, against 98.72 % without;
    # + hidden 512 x 512: 99.4 % over the last 0.4M steps, 99 % first at 0.7-0.8M steps, so
    # the budget is 1.2M (99 % first at 0.8-0.9M, 99.3-99.7 % at the end; 1M: 98.9-99.1 %);
    # + the margin's weight 3 (1 before): 99 % first at 0.72M on each seed, the same 99.3 %
    # over the last 0.4M (weight 10, seed 0: 98.9 % at the end; a 0.8M budget: 98.7-99.4 %).
    # The saved policy acts with the episode memory (learning.dqn.episode_memory; training
    # unchanged): the greedy policy's failures are loops between a few waypoints
    # (docs/results/pqn.md, "The width and the average")
    "pqn-d4": PQNConfig(env_id="mjpath/UavGrid-D4-v0", env_kwargs=dict(BEST_D4_KWARGS),
                        total_steps=1_200_000, checkpoint_interval=400_000, **_D4_RECIPE),
    # _D4_RECIPE on the finer lattice (was PQN's defaults: 97.4 % greedy on seed 3);
    # seed 0, eval seed 77, greedy: 96.5 % at 1M steps, 97.5 % at 1.5M, 98.3 % at 3M
    "pqn-t1": PQNConfig(env_id="mjpath/UavGrid-D4-v0", env_kwargs=dict(BEST_D4_T1_KWARGS),
                        total_steps=3_000_000, checkpoint_interval=500_000, **_D4_RECIPE),
    # the RL row of the fly-by-sensing table (mjpath sensing): the quadrotor in the
    # medium-density, 2 m/s cell of mjpath/UavClutter-v0, rays, goal and velocity only
    "pqn-clutter": PQNConfig(env_id="mjpath/UavClutter-v0",
                             env_kwargs={"vehicle": "quadrotor", "density": "medium", "wind": 2.0},
                             total_steps=400_000, num_envs=32, rollout_steps=16, minibatches=4,
                             hidden=(256, 256), gamma=0.97, checkpoint_interval=100_000,
                             torch_threads=1),
}  # fmt: skip


def get_pqn_preset(name: str) -> PQNConfig:
    """The preset ``name``; ValueError listing the known ones otherwise."""
    if name not in PQN_PRESETS:
        raise ValueError(f"unknown PQN preset {name!r}; known: {', '.join(PQN_PRESETS)}")
    return PQN_PRESETS[name]

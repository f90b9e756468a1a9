"""Our tuned presets (``best-*``): the thesis' experiments with the settings that beat it.

Each preset says where it comes from and what was measured with it (RESULTS.md
has the rows and the tuning notes); :mod:`learning.dqn.presets` holds the thesis'
own tables and the registry both feed.
"""

from __future__ import annotations

from learning.dqn.config import DQNConfig, EpsilonSchedule, Preset, ProgressPotential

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
#: (learning.dqn.shaping, learning.dqn.symmetry; measurements in RESULTS.md).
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
NAV_KWARGS = dict(obs_mode="relative", reward_mode="progress", collision_penalty=1.0)
# the arm among boxes: best-c-boxes and best-c-boxes-swept
_C_BOXES_KWARGS = dict(
    delta=0.05, observe_joints=True, observe_offset=True, observe_blocked=True,
    reward_mode="progress", layout_episodes=10,
)  # fmt: skip
#: ... with the swept step rule: 5 mm of room for the servos (best-c-boxes-swept and after)
_C_BOXES_SWEPT_KWARGS = {**_C_BOXES_KWARGS, "swept_clearance": 0.005}
#: ... and the previous action in view (best-c-boxes-last-move and after)
_C_BOXES_LAST_MOVE_KWARGS = {**_C_BOXES_SWEPT_KWARGS, "observe_last_move": True}
_C_BOXES = dict(
    total_steps=800_000, expert_margin_weight=1.0,
    **{**_BEST_UAV, "gamma": 0.5, "symmetry_augmentation": False},
)  # fmt: skip

#: D4 T2 (delta 0.5) as best-d4 trains it: layout_episodes 4 (a new layout every 4th
#: episode) cuts a reset from 0.52 to 0.18 ms (400k: 98.7 % found with reuse, 98.6 %
#: without; seed 0); with learning.dqn.td_step's cheaper update that buys 560k steps in ~110 s
BEST_D4_KWARGS = dict(NAV_KWARGS, delta=0.5, max_steps=100, observe_blocked=True, layout_episodes=4)
#: D4 T1 (delta 0.1) as best-d4-t1 and best-d4-t1-margin train it: 300 steps, the bump flags
BEST_D4_T1_KWARGS = dict(NAV_KWARGS, delta=0.1, max_steps=300, observe_blocked=True)


#: the ``best-*`` presets, in the registry's order
TUNED: list[Preset] = [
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
        "best-c-boxes",
        DQNConfig(
            env_id="mjpath/ArmReachObstacles-v0",
            # best-c among 3 random boxes: the eight refused-move flags
            # (observe_blocked, the arm's bump sensor, as D3/D4's), and the geodesic
            # potential on the bounded box lattice (learning.dqn.shaping); a box layout
            # serves 10 episodes, so that lattice is built once per 10 goals. Seed 0,
            # 1 x 1000 greedy goals at 400k steps: 88.0 % found without the margin loss
            # (every failure a 2-cycle), 95.6 % with it (expert labels from the same
            # potential), 94.0 % with it and 2 updates a step; hence twice the budget
            env_kwargs=dict(_C_BOXES_KWARGS),
            **_C_BOXES,
        ),
        "ours",
    ),
    Preset(
        "best-c-boxes-swept",
        DQNConfig(
            env_id="mjpath/ArmReachObstacles-v0",
            # best-c-boxes with the swept step rule: a move is refused unless its
            # whole straight joint motion keeps 5 mm from every box (the bump sensor and
            # the expert labels follow the same rule), so no accepted move grazes a box
            # between configurations and the servos' tracking error has room; best-c-boxes
            # lost ~3 points of found to such contacts in physics
            env_kwargs=dict(_C_BOXES_SWEPT_KWARGS),
            **_C_BOXES,
        ),
        "ours",
    ),
    Preset(
        "best-c-boxes-swept-repair",
        DQNConfig(
            env_id="mjpath/ArmReachObstacles-v0",
            # best-c-boxes-swept with the repaired potential: its lattice checks end
            # configurations only, so next to boxes its descent was often a move the swept
            # rule refuses (9 % of the states an expert-led walk meets) and the greedy
            # policy 2-cycled there; the repair drops the refused moves where the arm is
            env_kwargs=dict(_C_BOXES_SWEPT_KWARGS),
            **_C_BOXES,
            geodesic_repair=True,
        ),
        "ours",
    ),
    Preset(
        "best-c-boxes-last-move",
        DQNConfig(
            env_id="mjpath/ArmReachObstacles-v0",
            # best-c-boxes-swept-repair with the previous action in the observation: its
            # remaining failures were 2-cycles next to boxes (a move, then its reverse),
            # which a memoryless greedy policy cannot tell apart
            env_kwargs=dict(_C_BOXES_LAST_MOVE_KWARGS),
            **_C_BOXES,
            geodesic_repair=True,
        ),
        "ours",
    ),
    Preset(
        "best-c-boxes-memory",
        DQNConfig(
            env_id="mjpath/ArmReachObstacles-v0",
            # best-c-boxes-last-move, acting with the episode memory (learning.dqn.episode_memory):
            # the same training bit for bit; its greedy policy's failures were loops (2-cycles,
            # longer cycles, a refused move tried again and again) the memory cannot repeat
            env_kwargs=dict(_C_BOXES_LAST_MOVE_KWARGS),
            **_C_BOXES,
            geodesic_repair=True,
            episode_memory=True,
        ),
        "ours",
    ),
    Preset(
        "best-c-boxes-refusal",
        DQNConfig(
            env_id="mjpath/ArmReachObstacles-v0",
            # best-c-boxes-memory with a refused move costing 3 instead of 1: on the geodesic
            # potential a step away from the goal pays -1 too, so a refusal was no worse than
            # one, and the greedy policy's collided trials were a refused move tried again
            env_kwargs={**_C_BOXES_LAST_MOVE_KWARGS, "refused_penalty": 3.0},
            **_C_BOXES,
            geodesic_repair=True,
            episode_memory=True,
        ),
        "ours",
    ),
    Preset(
        "best-d1",
        DQNConfig(
            env_id="mjpath/UavGrid-D1-v0",
            env_kwargs=dict(NAV_KWARGS),
            total_steps=30_000,
            **{**_BEST_UAV, "learning_starts": 2_000, "hidden": (128, 128)},
        ),
        "ours",
    ),
    Preset(
        "best-d2",
        DQNConfig(
            env_id="mjpath/UavGrid-D2-v0",
            env_kwargs=dict(NAV_KWARGS),
            total_steps=200_000,
            **_BEST_UAV,
        ),
        "ours",
    ),
    Preset(
        "best-d3",
        DQNConfig(
            env_id="mjpath/UavGrid-D3-v0",
            env_kwargs={**NAV_KWARGS, "observe_blocked": True},
            total_steps=300_000,
            **_BEST_UAV,
        ),
        "ours",
    ),
    Preset(
        "best-d4",
        DQNConfig(
            env_id="mjpath/UavGrid-D4-v0",
            env_kwargs=dict(BEST_D4_KWARGS),
            total_steps=560_000,
            # gamma 0.5: 98.6 / 98.9 % found against 0.8's 98.1 / 98.7 % (seed 0, two
            # trial sets; RESULTS.md tuning notes)
            **{**_BEST_UAV, "gamma": 0.5},
        ),
        "ours",
    ),
    Preset(
        "best-d4-margin",
        DQNConfig(
            env_id="mjpath/UavGrid-D4-v0",
            env_kwargs=dict(BEST_D4_KWARGS),
            total_steps=560_000,
            # best-d4 + the lattice expert's large-margin loss on every replayed transition
            # (expert_margin_weight, learning.dqn.expert_labels; DQfD's J_E on the agent's own
            # states) and 2 updates per vector step. Eval seed 2024, 3 x 1000 each, 1 torch
            # thread: tuning seeds 0 / 1: 99.2 / 99.4 % found (best-d4 + margin alone:
            # 99.1 / 98.9 %); new seeds 3 / 4 / 5: 99.2 / 99.2 / 99.1 % found,
            # 0.0 % collisions, path ratio 1.002 (docs/results/d4_speed.md; ~300 s on 1 thread)
            **{**_BEST_UAV, "gamma": 0.5, "expert_margin_weight": 1.0, "gradient_steps": 2},
        ),
        "ours",
    ),
    Preset(
        "best-d4-t1",
        DQNConfig(
            env_id="mjpath/UavGrid-D4-v0",
            env_kwargs=dict(BEST_D4_T1_KWARGS),
            # 400k steps: 96.3 % found; 800k: 98.3 % (seed 0, 3 x 1000; RESULTS.md)
            total_steps=800_000,
            **_BEST_UAV,
        ),
        "ours",
    ),
    Preset(
        "best-d4-t1-margin",
        DQNConfig(
            env_id="mjpath/UavGrid-D4-v0",
            env_kwargs=dict(BEST_D4_T1_KWARGS),
            # best-d4-t1 + best-d4-margin's two changes (expert margin weight 1, 2 updates
            # per vector step), untuned on T1: seeds 0 / 1 / 2: 98.7 / 98.2 / 98.0 % found,
            # <= 0.03 % collisions, path ratio 1.002 (3 x 1000, eval seed 2024; 1 torch
            # thread, ~770 s at load ~3; docs/results/d4_speed.md). best-d4-t1: 97.8 +- 0.4 %
            total_steps=800_000,
            **{**_BEST_UAV, "expert_margin_weight": 1.0, "gradient_steps": 2},
        ),
        "ours",
    ),
]

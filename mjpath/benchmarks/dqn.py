"""DQN training throughput: ours vs stable-baselines3's ``DQN``, side by side in one run.

Both train on ``mjpath/UavGrid-D4-v0`` (``best-d4`` env kwargs) with the same
settings: an MLP 256x256 with a linear head (no dueling, no Double DQN, 1-step
targets: SB3's DQN has none of them), batch 256, replay 200 000, 16 envs, one
gradient step per vector step, learning starts at 5 000 steps, hard target copy
every 2 000 steps, one torch thread, no policy averaging (SB3 has none). The figure is env steps per second over the
whole budget (collection + training), and the ratio ours / SB3. A second table
compares our plain list of envs with ``gymnasium.vector.SyncVectorEnv`` for
collection only (random actions), which is why :mod:`learning.dqn` uses the list.

    mjpath bench dqn            # or: python mjpath/benchmarks/dqn.py [--steps N]

SB3 is a benchmark-only dependency (``pip install -e '.[bench]'``); without it the
SB3 column is reported as missing. The machine is shared: compare the ratio.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from typing import Any

import numpy as np
import torch

from learning.dqn import make_env, train
from learning.dqn_config import DQNConfig, ProgressPotential
from learning.presets import get_preset

ENV_ID = "mjpath/UavGrid-D4-v0"


def common_config(steps: int) -> DQNConfig:
    base = get_preset("best-d4").config
    return dataclasses.replace(
        base, total_steps=steps, dueling=False, double_dqn=False, n_step=1, hidden=(256, 256),
        batch_size=256, buffer_size=200_000, num_envs=16, train_freq=1, gradient_steps=1,
        learning_starts=5_000, target_update_interval=2_000, checkpoint_interval=10**9, torch_threads=1,
        progress_potential=ProgressPotential.EUCLIDEAN, symmetry_augmentation=False, random_start_fraction=0.0,
        learning_rate_end=None, policy_ema=0.0,
    )  # fmt: skip


def ours(cfg: DQNConfig) -> float:
    """Env steps/s of :func:`learning.dqn.train` (its wall time includes making the envs)."""
    result = train(cfg)
    return result.steps / result.wall_time


def sb3(cfg: DQNConfig) -> float | None:
    try:
        from stable_baselines3 import DQN
        from stable_baselines3.common.vec_env import DummyVecEnv
    except ImportError:
        return None
    torch.set_num_threads(1)
    venv = DummyVecEnv([lambda: make_env(cfg.env_id, cfg.env_kwargs) for _ in range(cfg.num_envs)])
    model = DQN(
        "MlpPolicy", venv, learning_rate=cfg.learning_rate, buffer_size=cfg.buffer_size,
        learning_starts=cfg.learning_starts, batch_size=cfg.batch_size, tau=1.0, gamma=cfg.gamma,
        train_freq=cfg.train_freq, gradient_steps=cfg.gradient_steps,
        target_update_interval=cfg.target_update_interval, exploration_fraction=cfg.exploration_fraction,
        exploration_final_eps=cfg.epsilon_end, max_grad_norm=cfg.max_grad_norm,
        policy_kwargs={"net_arch": list(cfg.hidden)}, device="cpu", seed=cfg.seed, verbose=0,
    )  # fmt: skip
    t0 = time.perf_counter()  # SB3's clock starts after its envs and model exist
    model.learn(total_timesteps=cfg.total_steps)
    elapsed = time.perf_counter() - t0
    venv.close()
    return model.num_timesteps / elapsed


def collection(num_envs: int = 16, vsteps: int = 2_000) -> dict[str, float]:
    """Random-action env steps/s: a plain list of envs vs SyncVectorEnv."""
    import gymnasium as gym

    rng = np.random.default_rng(0)
    cfg = get_preset("best-d4").config
    envs = [make_env(ENV_ID, cfg.env_kwargs) for _ in range(num_envs)]
    for i, env in enumerate(envs):
        env.reset(seed=i)
    t0 = time.perf_counter()
    for _ in range(vsteps):
        for env, a in zip(envs, rng.integers(6, size=num_envs), strict=True):
            _, _, term, trunc, _ = env.step(int(a))
            if term or trunc:
                env.reset()
    plain = num_envs * vsteps / (time.perf_counter() - t0)
    vec = gym.vector.SyncVectorEnv(
        [lambda: make_env(ENV_ID, cfg.env_kwargs) for _ in range(num_envs)],
        autoreset_mode=gym.vector.AutoresetMode.SAME_STEP,
    )
    vec.reset(seed=0)
    t0 = time.perf_counter()
    for _ in range(vsteps):
        vec.step(rng.integers(6, size=num_envs))
    sync = num_envs * vsteps / (time.perf_counter() - t0)
    vec.close()
    return {"list_steps_per_s": plain, "sync_vector_env_steps_per_s": sync, "ratio": plain / sync}


def run(steps: int = 40_000, rounds: int = 2) -> dict[str, Any]:
    """``rounds`` alternations ours / SB3 after a warm-up (torch's lazy imports, caches)."""
    cfg = common_config(steps)
    ours(dataclasses.replace(cfg, total_steps=2_000, learning_starts=500))
    ours_rates, sb3_rates = [], []
    for _ in range(rounds):
        ours_rates.append(ours(cfg))
        sb3_rates.append(sb3(cfg))
    ours_rate = float(np.median(ours_rates))
    sb3_rate = None if sb3_rates[0] is None else float(np.median(sb3_rates))
    return {
        "rounds": {"ours": ours_rates, "sb3": sb3_rates},
        "env_id": ENV_ID,
        "steps": steps,
        "ours_steps_per_s": ours_rate,
        "sb3_steps_per_s": sb3_rate,
        "ratio_ours_over_sb3": None if sb3_rate is None else ours_rate / sb3_rate,
        "collection": collection(),
        "settings": {k: v for k, v in dataclasses.asdict(cfg).items() if k != "env_kwargs"},
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=40_000)
    args = parser.parse_args(argv)
    out = run(args.steps)
    sb3_rate = out["sb3_steps_per_s"]
    print(f"DQN training on {ENV_ID}, {args.steps} env steps each (same settings)")
    print(f"  ours  {out['ours_steps_per_s']:8.0f} steps/s")
    print(
        f"  SB3   {sb3_rate:8.0f} steps/s"
        if sb3_rate
        else "  SB3   not installed (pip install -e '.[bench]')"
    )
    if sb3_rate:
        print(f"  ratio {out['ratio_ours_over_sb3']:.2f}x (target >= 1.5x)")
    c = out["collection"]
    print(f"collection only: list of envs {c['list_steps_per_s']:.0f} steps/s, "
          f"SyncVectorEnv {c['sync_vector_env_steps_per_s']:.0f} steps/s ({c['ratio']:.2f}x)")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

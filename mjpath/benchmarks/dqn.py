"""DQN training throughput: ours vs stable-baselines3's ``DQN``, side by side in one run.

Both train on ``mjpath/UavGrid-D4-v0`` (``best-d4`` env kwargs) with the same
settings: an MLP 256x256 with a linear head (no dueling, no Double DQN, 1-step
targets: SB3's DQN has none of them), batch 256, replay 200 000, 16 envs, one
gradient step per vector step, learning starts at 5 000 steps, hard target copy
every 2 000 steps, one torch thread, no policy averaging (SB3 has none). The figure is env steps per second over the
whole budget (collection + training), and the ratio ours / SB3 (target >= 2.0x, issue
16), medians over rounds that alternate ours (the batched vector env), ours on the
list of single envs (how the DQN collected before the batched vector env) and SB3.

Then the ``best-d4`` preset itself, on both collectors in the same run: wall seconds
per 100k env steps (``--best-d4-steps`` each; 0 skips it), beside SB3's at the same
step count (SB3 on the shared settings above: it has no dueling head, Double DQN,
n-step returns or policy averaging, so best-d4 itself cannot run on it). A last table is
collection only (random actions): our list of single envs, ``SyncVectorEnv`` over
them, and the batched vector env.

    mjpath bench dqn            # or: python mjpath/benchmarks/dqn.py [--steps N]

SB3 is a benchmark-only dependency (``make setup-bench``: the hashed requirements-bench.lock); without it the
SB3 column is reported as missing. The machine is shared: compare the ratio.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from typing import Any

import numpy as np
import torch

from learning.dqn.config import DQNConfig, ProgressPotential
from learning.dqn.presets import get_preset
from learning.dqn.train import train
from learning.env_ids import make_env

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


def ours(cfg: DQNConfig, vector_env: bool | None = None) -> float:
    """Env steps/s of :func:`learning.dqn.train.train` (its wall time includes making the envs);
    ``vector_env=False``: on the list of single envs."""
    result = train(cfg, vector_env=vector_env)
    return result.steps / result.wall_time


def best_d4_seconds_per_100k(
    steps: int, vector_env: bool, learning_starts: int | None = None
) -> float:
    """Wall seconds per 100k env steps of the ``best-d4`` preset cut to ``steps`` (and, given
    ``learning_starts``, training from that step on instead of the preset's)."""
    cfg = dataclasses.replace(get_preset("best-d4").config, total_steps=steps)
    if learning_starts is not None:
        cfg = dataclasses.replace(cfg, learning_starts=learning_starts)
    result = train(cfg, vector_env=vector_env)
    return result.wall_time * 100_000 / result.steps


def sb3(cfg: DQNConfig) -> float | None:
    try:
        from stable_baselines3 import DQN
        from stable_baselines3.common.vec_env import DummyVecEnv
    except ImportError:
        return None
    torch.set_num_threads(cfg.torch_threads)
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
    batched = gym.make_vec(ENV_ID, num_envs, vectorization_mode="vector_entry_point",
                           autoreset_mode="same_step", **cfg.env_kwargs)  # fmt: skip
    batched.reset(seed=0)
    t0 = time.perf_counter()
    for _ in range(vsteps):
        batched.step(rng.integers(6, size=num_envs))
    vector = num_envs * vsteps / (time.perf_counter() - t0)
    batched.close()
    return {"list_steps_per_s": plain, "sync_vector_env_steps_per_s": sync,
            "vector_env_steps_per_s": vector, "ratio": plain / sync,
            "vector_over_list": vector / plain}  # fmt: skip


def run(
    steps: int = 40_000, rounds: int = 3, best_d4_steps: int = 100_000,
    warm_up_steps: int = 2_000, collection_steps: int = 2_000, learning_starts: int | None = None,
) -> dict[str, Any]:  # fmt: skip
    """``rounds`` alternations ours / ours on the list / SB3 after a warm-up (torch's lazy
    imports, numba's compilation, caches); then ``best-d4`` on both collectors.

    ``learning_starts`` (for a quick run with a few hundred steps) replaces the shared
    settings' 5000, the warm-up's 500 and best-d4's own."""
    cfg = common_config(steps)
    if learning_starts is not None:
        cfg = dataclasses.replace(cfg, learning_starts=learning_starts)
    warm_starts = 500 if learning_starts is None else learning_starts
    ours(dataclasses.replace(cfg, total_steps=warm_up_steps, learning_starts=warm_starts))
    rates: dict[str, list] = {"ours": [], "ours_list": [], "sb3": []}
    for _ in range(rounds):
        rates["ours"].append(ours(cfg))
        rates["ours_list"].append(ours(cfg, vector_env=False))
        rates["sb3"].append(sb3(cfg))
    ours_rate, list_rate = (float(np.median(rates[k])) for k in ("ours", "ours_list"))
    sb3_rate = None if rates["sb3"][0] is None else float(np.median(rates["sb3"]))
    best_d4 = None
    if best_d4_steps:
        vector_s = best_d4_seconds_per_100k(best_d4_steps, True, learning_starts)
        list_s = best_d4_seconds_per_100k(best_d4_steps, False, learning_starts)
        threads = torch.get_num_threads()  # what best-d4 ran on: SB3 gets the same
        sb3_cfg = dataclasses.replace(common_config(best_d4_steps), torch_threads=threads)
        if learning_starts is not None:
            sb3_cfg = dataclasses.replace(sb3_cfg, learning_starts=learning_starts)
        sb3_rate_d4 = sb3(sb3_cfg)
        sb3_s = None if sb3_rate_d4 is None else 100_000 / sb3_rate_d4
        best_d4 = {"steps": best_d4_steps, "vector_s_per_100k": vector_s,
                   "list_s_per_100k": list_s, "speedup": list_s / vector_s,
                   "sb3_s_per_100k": sb3_s,
                   "sb3_over_best_d4": None if sb3_s is None else sb3_s / vector_s,
                   "torch_threads": threads}  # fmt: skip
    return {
        "rounds": rates,
        "env_id": ENV_ID,
        "steps": steps,
        "ours_steps_per_s": ours_rate,
        "ours_list_steps_per_s": list_rate,
        "sb3_steps_per_s": sb3_rate,
        "ratio_ours_over_sb3": None if sb3_rate is None else ours_rate / sb3_rate,
        "ratio_list_over_sb3": None if sb3_rate is None else list_rate / sb3_rate,
        "best_d4": best_d4,
        "collection": collection(vsteps=collection_steps),
        "settings": {k: v for k, v in dataclasses.asdict(cfg).items() if k != "env_kwargs"},
    }


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=40_000)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--best-d4-steps", type=int, default=100_000, help="0 skips best-d4")
    parser.add_argument(
        "--warm-up-steps", type=int, default=2_000, help="the untimed first training"
    )
    parser.add_argument("--collection-steps", type=int, default=2_000,
                        help="vector steps (of 16 envs) per collector in the collection-only table")  # fmt: skip
    parser.add_argument("--learning-starts", type=int, default=None,
                        help="env steps before training, in place of 5000, the warm-up's 500 and "
                        "best-d4's own (for a quick run)")  # fmt: skip
    args = parser.parse_args([] if argv is None else argv)
    out = run(args.steps, args.rounds, args.best_d4_steps, args.warm_up_steps,
              args.collection_steps, args.learning_starts)  # fmt: skip
    sb3_rate = out["sb3_steps_per_s"]
    print(f"DQN training on {ENV_ID}, {args.steps} env steps each (same settings), "
          f"median of {args.rounds} rounds")  # fmt: skip
    print(f"  ours (vector env)  {out['ours_steps_per_s']:8.0f} steps/s")
    print(f"  ours (env list)    {out['ours_list_steps_per_s']:8.0f} steps/s")
    print(
        f"  SB3                {sb3_rate:8.0f} steps/s"
        if sb3_rate
        else "  SB3                not installed (make setup-bench)"
    )
    print("  rounds: " + "; ".join(f"{k} " + ", ".join(f"{v:.0f}" for v in r if v is not None)
                                   for k, r in out["rounds"].items()))  # fmt: skip
    if sb3_rate:
        print(f"  ratio {out['ratio_ours_over_sb3']:.2f}x (target >= 2.0x); "
              f"on the env list {out['ratio_list_over_sb3']:.2f}x")  # fmt: skip
    if out["best_d4"]:
        b = out["best_d4"]
        print(f"best-d4, {b['steps']} steps each, {b['torch_threads']} torch thread(s): "
              f"{b['vector_s_per_100k']:.1f} s per 100k steps on the vector env, "
              f"{b['list_s_per_100k']:.1f} s on the env list ({b['speedup']:.2f}x)")  # fmt: skip
        if b["sb3_s_per_100k"] is not None:
            print(f"  SB3 (shared settings) at the same {b['steps']} steps: "
                  f"{b['sb3_s_per_100k']:.1f} s per 100k ({b['sb3_over_best_d4']:.2f}x best-d4's time)")  # fmt: skip
    c = out["collection"]
    print(f"collection only: list of envs {c['list_steps_per_s']:.0f} steps/s, "
          f"SyncVectorEnv {c['sync_vector_env_steps_per_s']:.0f} steps/s ({c['ratio']:.2f}x), "
          f"vector env {c['vector_env_steps_per_s']:.0f} steps/s "
          f"({c['vector_over_list']:.1f}x the list)")  # fmt: skip
    return out


if __name__ == "__main__":
    json.dump(main(sys.argv[1:]), sys.stdout, indent=1)
    print()

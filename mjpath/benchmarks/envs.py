"""Env speed beside gymnasium's own ``Reacher-v5``, in one run.

Both envs are made with ``gymnasium.make`` (so both carry gymnasium's default
wrappers) and stepped with the same pre-drawn random actions, resetting when an
episode ends; repeats are interleaved so that both see the same machine load, and
the median is reported. Targets (the env speed targets): ``mjpath/UavGrid-D4-v0`` (kinematic,
delta 0.5) >= 0.6x Reacher-v5's steps/s; ``reset()`` with a fresh solvable layout
<= 1 ms median at delta 0.5 and <= 20 ms at delta 0.1 (``UavGrid-D4T1-v0``).

``mjpath bench envs`` prints the table; ``run()`` returns the numbers.
"""

from __future__ import annotations

import argparse
import statistics
import time

import gymnasium as gym
import numpy as np

import sim  # noqa: F401  (registers mjpath/ ids)

REFERENCE = "Reacher-v5"
UAV = "mjpath/UavGrid-D4-v0"
OTHERS = (
    "mjpath/UavGrid-D1-v0",
    "mjpath/UavGrid-D4T1-v0",
    "mjpath/UavSensor-v0",
    "mjpath/CartPole-v0",
    "mjpath/ArmReach-v0",
)


def _steps_per_second(env: gym.Env, actions: list) -> float:
    t0 = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    return len(actions) / (time.perf_counter() - t0)


def _actions(env: gym.Env, n: int, seed: int) -> list:
    env.action_space.seed(seed)
    return [env.action_space.sample() for _ in range(n)]


def _reset_ms(env_id: str, n: int) -> float:
    env = gym.make(env_id)
    env.reset(seed=0)
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        env.reset()
        times.append(time.perf_counter() - t0)
    env.close()
    return 1e3 * statistics.median(times)


def run(
    steps: int = 20_000, repeats: int = 7, resets: int = 300, other_steps: int | None = None
) -> dict:
    """Median steps/s of Reacher-v5 and UavGrid-D4-v0 side by side, plus reset times.

    ``other_steps``: steps of each of the other envs (default: 2000 for the sensor and T1
    envs, 5000 for the rest)."""
    ref, uav = gym.make(REFERENCE), gym.make(UAV)
    ref.reset(seed=0)
    uav.reset(seed=0)
    ref_actions, uav_actions = _actions(ref, steps, 1), _actions(uav, steps, 1)
    _steps_per_second(ref, ref_actions[:1000])  # warm up both
    _steps_per_second(uav, uav_actions[:1000])
    ref_rates, uav_rates = [], []
    for _ in range(repeats):
        ref_rates.append(_steps_per_second(ref, ref_actions))
        uav_rates.append(_steps_per_second(uav, uav_actions))
    ref.close()
    uav.close()
    ref_rate, uav_rate = statistics.median(ref_rates), statistics.median(uav_rates)
    others = {}
    for env_id in OTHERS:
        env = gym.make(env_id)
        env.reset(seed=0)
        n = 2_000 if "Sensor" in env_id or "T1" in env_id else 5_000
        n = n if other_steps is None else other_steps
        others[env_id] = _steps_per_second(env, _actions(env, n, 1))
        env.close()
    return {
        "reference": REFERENCE,
        "reference_steps_per_s": ref_rate,
        "uav_d4_steps_per_s": uav_rate,
        "ratio": uav_rate / ref_rate,
        "ratio_target": 0.6,
        "reset_ms_d4_delta_0.5": _reset_ms(UAV, resets),
        "reset_ms_d4_delta_0.1": _reset_ms("mjpath/UavGrid-D4T1-v0", max(20, resets // 10)),
        "reset_targets_ms": {"delta_0.5": 1.0, "delta_0.1": 20.0},
        "other_steps_per_s": others,
        "repeats": repeats,
        "steps": steps,
    }


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000, help="steps of each timed round")
    parser.add_argument("--repeats", type=int, default=7, help="interleaved rounds (median)")
    parser.add_argument("--resets", type=int, default=300, help="timed resets at delta 0.5")
    parser.add_argument("--other-steps", type=int, default=None,
                        help="steps of each other env (default 2000 sensor/T1, 5000 the rest)")  # fmt: skip
    args = parser.parse_args([] if argv is None else argv)
    r = run(args.steps, args.repeats, args.resets, args.other_steps)
    print(f"{'env (gymnasium.make, random actions)':44s} {'steps/s':>10s}")
    print(f"{r['reference']:44s} {r['reference_steps_per_s']:10.0f}")
    print(f"{UAV + ' (kinematic, delta 0.5)':44s} {r['uav_d4_steps_per_s']:10.0f}")
    print(f"{'ratio (target >= 0.6)':44s} {r['ratio']:10.2f}")
    for env_id, rate in r["other_steps_per_s"].items():
        print(f"{env_id:44s} {rate:10.0f}")
    print(f"{'reset() median, D4 delta 0.5 (<= 1 ms)':44s} {r['reset_ms_d4_delta_0.5']:8.3f} ms")
    print(f"{'reset() median, D4 delta 0.1 (<= 20 ms)':44s} {r['reset_ms_d4_delta_0.1']:8.3f} ms")
    return r


if __name__ == "__main__":
    np.set_printoptions(precision=3)
    main()

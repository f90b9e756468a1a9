"""The batched UavGrid vector env against a list of single envs and ``SyncVectorEnv``, in one run.

Three ways to step N UavGrid envs with the same pre-drawn random actions, each started
with ``reset(seed=...)`` on the same seeds and auto-reset on episode end:

* ``list`` -- N ``gymnasium.make`` envs stepped in a Python loop and reset by hand
  (what ``learning.dqn.train`` does today);
* ``sync`` -- ``gymnasium.make_vec(..., vectorization_mode="sync")``;
* ``vector`` -- ``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``
  (:class:`sim.envs.uav_grid_vector.UavGridVectorEnv`).

At N = 1, 8, 24, 64, 256; rounds of 25,600 env steps (and at least 100 vector steps), after
one warm-up round, are interleaved so that all three see the same machine load,
and the env steps/s over all 9 rounds (total steps / total seconds: the vector env's pool
builds its layouts in bursts every few episodes, which a median round would leave out, so the
9 rounds span several of its refills at every N; the ratio of median rounds is reported beside
it) with the ratios vector / list and vector / sync. Two workloads: the default D4 (thesis reward and observation, 300 steps,
a new layout every episode) and best-d4's env (the DQN preset's kwargs: relative
observation, progress reward, bump sensor, 100 steps, ``layout_episodes`` 4). Random
actions rarely reach the goal, so episodes mostly run to the step limit; a trained
policy ends them sooner, which makes resets a larger share. The vector env's new layouts
come from its bulk-built pool (:mod:`sim.uav.layout_pool`: many layouts per ``mj_collision``);
the list's from each env's own World. Target (resets at the speed of steps):
vector >= 10x list at N = 64, and a figure at N = 256.

Also reported: the share of each round spent in resets (list: timed around
``env.reset()``; vector: ``UavGridVectorEnv.reset_seconds``), the ratio of the
time outside resets, i.e. of the step paths alone, and the mean cost of one env's reset
(``list_reset_us`` / ``vector_reset_us``: reset seconds over resets, microseconds).

``mjpath bench vector_env`` prints the table; ``run()`` returns the numbers.
"""

from __future__ import annotations

import argparse
import statistics
import time
from typing import Any

import gymnasium as gym
import numpy as np

import sim  # noqa: F401  (registers mjpath/ ids)

ENV_ID = "mjpath/UavGrid-D4-v0"
WORKLOADS: dict[str, dict[str, Any]] = {
    "d4-default": {},
    "best-d4-env": {
        "obs_mode": "relative",
        "reward_mode": "progress",
        "collision_penalty": 1.0,
        "max_steps": 100,
        "observe_blocked": True,
        "layout_episodes": 4,
    },
}
SIZES = (1, 8, 24, 64, 256)
MIN_VECTOR_STEPS = 100  #: vector steps of a round, at least


def _list_round(envs: list[gym.Env], actions: np.ndarray) -> tuple[float, float, int]:
    """Seconds for the round, of them in ``reset()``, and the resets."""
    resets, count = 0.0, 0
    t0 = time.perf_counter()
    for row in actions:
        for env, a in zip(envs, row.tolist(), strict=True):
            _, _, terminated, truncated, _ = env.step(a)
            if terminated or truncated:
                t1 = time.perf_counter()
                env.reset()
                resets += time.perf_counter() - t1
                count += 1
    return time.perf_counter() - t0, resets, count


def _vector_round(env: gym.vector.VectorEnv, actions: np.ndarray) -> tuple[float, float, int]:
    """Seconds for the round, of them in the vector env's autoresets (0 if unknown), and
    the episodes that ended (each autoresets)."""
    base = env.unwrapped
    clock = getattr(base, "reset_seconds", None)
    before = 0.0 if clock is None else clock
    ended = 0
    t0 = time.perf_counter()
    for row in actions:
        _, _, terminated, truncated, _ = env.step(row)
        ended += int((terminated | truncated).sum())
    seconds = time.perf_counter() - t0
    return seconds, (0.0 if clock is None else base.reset_seconds - before), ended


def run(env_steps: int = 25_600, rounds: int = 9, sizes: tuple[int, ...] = SIZES) -> dict:
    """Median env steps/s per workload and N for list, sync and vector, and the ratios."""
    out: dict[str, Any] = {}
    for name, kwargs in WORKLOADS.items():
        out[name] = {}
        for n in sizes:
            envs = [gym.make(ENV_ID, **kwargs) for _ in range(n)]
            sync = gym.make_vec(ENV_ID, n, vectorization_mode="sync", **kwargs)
            vec = gym.make_vec(ENV_ID, n, vectorization_mode="vector_entry_point", **kwargs)
            for e, env in enumerate(envs):
                env.reset(seed=e)
            sync.reset(seed=0)
            vec.reset(seed=0)
            steps = max(1, env_steps // n, MIN_VECTOR_STEPS)
            actions = np.random.default_rng(n).integers(6, size=(steps, n))
            warm = actions  # a whole round: past the pool's first refill
            _list_round(envs, warm)
            _vector_round(sync, warm)
            _vector_round(vec, warm)
            rounds_: dict[str, list[tuple[float, float, int]]] = {
                "list": [], "sync": [], "vector": []
            }  # fmt: skip
            for _ in range(rounds):
                rounds_["list"].append(_list_round(envs, actions))
                rounds_["sync"].append(_vector_round(sync, actions))
                rounds_["vector"].append(_vector_round(vec, actions))
            # over all rounds, not the median round: the pool builds many layouts at once
            # every few episodes, so a median round would leave its bursts out
            rate = {k: actions.size * len(v) / sum(t for t, _, _ in v) for k, v in rounds_.items()}
            median = {
                k: actions.size / statistics.median(t for t, _, _ in v) for k, v in rounds_.items()
            }
            # time outside resets: the step paths alone (medians of the rounds)
            step_s = {k: statistics.median(t - r for t, r, _ in v) for k, v in rounds_.items()}
            reset_us = {
                k: 1e6 * sum(r for _, r, _ in v) / max(1, sum(c for _, _, c in v))
                for k, v in rounds_.items()
            }
            out[name][n] = {
                **{f"{k}_steps_per_s": v for k, v in rate.items()},
                "vector_over_list": rate["vector"] / rate["list"],
                "vector_over_sync": rate["vector"] / rate["sync"],
                **{  # over all rounds too
                    f"{k}_reset_share": sum(r for _, r, _ in rounds_[k])
                    / sum(t for t, _, _ in rounds_[k])
                    for k in ("list", "vector")
                },
                "steps_only_vector_over_list": step_s["list"] / step_s["vector"],
                "list_reset_us": reset_us["list"],
                "vector_reset_us": reset_us["vector"],
                "env_steps_per_round": int(actions.size),
                "median_round_vector_over_list": median["vector"] / median["list"],
            }
            for env in envs:
                env.close()
            sync.close()
            vec.close()
    out["config"] = {"env_id": ENV_ID, "env_steps": env_steps, "rounds": rounds}
    return out


def reset_costs(resets: int = 1200, pool_envs: int = 64) -> dict:
    """Reset times (us): single env vs vector env, best-d4's env.

    ``layout_episodes`` 4: every 4th unseeded reset draws a new layout. Medians of a new and
    of a kept layout, single env vs a one-env vector env, alternating so that both see the
    same load (the vector env's pool streams ahead, so most of its one-env resets pop a
    ready episode and a few build the next ones: its medians are the pops); and the mean
    over every reset (``single mean``, ``vector mean``), and of a ``pool_envs``-env vector
    env whose envs all reset together (``vector N mean``), where the pool's rounds are wide.
    """
    kwargs = WORKLOADS["best-d4-env"]
    env = gym.make(ENV_ID, **kwargs)
    vec = gym.make_vec(ENV_ID, 1, vectorization_mode="vector_entry_point", **kwargs)
    env.reset(seed=0)
    vec.reset(seed=0)
    times: dict[str, list[float]] = {"single new": [], "single kept": [], "vector new": [],
                                     "vector kept": []}  # fmt: skip
    for _ in range(resets):
        t0 = time.perf_counter()
        env.reset()
        t1 = time.perf_counter()
        vec.reset()
        t2 = time.perf_counter()
        kept = env.unwrapped.task.layout_uses > 1  # both follow the same layout schedule
        times[f"single {'kept' if kept else 'new'}"].append(t1 - t0)
        times[f"vector {'kept' if kept else 'new'}"].append(t2 - t1)
    env.close()
    vec.close()
    out = {f"{k}_us": 1e6 * statistics.median(v) for k, v in times.items()}
    for kind in ("single", "vector"):
        every = times[f"{kind} new"] + times[f"{kind} kept"]
        out[f"{kind} mean_us"] = 1e6 * sum(every) / len(every)
    wide = gym.make_vec(ENV_ID, pool_envs, vectorization_mode="vector_entry_point", **kwargs)
    wide.reset(seed=0)
    rounds = max(1, resets // pool_envs)
    t0 = time.perf_counter()
    for _ in range(rounds):
        wide.reset()
    out["vector N mean_us"] = 1e6 * (time.perf_counter() - t0) / (rounds * pool_envs)
    out["vector N"] = pool_envs
    wide.close()
    return out


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env-steps", type=int, default=25_600, help="env steps per round")
    parser.add_argument("--rounds", type=int, default=9, help="interleaved rounds (median)")
    parser.add_argument("--sizes", type=int, nargs="+", default=list(SIZES),
                        help="numbers of envs N (default 1 8 24 64 256)")  # fmt: skip
    parser.add_argument("--resets", type=int, default=1200, help="timed resets of each kind")
    args = parser.parse_args([] if argv is None else argv)
    result = run(args.env_steps, args.rounds, tuple(args.sizes))
    result["reset_costs"] = costs = reset_costs(args.resets)
    print("reset (us, best-d4 env): " + ", ".join(f"{k} {v:.0f}" for k, v in costs.items()))
    for name in WORKLOADS:
        print(f"{ENV_ID} {name}: env steps/s (over {result['config']['rounds']} rounds)")
        print(
            f"  {'N':>3} {'list':>9} {'sync':>9} {'vector':>10} {'x list':>7} {'x sync':>7}"
            f" {'resets: list':>13} {'vector':>7} {'x list w/o resets':>18}"
            f" {'us/reset: list':>15} {'vector':>7}"
        )
        for n, r in result[name].items():
            print(
                f"  {n:>3} {r['list_steps_per_s']:>9.0f} {r['sync_steps_per_s']:>9.0f} "
                f"{r['vector_steps_per_s']:>10.0f} {r['vector_over_list']:>6.1f}x "
                f"{r['vector_over_sync']:>6.1f}x {r['list_reset_share']:>12.0%} "
                f"{r['vector_reset_share']:>7.0%} {r['steps_only_vector_over_list']:>17.1f}x"
                f" {r['list_reset_us']:>15.0f} {r['vector_reset_us']:>7.0f}"
            )
    for name in WORKLOADS:
        if 64 in result[name]:
            ok = result[name][64]["vector_over_list"] >= 10.0
            print(f"target vector >= 10x list at N = 64 ({name}): {'met' if ok else 'NOT met'}")
    return result


if __name__ == "__main__":
    main()

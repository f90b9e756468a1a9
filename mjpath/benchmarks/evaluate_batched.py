"""The reliability test, sequential (``learning.evaluation.harness``) against batched (``learning.evaluation.batched``).

Both score the same deterministic policy on the same 3 x 1000 seeded D4 trials with
best-d4's env kwargs; the benchmark checks that the two reports are identical (seconds
aside) and reports both wall times and their ratio, measured one after the other in one
run. The policy is a scripted greedy one on the relative observation (step along the
largest goal offset among the moves the bump sensor allows), so its cost is the same
per observation in both harnesses. Every trial is a fresh seeded layout, so per-env
MuJoCo layout checks are most of either harness's time.

``mjpath bench evaluate_batched`` prints the table; ``run()`` returns the numbers.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import sim  # noqa: F401  (registers mjpath/ ids)
from learning.evaluation.batched import evaluate_batched
from learning.evaluation.harness import ScriptedPolicy, evaluate

ENV_ID = "mjpath/UavGrid-D4-v0"
ENV_KWARGS = {
    "obs_mode": "relative",
    "reward_mode": "progress",
    "collision_penalty": 1.0,
    "max_steps": 100,
    "observe_blocked": True,
    "layout_episodes": 4,
}
# action -> (index of its goal-offset entry, sign): up/down z, left/right y, forward/backward x
_AXES = ((5, 1), (5, -1), (4, 1), (4, -1), (3, 1), (3, -1))


def greedy_with_bump_sensor(obs: np.ndarray) -> int:
    """The allowed action (obs[12:18] == 0) that moves furthest along the goal offset."""
    gain = [sign * obs[index] - 10.0 * obs[12 + a] for a, (index, sign) in enumerate(_AXES)]
    return int(np.argmax(gain))


def run(trials: int = 1000, repeats: int = 3) -> dict:
    policy = ScriptedPolicy(greedy_with_bump_sensor, name="greedy-bump")
    out = {}
    for name, harness in (("sequential", evaluate), ("batched", evaluate_batched)):
        t0 = time.perf_counter()
        report = harness(ENV_ID, policy, trials=trials, repeats=repeats, env_kwargs=ENV_KWARGS)
        out[name] = {"seconds": time.perf_counter() - t0, "report": report.to_dict()}
    a, b = (dict(out[k]["report"]) for k in ("sequential", "batched"))
    a.pop("seconds"), b.pop("seconds")
    return {
        **{f"{k}_seconds": v["seconds"] for k, v in out.items()},
        "speedup": out["sequential"]["seconds"] / out["batched"]["seconds"],
        "identical_reports": a == b,
        "found_path_rate": a["found_path_rate"],
        "trials": trials,
        "repeats": repeats,
    }


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=1000, help="trials per repeat")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args([] if argv is None else argv)
    r = run(args.trials, args.repeats)
    print(f"{ENV_ID} best-d4 env, {r['repeats']} x {r['trials']} trials, greedy-bump policy")
    print(f"  sequential {r['sequential_seconds']:.1f} s, batched {r['batched_seconds']:.1f} s, "
          f"{r['speedup']:.2f}x; reports identical: {r['identical_reports']} "
          f"(found {r['found_path_rate']:.3f})")  # fmt: skip
    return r


if __name__ == "__main__":
    main()

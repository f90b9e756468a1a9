"""A grid under ``mjpath sweep --ray`` beside the same grid serially, in one run; Ray's start-up.

Both sides are the command a user types, in a fresh process each, timed end to end
(imports, Ray start, training, evaluation): 4 one-thread cells of ``best-d2``
(seeds 0-3), at its own 200k-step budget by default or at ``--steps N [N ...]``
(each size in turn, so the ratio's approach to 1/cores shows). Target (the Ray sweep target):
``--ray`` <= 0.6 x the serial wall time on 2 cores. Ray's overhead is measured on
its own: ``ray.init`` of a local instance, the first no-op task, and the first task
that imports the trainer (what each new worker pays once).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

_OVERHEAD = """
import time, json
t0 = time.perf_counter()
import ray
ray.init(num_cpus=2, include_dashboard=False, logging_level="WARNING")
t1 = time.perf_counter()
noop = ray.remote(lambda: 0)
ray.get(noop.remote())
t2 = time.perf_counter()
@ray.remote
def warm():
    import learning.dqn.train, learning.experiments.registry, learning.seeding
    learning.seeding.seed_everything(0)  # its torch switches, as a run's start pays them
    return 0
ray.get(warm.remote())
t3 = time.perf_counter()
ray.shutdown()
print(json.dumps({"init_s": t1 - t0, "first_task_s": t2 - t1, "worker_import_s": t3 - t2}))
"""


def _timed(argv: list[str], env: dict[str, str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(argv, env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def run(
    steps: int = 200_000, seeds: int = 4, trials: int = 100, learning_starts: int | None = None
) -> dict:
    """One size: the serial and the Ray sweep of ``seeds`` cells of ``steps`` env steps
    (training from ``learning_starts`` on, when given, instead of best-d2's 5000)."""
    variant = {"total_steps": steps, "total_episodes": None, "torch_threads": 1}
    if learning_starts is not None:
        variant["learning_starts"] = learning_starts
    grid = {"presets": ["best-d2"], "seeds": list(range(seeds)), "trials": trials,
            "variants": [variant]}  # fmt: skip
    env = {**os.environ, "MJPATH_MAX_TORCH_THREADS": "1"}
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "grid.json"
        path.write_text(json.dumps(grid))
        cmd = [sys.executable, "-m", "mjpath", "sweep", "--grid", str(path)]
        load0 = os.getloadavg()[0]
        serial = _timed([*cmd, "--runs", f"{tmp}/serial"], env)
        on_ray = _timed([*cmd, "--runs", f"{tmp}/ray", "--ray"], env)
        load1 = os.getloadavg()[0]
        rows = {
            k: json.loads((Path(tmp) / k / "sweep.json").read_text())["rows"]
            for k in ("serial", "ray")
        }
        out = subprocess.run([sys.executable, "-c", _OVERHEAD], env=env, check=True,
                             capture_output=True, text=True)  # fmt: skip
    overhead = json.loads(out.stdout.strip().splitlines()[-1])
    cell_s = [r["train_wall_time_s"] for r in rows["serial"]]
    return {"grid": grid, "serial_s": serial, "ray_s": on_ray, "ratio": on_ray / serial,
            "serial_cell_train_s": cell_s, "ray_cell_train_s": [r["train_wall_time_s"] for r in rows["ray"]],
            "load_before": load0, "load_after": load1, "cpus": os.cpu_count(), **overhead}  # fmt: skip


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, nargs="+", default=[200_000],
                        help="env steps per cell; several sizes run in turn")  # fmt: skip
    parser.add_argument("--seeds", type=int, default=4, help="cells (seeds 0..N-1)")
    parser.add_argument("--trials", type=int, default=100, help="evaluation trials per cell")
    parser.add_argument("--learning-starts", type=int, default=None,
                        help="env steps before training (default best-d2's 5000; for a quick run)")  # fmt: skip
    args = parser.parse_args([] if argv is None else argv)
    sizes = [run(steps, args.seeds, args.trials, args.learning_starts) for steps in args.steps]
    out = {"sizes": sizes}
    for r in out["sizes"]:
        print(f"{len(r['grid']['seeds'])}-cell grid (best-d2, {r['grid']['variants'][0]['total_steps']} steps, 1 thread each), "
              f"{r['cpus']} cores, load {r['load_before']:.1f} -> {r['load_after']:.1f}")  # fmt: skip
        print(f"  mjpath sweep            {r['serial_s']:8.1f} s  (cells train "
              f"{', '.join(f'{x:.0f}' for x in r['serial_cell_train_s'])} s)")  # fmt: skip
        print(f"  mjpath sweep --ray      {r['ray_s']:8.1f} s  (cells train "
              f"{', '.join(f'{x:.0f}' for x in r['ray_cell_train_s'])} s)")  # fmt: skip
        print(f"  ratio                   {r['ratio']:8.2f}    (target <= 0.6)")
        print(f"  Ray start-up: init {r['init_s']:.1f} s, first task {r['first_task_s']:.1f} s, "
              f"a new worker importing the trainer {r['worker_import_s']:.1f} s")  # fmt: skip
    return out


if __name__ == "__main__":
    json.dump(main(sys.argv[1:]), sys.stdout, indent=1)
    print()

"""The clutter env's cost above the raw ``mj_step`` physics it must run, on the same models.

For N = 1, 8, 32 worlds of ``mjpath/UavClutter-v0`` (medium density, 50 rays), for
each vehicle (the point mass, the quadrotor), three ways to advance every world by one 0.1 s control interval (50 substeps of 2 ms),
in interleaved rounds so that all see the same machine load:

* ``raw`` -- ``mujoco.mj_step(model, data, nstep=50)`` on each world's own model and a
  copy of its data: the physics alone (the point mass's PD actuators, drag, contact
  sensor included; the quadrotor's rotors held, no controller);
* ``batch`` -- :class:`sim.clutter.batch.ClutterBatch` ``step`` with random actions:
  setpoint moves, the flight (the point mass: one ``mujoco.rollout`` call for all
  worlds; the quadrotor: one compiled call per world, its SE(3) law at every substep),
  one ``mj_multiRay`` per world, reward, observation; the time in autoresets (new layouts and their
  solvability check) is reported apart and left out of the overhead;
* ``env`` -- (N = 1 only) ``gymnasium.make`` env ``step`` in a Python loop.

Overhead = time(batch, resets excluded) / time(raw) - 1; target <= 25 %. Median of the
rounds. Times are this process's CPU time (``time.process_time``), not wall time: on a
shared machine the wall clock also counts the time other processes held the core, which
inflates both sides unevenly (``ClutterBatch.reset_seconds`` is CPU time too). ``mjpath bench clutter`` prints the table; ``run()`` returns the numbers.
"""

from __future__ import annotations

import argparse
import copy
import statistics
import time

import gymnasium as gym
import mujoco
import numpy as np

import sim  # noqa: F401  (registers mjpath/ ids)
from sim.clutter.batch import ClutterBatch
from sim.clutter.config import ClutterConfig

SIZES = (1, 8, 32)
VEHICLES = ("point", "quadrotor")
TARGET = 0.25


def _raw_round(models, datas, substeps: int, steps: int) -> float:
    t0 = time.process_time()
    for _ in range(steps):
        for m, d in zip(models, datas, strict=True):
            mujoco.mj_step(m, d, nstep=substeps)
    return time.process_time() - t0


def _batch_round(batch: ClutterBatch, actions: np.ndarray) -> tuple[float, float]:
    before = batch.reset_seconds
    t0 = time.process_time()
    for row in actions:
        batch.step(row)
    return time.process_time() - t0, batch.reset_seconds - before


def _env_round(env: gym.Env, actions: np.ndarray) -> tuple[float, float]:
    resets = 0.0
    t0 = time.process_time()
    for a in actions[:, 0].tolist():
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            t1 = time.process_time()
            env.reset()
            resets += time.process_time() - t1
    return time.process_time() - t0, resets


def run(
    steps: int = 200,
    rounds: int = 7,
    sizes: tuple[int, ...] = SIZES,
    vehicles: tuple[str, ...] = VEHICLES,
) -> dict:
    """Median seconds per round of each way, per vehicle and N, and the overhead ratios.

    Rows are keyed ``"<vehicle>/n<N>"``.
    """
    out: dict = {"config": {"steps": steps, "rounds": rounds}}
    for vehicle in vehicles:
        cfg = ClutterConfig(vehicle=vehicle)
        out["config"]["substeps"] = cfg.substeps
        for n in sizes:
            out[f"{vehicle}/n{n}"] = _measure(cfg, n, steps, rounds)
    return out


def _measure(cfg: ClutterConfig, n: int, steps: int, rounds: int) -> dict:
    batch = ClutterBatch(cfg, n)
    batch.reset(seed=0)
    models = [t.vehicle.model for t in batch.tasks]
    datas = [copy.copy(t.vehicle.data) for t in batch.tasks]
    env = gym.make("mjpath/UavClutter-v0", vehicle=cfg.vehicle) if n == 1 else None
    if env is not None:
        env.reset(seed=0)
    rng = np.random.default_rng(n)
    raw, bat, bat_resets, single, single_resets = [], [], [], [], []
    for _ in range(rounds):
        actions = rng.integers(0, 6, size=(steps, n))
        raw.append(_raw_round(models, datas, cfg.substeps, steps))
        seconds, resets = _batch_round(batch, actions)
        bat.append(seconds - resets)
        bat_resets.append(resets)
        if env is not None:
            seconds, resets = _env_round(env, actions)
            single.append(seconds - resets)
            single_resets.append(resets)
    r, b = statistics.median(raw), statistics.median(bat)
    row = {
        "raw_us_per_world_step": 1e6 * r / (steps * n),
        "batch_us_per_world_step": 1e6 * b / (steps * n),
        "batch_overhead": b / r - 1.0,
        "batch_reset_share": statistics.median(
            x / (x + y) for x, y in zip(bat_resets, bat, strict=True)
        ),
    }
    if env is not None:
        s = statistics.median(single)
        row["env_us_per_step"] = 1e6 * s / steps
        row["env_overhead"] = s / r - 1.0
    return row


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=200, help="control intervals per round")
    parser.add_argument("--rounds", type=int, default=7, help="interleaved rounds (median)")
    parser.add_argument("--sizes", type=int, nargs="+", default=list(SIZES), help="worlds N")
    parser.add_argument(
        "--vehicles", nargs="+", choices=VEHICLES, default=list(VEHICLES), help="vehicles"
    )
    args = parser.parse_args(argv)
    result = run(args.steps, args.rounds, tuple(args.sizes), tuple(args.vehicles))
    print("mjpath/UavClutter-v0 (medium, 50 rays): us per world-interval (median)")
    print(
        f"{'vehicle':>9} {'N':>4} {'raw mj_step':>12} {'batch':>10} {'overhead':>9} "
        f"{'resets':>7} {'env':>8}"
    )
    keys = [f"{v}/n{n}" for v in args.vehicles for n in args.sizes]
    for key in keys:
        row = result[key]
        vehicle, n = key.split("/n")
        env = f"{row['env_us_per_step']:8.0f}" if "env_us_per_step" in row else f"{'-':>8}"
        print(
            f"{vehicle:>9} {n:>4} {row['raw_us_per_world_step']:12.1f} "
            f"{row['batch_us_per_world_step']:10.1f} {100 * row['batch_overhead']:8.1f}% "
            f"{100 * row['batch_reset_share']:6.1f}% {env}"
        )
    worst = max(result[key]["batch_overhead"] for key in keys)
    print(f"target overhead <= {100 * TARGET:.0f} %: {'met' if worst <= TARGET else 'NOT met'}")
    return result


if __name__ == "__main__":
    main()

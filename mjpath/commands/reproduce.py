"""Reproduce the thesis' experiments A-D with its presets and ours.

    mjpath reproduce --quick          # tiny budgets, 1 seed, 100 trials: <= 5 min
    mjpath reproduce                  # full budgets, 3 seeds, 3 x 1000 trials
    mjpath reproduce --only D4-T2 --seeds 0 1 2
    mjpath reproduce --only D1 --publish   # also merge the rows into RESULTS.md
    mjpath reproduce --ray auto       # the cells as Ray tasks on a cluster (learning.experiments.sweep)

For every experiment and preset (thesis and ours) and every seed: train
(:func:`learning.dqn.train.train`, run folder under ``--runs``), then the reliability test
(:func:`learning.evaluation.harness.evaluate`, greedy, trials drawn from ``--eval-seed``,
A* on the same trials as the yardstick). RESULTS.md gets, per experiment, the
thesis' figure next to ours (mean ± std over seeds), the training wall time, the
reward plot of seed 0 and a 3-D plot of one found path among the obstacles.

Where it writes. By default everything stays in the run folder ``--runs``:
``reproduce.json`` (every row measured), ``RESULTS.md`` (the table of the cells
run) and ``figures/``. The repository's RESULTS.md and ``docs/results/dqn/``
change only with ``--publish``, which merges the rows of the cells run into the
``## DQN`` table (:func:`learning.experiments.results_table.merge_section`) and keeps every
row, figure and paragraph it did not re-measure.
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import sys
import time
from pathlib import Path
from typing import Any

from learning.dqn.presets import get_preset
from learning.experiments.cell import path_figure
from learning.experiments.registry import EXPERIMENTS, available, quick_config
from learning.experiments.results_table import publish_section, render_section
from learning.experiments.sweep import Cell, SweepError, progress_printer, run_on_ray, run_serial
from mjpath.machine import describe, machine_facts, with_end_load
from mjpath.parser import ArgumentParser
from sim.io.atomic import write_bytes_atomic, write_json_atomic
from sim.io.limits import MAX_REPEATS, MAX_TRIALS, bounded_int


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--quick", action="store_true", help="tiny budgets, 1 seed, 100 trials (<= 5 min)"
    )
    parser.add_argument("--seeds", type=int, nargs="+")
    parser.add_argument("--only", nargs="+", choices=[e.key for e in EXPERIMENTS])
    parser.add_argument("--trials", type=bounded_int(MAX_TRIALS))
    parser.add_argument("--repeats", type=bounded_int(MAX_REPEATS))
    parser.add_argument("--eval-seed", type=int, default=2024)
    parser.add_argument("--runs", type=Path, default=Path("runs/reproduce"),
                        help="run folder: runs, reproduce.json, RESULTS.md and figures/ go here")  # fmt: skip
    parser.add_argument("--publish", action="store_true",
                        help="also merge the rows into --results and copy the figures to --figures")  # fmt: skip
    parser.add_argument("--results", type=Path, default=Path("RESULTS.md"),
                        help="with --publish: the RESULTS.md to merge into")  # fmt: skip
    parser.add_argument("--figures", type=Path, default=Path("docs/results/dqn"),
                        help="with --publish: where the figures go")  # fmt: skip
    parser.add_argument(
        "--thesis-fraction",
        type=float,
        default=1.0,
        help="scale the thesis presets' episode budgets (a reduced budget is stated)",
    )
    parser.add_argument("--merge", action="store_true",
                        help="keep the other experiments of <runs>/reproduce.json (runs in parts)")  # fmt: skip
    parser.add_argument("--presets", nargs="+", help="run only these presets of the experiments")
    parser.add_argument("--ray", nargs="?", const="local", metavar="auto|ADDRESS",
                        help="run the cells as Ray tasks: no value = a local Ray on this machine's "
                             "cores ($RAY_ADDRESS if set), auto/ADDRESS = a cluster's head")  # fmt: skip
    parser.add_argument("--max-retries", type=bounded_int(100, minimum=0), default=3,
                        help="with --ray: retries of a cell whose worker died (resumed exactly)")  # fmt: skip
    args = parser.parse_args(argv)
    seeds = args.seeds or ([0] if args.quick else [0, 1, 2])
    trials = args.trials or (100 if args.quick else 1000)
    repeats = args.repeats or (1 if args.quick else 3)
    t0 = time.perf_counter()
    start = machine_facts()
    results: dict[str, Any] = {}
    previous = args.runs / "reproduce.json"
    if args.merge and previous.is_file():
        results = json.loads(previous.read_text())["results"]
    figures = args.runs / "figures"
    # plan every cell first, so --ray can run them all at once; the table is built after
    cells: list[Cell] = []
    planned: list[tuple[Any, str, list[int]]] = []  # (experiment, preset, indices into cells)
    for exp in EXPERIMENTS:
        if args.only and exp.key not in args.only:
            continue
        results[exp.key] = {"_figures": [], **results.get(exp.key, {})}
        for name in exp.presets:
            if args.presets and name not in args.presets:
                continue
            cfg = get_preset(name).config
            why = available(cfg.env_id)
            if why is not None:
                results[exp.key][name] = (
                    f"not run: {cfg.env_id} unavailable ({why.splitlines()[0][:80]})"
                )
                print(f"[{exp.key}] {name}: skipped, {why.splitlines()[0]}", file=sys.stderr)
                continue
            planned.append((exp, name, []))
            for seed in seeds:
                run_cfg = dataclasses.replace(quick_config(cfg) if args.quick else cfg, seed=seed)
                if name.startswith("thesis") and args.thesis_fraction != 1.0 and not args.quick:
                    episodes = max(1, round(cfg.total_episodes * args.thesis_fraction))
                    run_cfg = dataclasses.replace(run_cfg, total_episodes=episodes)
                exp_trials = min(trials, exp.trials) if exp.trials else trials
                planned[-1][2].append(len(cells))
                cells.append(Cell(exp.key, name, seed, run_cfg, args.runs / f"{exp.key}__{name}__{seed}",
                                  exp_trials, repeats, args.eval_seed))  # fmt: skip
    on_row = progress_printer(cells, "reproduce")
    try:
        if args.ray is None:
            rows = run_serial(cells, on_row)
        else:
            rows = (
                run_on_ray(cells, args.ray, max_retries=args.max_retries, on_row=on_row)
                if cells
                else []
            )
    except SweepError as exc:
        print(f"mjpath reproduce: error: {exc}", file=sys.stderr)
        return 1
    for exp, name, indices in planned:
        results[exp.key][name] = [rows[i] for i in indices]
        figures.mkdir(parents=True, exist_ok=True)
        seed0 = cells[indices[0]].run_dir
        reward_png = figures / f"{exp.key}__{name}__reward.png"
        shutil.copyfile(seed0 / "reward.png", reward_png)
        _add_figure(results[exp.key], reward_png.name)
        if exp.navigation and name.startswith("best"):
            path_png = figures / f"{exp.key}__{name}__path.png"
            if path_figure(get_preset(name).config, seed0, path_png, args.eval_seed):
                _add_figure(results[exp.key], path_png.name)
    seconds = time.perf_counter() - t0
    machine = with_end_load(start)
    note = (f"{describe(start)} at start, {machine['load_average_1min_end']} at end: "
            "wall times are upper bounds when other jobs run")  # fmt: skip
    header = {"quick": args.quick, "date": time.strftime("%Y-%m-%d"), "seconds": seconds, "seeds": seeds,
              "trials": trials, "repeats": repeats, "eval_seed": args.eval_seed, "note": note,
              "machine": machine,
              "thesis_fraction": args.thesis_fraction}  # fmt: skip
    if args.merge:
        header["note"] += "; experiments run in parts (--merge), the time is the last part's"
    write_json_atomic(args.runs / "reproduce.json", {"header": header, "results": results})
    local = args.runs / "RESULTS.md"
    write_bytes_atomic(local, render_section(results, header, "figures").encode())
    print(f"reproduce: {seconds / 60:.1f} min -> {local}", file=sys.stderr)
    if args.publish:
        args.figures.mkdir(parents=True, exist_ok=True)
        for exp in results.values():
            for name in exp["_figures"]:
                shutil.copyfile(figures / name, args.figures / name)
        prefix = Path(os.path.relpath(args.figures, args.results.resolve().parent)).as_posix()
        publish_section(render_section(results, header, prefix), args.results)
        print(
            f"reproduce: rows merged into {args.results}, figures in {args.figures}",
            file=sys.stderr,
        )
    return 0


def _add_figure(entry: dict[str, Any], name: str) -> None:
    if name not in entry["_figures"]:
        entry["_figures"].append(name)


if __name__ == "__main__":
    sys.exit(main())

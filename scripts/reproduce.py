"""Reproduce the thesis' experiments A-D with its presets and ours; write RESULTS.md (## DQN).

    python scripts/reproduce.py --quick          # tiny budgets, 1 seed, 100 trials: <= 5 min
    python scripts/reproduce.py                  # full budgets, 3 seeds, 3 x 1000 trials
    python scripts/reproduce.py --only D4-T2 --seeds 0 1 2

For every experiment and preset (thesis and ours) and every seed: train
(:func:`learning.dqn.train`, run folder under ``--runs``), then the reliability test
(:func:`learning.evaluate.evaluate`, greedy, trials drawn from ``--eval-seed``,
A* on the same trials as the yardstick). RESULTS.md gets, per experiment, the
thesis' figure next to ours (mean ± std over seeds), the training wall time, the
reward plot of seed 0 and a 3-D plot of one found path among the obstacles. Only
the ``## DQN`` section of RESULTS.md is replaced; other sections are kept.
Everything measured is also in ``<runs>/reproduce.json``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from learning import runs
from learning.dqn import DQNConfig, make_env, train
from learning.evaluate import LatticePlannerPolicy, QPolicy, evaluate, run_trials, trial_seeds
from learning.presets import get_preset

REPO = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Experiment:
    key: str
    title: str
    presets: tuple[str, ...]  #: thesis preset first, then ours
    thesis: str  #: the thesis' reported figure
    target: str  #: issue 5's target
    navigation: bool = True  #: found/collision rates are the headline (else mean return)
    min_found: float | None = None  #: target: mean found rate (fraction) at least this
    max_collisions: float | None = None  #: target: mean collision rate at most this
    min_return: float | None = None  #: target: mean greedy return at least this
    max_train_s: float | None = None  #: target: mean training wall time at most this
    max_path_ratio: float | None = 1.15  #: found paths at most this x A*-optimal (UAV only)
    trials: int | None = None  #: evaluation episodes per repeat when the target names them


def target_met(exp: Experiment, rows: list[dict[str, Any]]) -> str:
    """``met`` / ``missed (why)`` for the mean over seeds; ``n/a`` without a target."""
    if exp.min_found is None and exp.min_return is None:
        return "n/a"
    mean = lambda k: float(np.nanmean([np.nan if r[k] is None else r[k] for r in rows]))  # noqa: E731
    misses = []
    if exp.min_found is not None and not mean("found_path_rate") >= exp.min_found:
        misses.append("found")
    if exp.max_collisions is not None and not mean("collision_rate") <= exp.max_collisions:
        misses.append("collisions")
    if exp.min_return is not None and not mean("mean_return") >= exp.min_return:
        misses.append("return")
    if exp.max_train_s is not None and not mean("train_wall_time_s") <= exp.max_train_s:
        misses.append("time")
    ratios = [r.get("mean_path_ratio") for r in rows]
    ratios = [x for x in ratios if x is not None and np.isfinite(x)]  # none without a found path
    if exp.max_path_ratio is not None and ratios and not np.mean(ratios) <= exp.max_path_ratio:
        misses.append("path ratio")
    return "met" if not misses else f"missed ({', '.join(misses)})"


EXPERIMENTS = (
    Experiment("A", "CartPole (thesis 3.1)", ("thesis-a", "best-a"), "avg reward 195 after ~100 episodes",
               "greedy mean >= 195 over 100 episodes after <= 150 training episodes", navigation=False,
               min_return=195.0, max_path_ratio=None, trials=100),
    # found = reached y_goal; the speed half of the target (>= 80 % of the scripted controller's)
    # is measured by scripts/cubli_margin.py --checkpoint (RESULTS.md, section B)
    Experiment("B", "Cubli (thesis 3.2)", ("thesis-b", "best-b"), "reward rises; some complete turns after ~2000 ep.",
               ">= 90 % of 3 x 100 greedy episodes reach y_goal, at >= 80 % of the scripted speed",
               navigation=False, min_found=0.9, max_path_ratio=None, trials=100),
    Experiment("C", "ArmReach (thesis 3.3)", ("thesis-c-t3", "best-c"), "reaches sigma in each episode",
               ">= 99 % success on 1000 random goals", min_found=0.99, max_path_ratio=None),
    Experiment("D1", "UAV D.1 (0.5 m, no obstacles)", ("thesis-d1", "best-d1"), "path found", ">= 99.9 % found",
               min_found=0.999),
    Experiment("D2", "UAV D.2 (2 m, no obstacles)", ("thesis-d2", "best-d2"), "path found", ">= 99 % found",
               min_found=0.99),
    Experiment("D3", "UAV D.3 (3 m, one 1.5 m cube)", ("thesis-d3", "best-d3"), "path found",
               ">= 99 % found, <= 1 % collisions", min_found=0.99, max_collisions=0.01),
    Experiment("D4-T2", "UAV D.4, delta 0.5 (T2)", ("thesis-d4-t2", "best-d4"), "94.2 % found, 8.5 % collisions, 7 min 14 s",
               ">= 99 % found, <= 1 % collisions, <= 120 s training", min_found=0.99, max_collisions=0.01,
               max_train_s=120.0),
    Experiment("D4-T1", "UAV D.4, delta 0.1 (T1)", ("thesis-d4-t1", "best-d4-t1"), "81 % found, 16.1 % collisions",
               ">= 97 % found, <= 3 % collisions", min_found=0.97, max_collisions=0.03),
)  # fmt: skip

QUICK_STEPS = 4_000  #: --quick: env steps per training run


def quick_config(cfg: DQNConfig) -> DQNConfig:
    """A budget small enough for --quick: 4000 steps, learning after 500."""
    return dataclasses.replace(
        cfg, total_steps=QUICK_STEPS, total_episodes=None, learning_starts=500,
        buffer_size=min(cfg.buffer_size, 20_000), checkpoint_interval=max(QUICK_STEPS, cfg.num_envs),
    )  # fmt: skip


def available(env_id: str) -> str | None:
    """None when ``env_id`` can be made, else why not."""
    try:
        make_env(env_id).close()
    except (gym.error.Error, ImportError, ModuleNotFoundError) as exc:
        return f"{exc.__class__.__name__}: {exc}"
    return None


def run_one(
    cfg: DQNConfig, run_dir: Path, trials: int, repeats: int, eval_seed: int
) -> dict[str, Any]:
    result = train(cfg, run_dir)
    load = os.getloadavg()[0]  # 1-min load average at the end of training (2 cores here)
    report = evaluate(cfg.env_id, QPolicy(result.q_network, result.normaliser), trials=trials,
                      repeats=repeats, seed=eval_seed, env_kwargs=cfg.env_kwargs)  # fmt: skip
    out = {**report.to_dict(), "train_wall_time_s": result.wall_time, "train_steps": result.steps,
           "train_episodes": result.episodes, "run_dir": str(run_dir), "load_average": load}  # fmt: skip
    runs.write_json_atomic(run_dir / "eval.json", out)
    return out


def path_figure(cfg: DQNConfig, run_dir: Path, out_png: Path, eval_seed: int) -> bool:
    """3-D plot of the first found greedy path on the evaluation trials (UAV envs only)."""
    env = make_env(cfg.env_id, cfg.env_kwargs)
    if not hasattr(getattr(env.unwrapped, "task", None), "scene"):
        return False
    policy, _ = QPolicy.from_checkpoint(str(run_dir / "checkpoint.pt"))
    for trial in run_trials(cfg.env_id, policy, trial_seeds(eval_seed, 0, 20), env_kwargs=cfg.env_kwargs,
                            record_waypoints=True):  # fmt: skip
        if trial.found:
            env.reset(seed=trial.seed)
            scene = env.unwrapped.task.scene
            expert = run_trials(cfg.env_id, LatticePlannerPolicy(), np.array([trial.seed]),
                                env_kwargs=cfg.env_kwargs, record_waypoints=True)[0]  # fmt: skip
            paths = {
                "DQN (greedy)": np.asarray(trial.waypoints),
                "A* (lattice-optimal)": np.asarray(expert.waypoints),
            }
            try:
                from sim.plots import plot_path_3d
            except ImportError:
                return False
            plot_path_3d(scene, paths, out_png, title=f"{cfg.env_id}: a found path")
            return True
    return False


def _mean_std(values: list[float], percent: bool, digits: int = 1) -> str:
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], dtype=float)
    if len(v) == 0:
        return "n/a"
    scale, unit = (100.0, " %") if percent else (1.0, "")
    return f"{v.mean() * scale:.{digits}f} ± {v.std() * scale:.{digits}f}{unit}"


def _add_figure(entry: dict[str, Any], figure: Path) -> None:
    if str(figure) not in entry["_figures"]:
        entry["_figures"].append(str(figure))


def _budget(rows: list[dict[str, Any]]) -> str:
    steps = np.mean([r["train_steps"] for r in rows])
    episodes = np.mean([r["train_episodes"] for r in rows])
    return f"{steps / 1000:.0f}k steps, {episodes:.0f} ep., {len(rows)} seed{'s' * (len(rows) > 1)}"


def render_section(results: dict[str, Any], header: dict[str, Any]) -> str:
    lines = ["## DQN", "", f"Written by `python scripts/reproduce.py{' --quick' if header['quick'] else ''}` "
             f"on {header['date']} in {header['seconds'] / 60:.1f} min ({header['note']}). Seeds "
             f"{header['seeds']}; reliability test {header['repeats']} x {header['trials']} greedy trials "
             f"(eval seed {header['eval_seed']}), found = reached the goal within the step limit, collided = "
             "at least one move refused for collision. Mean ± std over training seeds.", ""]  # fmt: skip
    if header.get("thesis_fraction", 1.0) != 1.0:
        lines += [f"Thesis presets trained on {header['thesis_fraction']:g} x their episode budgets "
                  "(reduced, to fit the session); ours on their own budgets.", ""]  # fmt: skip
    lines += ["| exp. | preset | budget | thesis | target | found | collisions | path / A* | mean return "
              "| train wall time | load | target met |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for exp in EXPERIMENTS:
        for name in exp.presets:
            rows = results.get(exp.key, {}).get(name)
            if rows is None:
                continue
            if isinstance(rows, str):
                lines.append(
                    f"| {exp.key} | `{name}` | | {exp.thesis} | {exp.target} | {rows} | | | | | | |"
                )
                continue
            col = lambda k, pct, d=1, rows=rows: _mean_std([r[k] for r in rows], pct, d)  # noqa: E731
            lines.append(
                f"| {exp.key} | `{name}` | {_budget(rows)} | {exp.thesis} | {exp.target} | {col('found_path_rate', True)} | "
                f"{col('collision_rate', True)} | {col('mean_path_ratio', False, 3)} | {col('mean_return', False)} | "
                f"{col('train_wall_time_s', False)} s | {col('load_average', False)} | "
                f"{target_met(exp, rows) if name.startswith('best') else '(thesis preset)'} |"
            )
    lines.append("")
    for exp in EXPERIMENTS:
        figures = results.get(exp.key, {}).get("_figures", [])
        if figures:
            lines += [f"### {exp.key}: {exp.title}", ""]
            lines += [f"![{Path(f).stem}]({f})" for f in figures]
            lines.append("")
    return "\n".join(lines) + "\n"


def write_results(section: str, path: Path) -> None:
    """Replace the ``## DQN`` section of RESULTS.md (or append it), keep the rest."""
    text = path.read_text() if path.is_file() else "# Results\n\n"
    start = text.find("## DQN\n")
    if start < 0:
        text = text.rstrip("\n") + "\n\n" + section
    else:
        end = text.find("\n## ", start + 1)
        text = text[:start] + section + (text[end + 1 :] if end >= 0 else "")
    runs.write_bytes_atomic(path, text.encode())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--quick", action="store_true", help="tiny budgets, 1 seed, 100 trials (<= 5 min)"
    )
    parser.add_argument("--seeds", type=int, nargs="+")
    parser.add_argument("--only", nargs="+", choices=[e.key for e in EXPERIMENTS])
    parser.add_argument("--trials", type=int)
    parser.add_argument("--repeats", type=int)
    parser.add_argument("--eval-seed", type=int, default=2024)
    parser.add_argument("--runs", type=Path, default=REPO / "runs" / "reproduce")
    parser.add_argument("--results", type=Path, default=REPO / "RESULTS.md")
    parser.add_argument("--figures", type=Path, default=REPO / "docs" / "results" / "dqn")
    parser.add_argument(
        "--thesis-fraction",
        type=float,
        default=1.0,
        help="scale the thesis presets' episode budgets (a reduced budget is stated)",
    )
    parser.add_argument("--merge", action="store_true",
                        help="keep the other experiments of <runs>/reproduce.json (runs in parts)")  # fmt: skip
    parser.add_argument("--presets", nargs="+", help="run only these presets of the experiments")
    args = parser.parse_args(argv)
    seeds = args.seeds or ([0] if args.quick else [0, 1, 2])
    trials = args.trials or (100 if args.quick else 1000)
    repeats = args.repeats or (1 if args.quick else 3)
    t0 = time.perf_counter()
    results: dict[str, Any] = {}
    previous = args.runs / "reproduce.json"
    if args.merge and previous.is_file():
        results = json.loads(previous.read_text())["results"]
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
            rows = []
            for seed in seeds:
                run_cfg = dataclasses.replace(quick_config(cfg) if args.quick else cfg, seed=seed)
                if name.startswith("thesis") and args.thesis_fraction != 1.0 and not args.quick:
                    episodes = max(1, round(cfg.total_episodes * args.thesis_fraction))
                    run_cfg = dataclasses.replace(run_cfg, total_episodes=episodes)
                run_dir = args.runs / f"{exp.key}__{name}__{seed}"
                exp_trials = min(trials, exp.trials) if exp.trials else trials
                row = run_one(run_cfg, run_dir, exp_trials, repeats, args.eval_seed)
                rows.append(row)
                print(f"[{exp.key}] {name} seed {seed}: found {row['found_path_rate']:.1%} collisions "
                      f"{row['collision_rate']:.1%} return {row['mean_return']:.2f} "
                      f"({row['train_wall_time_s']:.0f} s)", file=sys.stderr)  # fmt: skip
            results[exp.key][name] = rows
            args.figures.mkdir(parents=True, exist_ok=True)
            seed0 = args.runs / f"{exp.key}__{name}__{seeds[0]}"
            reward_png = args.figures / f"{exp.key}__{name}__reward.png"
            shutil.copyfile(seed0 / "reward.png", reward_png)
            _add_figure(results[exp.key], reward_png.relative_to(args.results.parent))
            if exp.navigation and name == exp.presets[-1]:
                path_png = args.figures / f"{exp.key}__{name}__path.png"
                if path_figure(cfg, seed0, path_png, args.eval_seed):
                    _add_figure(results[exp.key], path_png.relative_to(args.results.parent))
    seconds = time.perf_counter() - t0
    header = {"quick": args.quick, "date": time.strftime("%Y-%m-%d"), "seconds": seconds, "seeds": seeds,
              "trials": trials, "repeats": repeats, "eval_seed": args.eval_seed,
              "note": "2 shared CPU cores, other jobs running: wall times are upper bounds",
              "thesis_fraction": args.thesis_fraction}  # fmt: skip
    if args.merge:
        header["note"] += "; experiments run in parts (--merge), the time is the last part's"
    runs.write_json_atomic(args.runs / "reproduce.json", {"header": header, "results": results})
    write_results(render_section(results, header), args.results)
    print(f"reproduce: {seconds / 60:.1f} min -> {args.results}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())

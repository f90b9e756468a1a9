"""Search a preset's hyperparameters on Ray Tune (ASHA); write the best as a preset file.

    mjpath tune --preset best-d4 --space space.json --samples 16
    mjpath tune --preset best-d4 --space space.json --samples 16 --ray auto --out /shared/tune
    mjpath tune ... --resume                      # continue an interrupted search
    mjpath train --preset-file runs/tune/best.json   # train the winner

The space file and the search are :mod:`learning.experiments.tune`'s. Each trial evaluates its
greedy policy every ``--eval-every`` env steps on ``--eval-trials`` fixed trials;
ASHA stops the weaker ones. ``<out>/<name>/`` holds Tune's experiment (what
``--resume`` restores) and ``search.json``; the best trial that ran its whole
budget is written to ``--best`` (default ``<out>/best.json``). A bad space fails
with one line before any trial starts.
"""

from __future__ import annotations

import sys
from pathlib import Path

from learning.experiments.sweep import SweepError
from learning.experiments.tune import Search, TuneInterrupted, load_space, run_search, write_best
from mjpath.parser import ArgumentParser, preset_arg
from sim.io.limits import MAX_SEARCH_SAMPLES, MAX_STEPS, MAX_TRIALS, bounded_int


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="best-d4", type=preset_arg, metavar="NAME",
                        help="any preset of mjpath train (--experimental ones too)")  # fmt: skip
    parser.add_argument(
        "--space", type=Path, required=True, help="space JSON (see learning.experiments.tune)"
    )
    parser.add_argument("--samples", type=bounded_int(MAX_SEARCH_SAMPLES), default=8, help="trials")
    parser.add_argument(
        "--steps", type=bounded_int(MAX_STEPS), help="env steps per trial (default: the preset's)"
    )
    parser.add_argument("--eval-every", type=bounded_int(MAX_STEPS), default=20_000,
                        help="env steps between evaluations / ASHA decisions (the sync interval)")  # fmt: skip
    parser.add_argument("--eval-trials", type=bounded_int(MAX_TRIALS), default=200)
    parser.add_argument("--eval-seed", type=int, default=2024)
    parser.add_argument("--seed", type=int, default=0, help="sampling seed and training seed")
    parser.add_argument(
        "--grace", type=bounded_int(MAX_STEPS), help="ASHA grace period in env steps"
    )
    parser.add_argument("--max-failures", type=bounded_int(100, minimum=0), default=2)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="a fixed DQNConfig override for every trial (JSON value)")  # fmt: skip
    parser.add_argument("--out", type=Path, default=Path("runs/tune"), help="Tune's storage folder")
    parser.add_argument("--name", default="tune", help="the experiment's folder under --out")
    parser.add_argument("--best", type=Path, help="preset file to write (default <out>/best.json)")
    parser.add_argument("--ray", nargs="?", const="local", metavar="auto|ADDRESS",
                        help="no value = a local Ray ($RAY_ADDRESS if set), auto/ADDRESS = a cluster")  # fmt: skip
    parser.add_argument("--resume", action="store_true", help="restore the search in <out>/<name>")
    args = parser.parse_args(argv)
    try:
        search = Search(args.preset, load_space(args.space), args.samples, args.out, args.name,
                        args.steps, args.eval_every, args.eval_trials, args.eval_seed, args.seed,
                        args.grace, args.max_failures, tuple(args.set))  # fmt: skip
        summary = run_search(search, args.ray, resume=args.resume)
        best_path = args.best or args.out / "best.json"
        preset = write_best(search, summary, best_path)
    except TuneInterrupted as exc:
        print(f"mjpath tune: {exc}", file=sys.stderr)
        return 130
    except SweepError as exc:
        print(f"mjpath tune: error: {exc}", file=sys.stderr)
        return 1
    for t in summary["trials"]:
        state = "error" if t["error"] else ("full" if t["final"] else "stopped")
        found = "n/a" if t["found_rate"] is None else f"{t['found_rate']:.1%}"
        print(f"{state:8} {found:>7} at {t['env_steps']} steps  {t['params']}")
    print(f"tune: best {preset.notes} -> {best_path}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())

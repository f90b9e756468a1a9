"""``mjpath <verb> [args]``: the testbed's one command line.

Each verb is a module of :mod:`mjpath.commands` with ``main(argv) -> int``;
``mjpath <verb> --help`` documents it. Exit codes are the verb's: 0 success,
1 a user error (one line on stderr, nothing half-written), 2 bad arguments.
"""

from __future__ import annotations

import importlib
import sys

from sim.io.atomic import OutputError

#: verb -> (module in mjpath.commands, one line for ``mjpath --help``)
VERBS: dict[str, tuple[str, str]] = {
    "scene": ("scene", "make, validate or describe a scene JSON"),
    "plan": ("plan", "plan a path on a scene (A*, RRT family, PRM) into a path file"),
    "replay": ("replay", "fly a path file in MuJoCo dynamics and report"),
    "render": ("render", "film a path, planners side by side, or a trained policy"),
    "train": ("train", "train a learner: DQN (any env), BC / DAgger (navigator, UAV)"),
    "evaluate": ("evaluate", "the reliability test for any checkpoint or a planner"),
    "reproduce": ("reproduce", "the thesis' experiments A-D, thesis presets and ours"),
    "sweep": ("sweep", "a grid of presets x seeds x overrides, serially or as Ray tasks"),
    "tune": ("tune", "hyperparameter search on Ray Tune (ASHA), best config as a preset file"),
    "results": ("results", "RESULTS' tables: arm planners, quadrotor flights, the Cubli yardstick"),
    "report": ("report", "write index.html for a run folder (tables, plots, videos inline)"),
    "movingai": ("movingai", "solve MovingAI scenarios and check their optimal lengths"),
    "dataset": ("dataset", "A*-expert datasets for the 2-D navigator"),
    "convert": ("convert", "convert a pickled mjpath 0.1 checkpoint you trust"),
    "sensing": ("sensing", "the fly-by-sensing table: baselines and learners in clutter, wind"),
    "bench": ("bench", "benchmarks, side by side with their baselines"),
}


def usage() -> str:
    width = max(map(len, VERBS))
    lines = ["usage: mjpath <verb> [args]   (mjpath <verb> --help for each)", "", "verbs:"]
    lines += [f"  {verb:<{width}}  {about}" for verb, (_, about) in VERBS.items()]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(usage())
        return 0 if argv else 2
    verb, rest = argv[0], argv[1:]
    if verb not in VERBS:
        print(f"mjpath: unknown verb {verb!r}; one of: {', '.join(VERBS)}", file=sys.stderr)
        return 2
    module = importlib.import_module(f"mjpath.commands.{VERBS[verb][0]}")
    sys.argv[0] = f"mjpath {verb}"  # argparse names the verb in usage and errors
    try:
        return int(module.main(rest) or 0)
    except OutputError as exc:  # any verb: an output path that cannot be written
        print(f"mjpath {verb}: error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())

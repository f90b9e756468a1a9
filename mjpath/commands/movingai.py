"""Check our grid A* against a MovingAI benchmark: every query's optimal length.

    mjpath movingai --map M.map --scen M.map.scen [--json out.json]

Solves every query 8-connected with sqrt(2) diagonals and no corner cutting, and
compares with the file's optimal length (relative tolerance 1e-5; length 0 with
start != goal = unreachable). Exit status: 0 all match, 1 any mismatch, 2 bad input
(missing or malformed file: one message on stderr, no JSON written).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from mjpath.parser import ArgumentParser
from planners import astar, movingai
from sim.io.atomic import write_json_atomic


def _parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--map", required=True, type=Path, help="MovingAI .map file")
    p.add_argument("--scen", required=True, type=Path, help="MovingAI .scen file for that map")
    p.add_argument("--json", type=Path, default=None, help="write the summary + mismatches here")
    p.add_argument(
        "--landmarks",
        type=int,
        default=movingai.DEFAULT_LANDMARKS,
        help="ALT landmarks (0 = plain A*; default %(default)s)",
    )
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = _parse_args(argv)
    try:
        grid = movingai.read_map(args.map)
        queries = movingai.read_scenario(args.scen)
        astar.warm_up()  # JIT/cache loading stays out of the timings
        search = movingai.make_search(grid, landmarks=args.landmarks)
        results = movingai.solve_scenario(grid, queries, search=search)
    except (OSError, movingai.MovingAIFormatError, ValueError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        where = f": {exc.filename}" if isinstance(exc, OSError) and exc.filename else ""
        print(f"mjpath movingai: error: {reason}{where}", file=sys.stderr)
        return 2

    summary = movingai.summarize(results, preprocess_s=search.preprocess_s)
    bad = [r for r in results if not r.matches]
    for r in bad:
        q = r.query
        print(
            f"MISMATCH line {q.line}: ({q.start_x},{q.start_y})->({q.goal_x},{q.goal_y}) "
            f"expected {q.optimal_length:g}, got {r.length:g}"
        )
    print(
        f"{grid.name}: {summary['queries']} queries, {summary['mismatches']} mismatches, "
        f"median {summary['median_ms']:.3f} ms, p99 {summary['p99_ms']:.3f} ms, "
        f"total {summary['total_s']:.2f} s (landmarks {search.landmarks}, "
        f"preprocess {summary['preprocess_s']:.2f} s)"
    )
    if args.json is not None:
        payload = {
            "map": str(args.map),
            "scen": str(args.scen),
            "landmarks": search.landmarks,
            **summary,
            "mismatched": [
                {
                    "line": r.query.line,
                    "start": [r.query.start_x, r.query.start_y],
                    "goal": [r.query.goal_x, r.query.goal_y],
                    "expected": r.query.optimal_length,
                    "got": r.length if r.success else None,
                }
                for r in bad
            ],
        }
        try:
            write_json_atomic(args.json, payload)
        except OSError as exc:
            print(
                f"mjpath movingai: error: cannot write {args.json}: {exc.strerror}", file=sys.stderr
            )
            return 2
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())

"""Run a grid of training cells (presets x seeds x overrides), serially or on Ray.

    mjpath sweep --grid grid.json                  # one cell after another, here
    mjpath sweep --grid grid.json --ray            # Ray tasks on this machine's cores
    mjpath sweep --grid grid.json --ray auto       # on the cluster of `ray start --head`

The grid format is :mod:`learning.experiments.sweep`'s. Each cell trains into
``<runs>/<exp>__<preset>__<seed>[__v<i>]/`` and writes its ``eval.json``; the
sweep writes ``<runs>/sweep.json`` (the grid and every row) and ``<runs>/SUMMARY.md``,
prints progress as cells finish and the summary table at the end. A grid with an
unknown preset, env or field fails with one line before any cell starts. With
``--ray`` the run folder must be on storage every node sees.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from learning.experiments.sweep import (
    SweepError,
    load_grid,
    progress_printer,
    run_on_ray,
    run_serial,
    summary_table,
)
from mjpath.parser import ArgumentParser
from sim.io.atomic import write_bytes_atomic, write_json_atomic
from sim.io.limits import bounded_int


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--grid", type=Path, required=True, help="grid JSON (see learning.experiments.sweep)"
    )
    parser.add_argument("--runs", type=Path, default=Path("runs/sweep"),
                        help="run folder: one folder per cell, sweep.json, SUMMARY.md")  # fmt: skip
    parser.add_argument("--ray", nargs="?", const="local", metavar="auto|ADDRESS",
                        help="run the cells as Ray tasks: no value = a local Ray on this machine's "
                             "cores ($RAY_ADDRESS if set), auto/ADDRESS = a cluster's head")  # fmt: skip
    parser.add_argument("--max-retries", type=bounded_int(100, minimum=0), default=3,
                        help="with --ray: retries of a cell whose worker died (resumed exactly)")  # fmt: skip
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    try:
        cells = load_grid(args.grid, args.runs)
        on_row = progress_printer(cells)
        if args.ray is None:
            rows = run_serial(cells, on_row)
        else:
            rows = run_on_ray(cells, args.ray, max_retries=args.max_retries, on_row=on_row)
    except SweepError as exc:
        print(f"mjpath sweep: error: {exc}", file=sys.stderr)
        return 1
    seconds = time.perf_counter() - t0
    table = summary_table(cells, rows)
    grid = json.loads(args.grid.read_text())
    write_json_atomic(args.runs / "sweep.json", {"grid": grid, "seconds": seconds,
                           "ray": args.ray, "rows": rows})  # fmt: skip
    write_bytes_atomic(args.runs / "SUMMARY.md", table.encode())
    print(table, end="")
    print(f"sweep: {len(cells)} cells in {seconds:.0f} s -> {args.runs}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())

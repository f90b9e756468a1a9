"""Run the benchmarks: ``mjpath bench NAME|all [--json F] [options of NAME]``.

Each benchmark lives in ``mjpath/benchmarks/<name>.py`` with ``run() -> dict``
and ``main()`` (prints a table, returns the numbers that ``--json`` writes); a
``main(argv)`` takes options of its own (``mjpath bench dqn --steps 20000``): every benchmark
has size options whose defaults are the published run, and small values of them are what
``tests/test_benchmarks_run.py`` runs each benchmark with. Figures are ratios or medians measured side by
side in one run; the machine is shared, so compare ratios, not absolutes. The
``--json`` file holds each benchmark's numbers under its name and, under ``"machine"``,
the machine, the package versions and the git commit they were measured with
(:func:`mjpath.machine.machine_facts`, the load at start and at end).
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import sys

from mjpath import benchmarks
from mjpath.machine import machine_facts, with_end_load
from mjpath.parser import ArgumentParser
from sim.io.atomic import write_json_atomic


def available() -> list[str]:
    return sorted(m.name for m in pkgutil.iter_modules(benchmarks.__path__))


#: benchmarks ``all`` leaves out, and why: each is a study of its own, run by name
NOT_IN_ALL = {
    "time_to_99": "trains every learner, the SB3 / SBX peers too, to 99 % on 3 seeds (~1 h on 2 cores)"
}


def main(argv: list[str] | None = None) -> int:
    names = available()
    parser = ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("name", choices=[*names, "all"])
    parser.add_argument("--json", help="also write the numbers to this JSON file")
    args, extra = parser.parse_known_args(argv)
    start = machine_facts()
    results = {}
    for name in [n for n in names if n not in NOT_IN_ALL] if args.name == "all" else [args.name]:
        run = importlib.import_module(f"mjpath.benchmarks.{name}").main
        takes_options = bool(inspect.signature(run).parameters)
        if extra and not takes_options:
            parser.error(f"{name} takes no options of its own: {' '.join(extra)}")
        print(f"== {name} ==")
        results[name] = run(extra) if takes_options else run()
    if args.json:
        write_json_atomic(args.json, {"machine": with_end_load(start), **results})
    return 0


if __name__ == "__main__":
    sys.exit(main())

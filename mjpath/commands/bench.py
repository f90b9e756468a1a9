"""Run the benchmarks: ``mjpath bench [world|planners_grid|envs|render|dqn|all] [--json F]``.

Each benchmark lives in ``mjpath/benchmarks/<name>.py`` with ``run() -> dict``
and ``main()`` (prints a table). Figures are ratios or medians measured side by
side in one run; the machine is shared, so compare ratios, not absolutes.
"""

from __future__ import annotations

import importlib
import pkgutil
import sys

from mjpath import benchmarks
from mjpath.parser import ArgumentParser
from sim.atomic import write_json_atomic


def available() -> list[str]:
    return sorted(m.name for m in pkgutil.iter_modules(benchmarks.__path__))


def main(argv: list[str] | None = None) -> int:
    names = available()
    parser = ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("name", choices=[*names, "all"])
    parser.add_argument("--json", help="also write the numbers to this JSON file")
    args = parser.parse_args(argv)
    results = {}
    for name in names if args.name == "all" else [args.name]:
        print(f"== {name} ==")
        results[name] = importlib.import_module(f"mjpath.benchmarks.{name}").main()
    if args.json:
        write_json_atomic(args.json, results)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Write index.html beside a run folder's outputs: tables, plots and videos on one page.

    mjpath report RUN_DIR [--name index.html] [--title TEXT]

RUN_DIR is any folder the project writes: a DQN or BC / DAgger run (its eval.json
and metrics.csv), a sweep or reproduce folder (one row per cell), a tune search
(search.json, best.json), or the demo's. Shows the evaluations, the tune trials,
the reliability table (reliability.json), the flown paths (replay_*.json), the
training curves (metrics.csv), the path plot, the reward curves, other figures and
every video inline; links
are relative, so the folder can be copied or served as it is. Prints the page's
path. Exit 0 on success; 1 with one line on stderr when RUN_DIR is not a folder,
holds nothing to show or a file in it cannot be read (nothing is written).
"""

from __future__ import annotations

import sys
from pathlib import Path

from learning.experiments.report import REPORT_NAME, ReportError, write_report
from mjpath.parser import ArgumentParser


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path, metavar="RUN_DIR")
    parser.add_argument("--name", default=REPORT_NAME, help="file name of the page")
    parser.add_argument("--title", help="page title (default: the folder's name)")
    args = parser.parse_args(argv)
    try:
        out = write_report(args.run_dir, name=args.name, title=args.title)
    except ReportError as exc:
        print(f"mjpath report: error: {exc}", file=sys.stderr)
        return 1
    print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())

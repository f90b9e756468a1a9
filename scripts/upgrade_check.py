"""What `make upgrade` prints: which locked packages moved, and which headline numbers.

    python scripts/upgrade_check.py lock-diff OLD.lock NEW.lock
    python scripts/upgrade_check.py headline DIR      # measure on the installed stack
    python scripts/upgrade_check.py compare BEFORE_DIR AFTER_DIR

The headline is a short, seeded check (about 30 s on 2 cores): two tiny trainings and
their reliability tests (`mjpath reproduce --quick` on A/best-a and D1/best-d1) plus
the grid A*'s exactness on every MovingAI query of the carried maps. Same seeds on the
same stack give the same numbers, so any figure that moves was moved by the upgrade.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
ENTRY = re.compile(r"^([A-Za-z0-9][A-Za-z0-9._-]*)==(\S+)", re.M)
CELLS = (("A", "best-a"), ("D1", "best-d1"))
METRICS = ("found_path_rate", "collision_rate", "mean_return", "mean_steps", "train_steps")


def read_lock(path: Path) -> dict[str, str]:
    """``{lower-case name: version}`` of a pip-compile lock."""
    return {m[1].lower().replace("_", "-"): m[2] for m in ENTRY.finditer(path.read_text())}


def lock_diff(old: dict[str, str], new: dict[str, str]) -> list[str]:
    """One line per package that moved, appeared or went; empty when nothing did."""
    lines = []
    for name in sorted(old.keys() | new.keys()):
        a, b = old.get(name), new.get(name)
        if a != b:
            lines.append(f"  {name}: {a or '(absent)'} -> {b or '(removed)'}")
    return lines


def movingai_exactness() -> dict[str, int]:
    """``{map: mismatching queries}`` over every query of each carried scenario."""
    sys.path.insert(0, str(REPO))
    from planners.movingai import read_map, read_scenario, solve_scenario, summarize
    from sim.core.paths import external_data_dir

    root = external_data_dir()
    if root is None:
        raise SystemExit("upgrade_check: no tests/data or $MJPATH_DATA: run from a checkout")
    out = {}
    for scen in sorted((root / "movingai").glob("*.scen")):
        if scen.name.startswith("AcrosstheCape"):
            continue  # 2940 queries on 768x768: bench planners_grid's job, not a short check
        queries = read_scenario(scen)
        grid = read_map(root / "movingai" / Path(queries[0].map_name).name)
        out[scen.name] = summarize(solve_scenario(grid, queries))["mismatches"]
    return out


def headline(out: Path) -> dict[str, float | int]:
    """Run the short check into ``out``; writes and returns ``out/headline.json``."""
    only = [key for key, _ in CELLS]
    presets = [name for _, name in CELLS]
    cmd = [sys.executable, "-m", "mjpath.cli", "reproduce", "--quick", "--only", *only,
           "--presets", *presets, "--runs", str(out / "reproduce")]  # fmt: skip
    subprocess.run(cmd, check=True, cwd=REPO)
    results = json.loads((out / "reproduce" / "reproduce.json").read_text())["results"]
    numbers: dict[str, float | int] = {}
    for key, name in CELLS:
        row = results[key][name][0]
        for metric in METRICS:
            numbers[f"{key}/{name} {metric}"] = row[metric]
    for scen, bad in movingai_exactness().items():
        numbers[f"MovingAI {scen} mismatches"] = bad
    (out / "headline.json").write_text(json.dumps(numbers, indent=1, sort_keys=True))
    return numbers


def compare(before: dict, after: dict) -> list[str]:
    """One line per headline number, marked when it moved."""
    lines = []
    for key in sorted(before.keys() | after.keys()):
        a, b = before.get(key), after.get(key)
        mark = "  " if a == b else "* "
        lines.append(f"{mark}{key}: {a} -> {b}")
    return lines


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) == 3 and argv[0] == "lock-diff":
        moved = lock_diff(read_lock(Path(argv[1])), read_lock(Path(argv[2])))
        print(f"lock: {len(moved)} package(s) moved" + "".join(f"\n{line}" for line in moved))
        return 0
    if len(argv) == 2 and argv[0] == "headline":
        headline(Path(argv[1]))
        return 0
    if len(argv) == 3 and argv[0] == "compare":
        a, b = (json.loads((Path(d) / "headline.json").read_text()) for d in argv[1:])
        lines = compare(a, b)
        moved = sum(line.startswith("*") for line in lines)
        print(f"headline: {moved} of {len(lines)} number(s) moved (marked *):")
        print("\n".join(lines))
        return 0
    print("upgrade_check: error: give lock-diff OLD NEW, headline DIR or compare BEFORE AFTER",
          file=sys.stderr)  # fmt: skip
    return 2


if __name__ == "__main__":
    sys.exit(main())

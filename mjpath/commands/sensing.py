"""``mjpath sensing``: the fly-by-sensing table on ``mjpath/UavClutter-v0``.

    mjpath sensing --out runs/sensing                       # every baseline, 3 x 3 cells, both vehicles
    mjpath sensing --vehicles quadrotor --densities medium --winds 2 --trials 1000 \\
        --checkpoint dagger=runs/clutter_dagger/checkpoint.safetensors --out runs/q

Every policy meets the same held-out layouts in every cell (seed ``--seed``); a row
gives success, collisions, timeouts, time to goal, path length over the optimum and
minimum clearance (:mod:`learning.evaluation.clutter`). Baselines (``--policies``):
``straight`` (ignores the rays: the task needs sensing), ``privileged`` (A* on the
true lattice every interval: :class:`~learning.evaluation.clutter_baselines.PrivilegedAStar`),
``privileged-margin`` (the same keeping 0.1 m more clearance where it can: DAgger's
expert), ``sense-plan-act`` (an online occupancy map from the same rays, A*
replanned every interval, inflated by 0.2 m: the classical peer). ``--checkpoint
NAME=FILE`` adds a learned policy (any checkpoint of an ``mjpath/UavClutter-v0`` run,
read by the one loader). ``--out`` gets table.json, table.md and success_vs_wind.png;
``--film NAME`` adds NAME_flight.mp4 (that policy on the first cell's first layout,
its rays drawn: :mod:`learning.evaluation.clutter_video`) and NAME_frame.png.
``--rows-from FILE`` joins an earlier run's table.json (same ``--seed`` and ``--trials``,
so the same layouts) to this one's table and plot: its rows of the cells run here, for
the policies not run here, so a new learner's row can be added to a table that took an
hour without rerunning the others. Exit 1 with one line on a user error.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from learning.evaluation.clutter import ENV_ID, StraightToGoal
from learning.evaluation.clutter_baselines import PrivilegedAStar, SensePlanAct
from learning.evaluation.clutter_table import cells, markdown, plot_success, run_table
from learning.evaluation.clutter_video import film_clutter_episode
from learning.evaluation.harness import trial_seeds
from learning.evaluation.policies import load_policy
from learning.experiments.checkpoint_file import CheckpointError
from learning.imitation.clutter.expert import ExpertPolicy
from mjpath.parser import ArgumentParser
from sim.io.atomic import write_bytes_atomic, write_json_atomic
from sim.io.limits import MAX_TRIALS, bounded_int
from sim.render.gl import RenderError

#: the sense-plan-act map's inflation (m): the collision radius plus about half a cell
#: (with the collision radius alone it collided in 28-43 % of medium-density episodes)
SPA_RADIUS = 0.2
#: the clearance (m) the privileged-margin row keeps where it can
MARGIN = 0.1
BASELINES = {
    "straight": StraightToGoal,
    "privileged": PrivilegedAStar,
    "privileged-margin": lambda: ExpertPolicy(MARGIN),
    "sense-plan-act": lambda: SensePlanAct(SPA_RADIUS),
}


def _checkpoint(spec: str):
    name, sep, path = spec.partition("=")
    if not sep or not name or not path:
        raise ValueError(f"--checkpoint {spec!r}: expected NAME=FILE")
    policy, payload = load_policy(path)
    if payload["env_id"] != ENV_ID:
        raise ValueError(f"--checkpoint {path}: env_id = {payload['env_id']!r}, not {ENV_ID}")
    policy.name = name  # the row's name, in the film's caption too
    return name, lambda: policy


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog="mjpath sensing", description=__doc__.splitlines()[0])
    parser.add_argument("--vehicles", nargs="+", choices=["point", "quadrotor"],
                        default=["point", "quadrotor"])  # fmt: skip
    parser.add_argument("--densities", nargs="+", default=["low", "medium", "high"])
    parser.add_argument("--winds", nargs="+", type=float, default=[0.0, 2.0, 4.0],
                        help="gust intensities (m/s)")  # fmt: skip
    parser.add_argument("--policies", nargs="*", choices=list(BASELINES), default=list(BASELINES))
    parser.add_argument("--checkpoint", action="append", default=[], metavar="NAME=FILE")
    parser.add_argument("--trials", type=bounded_int(MAX_TRIALS), default=1000)
    parser.add_argument("--seed", type=int, default=2024)
    parser.add_argument("--out", type=Path, metavar="DIR")
    parser.add_argument(
        "--film", metavar="NAME", help="film this policy of the table (needs --out)"
    )
    parser.add_argument("--rows-from", type=Path, metavar="FILE",
                        help="an earlier run's table.json whose other policies' rows join this table")  # fmt: skip
    args = parser.parse_args(argv)
    try:
        policies = {name: BASELINES[name] for name in args.policies}
        for spec in args.checkpoint:
            name, make = _checkpoint(spec)
            policies[name] = make
        if not policies:
            raise ValueError("no policy: give --policies or --checkpoint")
        if args.film is not None and (args.film not in policies or args.out is None):
            raise ValueError(f"--film {args.film}: needs --out and one of {', '.join(policies)}")
        table = cells(args.vehicles, [_density(d) for d in args.densities], args.winds)
        earlier = (
            [] if args.rows_from is None else read_rows(args.rows_from, args.seed, args.trials)
        )
        print(markdown([]).rstrip())
        rows = run_table(policies, table, args.trials, args.seed, log=print)
        rows = join_rows(earlier, rows, table)
    except (ValueError, CheckpointError) as exc:
        print(f"mjpath sensing: error: {exc}", file=sys.stderr)
        return 1
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        write_json_atomic(args.out / "table.json", {"env_id": ENV_ID, "seed": args.seed,
                                                     "trials": args.trials, "rows": rows})  # fmt: skip
        write_bytes_atomic(args.out / "table.md", markdown(rows).encode())
        plot_success(rows, str(args.out / "success_vs_wind.png"), title="UavClutter-v0")
        print(f"-> {args.out}/table.json, table.md, success_vs_wind.png")
    if args.film is not None:
        seed = int(trial_seeds(args.seed, 0, 1)[0])
        try:
            film = film_clutter_episode(policies[args.film](), table[0], seed,
                                        args.out / f"{args.film}_flight.mp4",
                                        args.out / f"{args.film}_frame.png")  # fmt: skip
        except RenderError as exc:
            print(f"mjpath sensing: error: film not written: {exc}", file=sys.stderr)
            return 1
        print(f"-> {film['video']} ({film['steps']} steps, {film['outcome']})")
    return 0


#: the fields every row of a table.json has (learning.evaluation.clutter_table.run_table)
ROW_FIELDS = ("vehicle", "density", "wind", "policy", "trials", "success_rate",
              "collision_rate", "timeout_rate", "mean_time_to_goal_s", "mean_path_ratio",
              "mean_min_clearance_m")  # fmt: skip


def read_rows(path: Path, seed: int, trials: int) -> list[dict]:
    """The rows of an earlier table.json; ValueError naming the file and what is wrong."""
    try:
        raw = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"--rows-from {path}: cannot read a table ({exc})") from None
    if not isinstance(raw, dict) or not isinstance(raw.get("rows"), list):
        raise ValueError(f"--rows-from {path}: expected a table.json with a 'rows' list")
    if raw.get("env_id") != ENV_ID:
        raise ValueError(f"--rows-from {path}: env_id is {raw.get('env_id')!r}, not {ENV_ID}")
    for field, want in (("seed", seed), ("trials", trials)):
        if raw.get(field) != want:
            raise ValueError(f"--rows-from {path}: {field} is {raw.get(field)!r}, this run's is "
                             f"{want}: not the same layouts")  # fmt: skip
    for k, row in enumerate(raw["rows"]):
        if not isinstance(row, dict) or any(f not in row for f in ROW_FIELDS):
            raise ValueError(f"--rows-from {path}: rows[{k}] lacks one of {', '.join(ROW_FIELDS)}")
        if not isinstance(row["policy"], str) or not all(
            isinstance(row[f], int | float) and not isinstance(row[f], bool)
            for f in ROW_FIELDS if f not in ("vehicle", "density", "policy")
        ):  # fmt: skip
            raise ValueError(f"--rows-from {path}: rows[{k}] has a field of the wrong type")
    return raw["rows"]


def join_rows(earlier: list[dict], rows: list[dict], table: list[dict]) -> list[dict]:
    """Per cell of ``table``: the earlier rows of the policies not run now, then this run's."""

    def key(row: dict) -> tuple:
        return (row["vehicle"], row["density"], float(row["wind"]))

    fresh = {r["policy"] for r in rows}
    joined = []
    for cell in table:
        joined += [r for r in earlier if key(r) == key(cell) and r["policy"] not in fresh]
        joined += [r for r in rows if key(r) == key(cell)]
    return joined


def _density(text: str) -> str | float:
    try:
        return float(text)
    except ValueError:
        return text


if __name__ == "__main__":
    sys.exit(main())

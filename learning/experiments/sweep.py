"""Grids of experiment cells, run serially or as Ray tasks that survive a killed worker.

A :class:`Cell` is one (experiment, preset, seed, overrides) training plus its
reliability test, i.e. one :func:`learning.experiments.cell.run_cell`. A grid file
(:func:`load_grid`) is the product of presets, seeds and override variants::

    {"experiments": ["D1", "D2"],          # registry keys: their presets (optional)
     "presets": ["best-d1", "best-d2"],    # or presets by name (filter with experiments)
     "seeds": [0, 1, 2],
     "variants": [{}, {"learning_rate": 5e-4, "env_kwargs": {"max_steps": 50}}],
     "quick": false, "trials": 100, "repeats": 1, "eval_seed": 2024}

Every cell is checked (names, fields, values, env) before anything runs, so a bad
grid fails with one line and starts no task.

On Ray (:func:`run_on_ray`) each cell is a task asking for ``num_cpus`` = the
preset's torch threads, with ``max_retries``. A retried task resumes from its run
folder's last sync point (:mod:`learning.dqn.train`'s exact resume), so a killed worker
loses at most one ``checkpoint_interval`` and the final checkpoint and metrics.csv
are byte-identical to an uninterrupted run. The run folder must therefore be on
storage every node sees (Ray >= 2.7 syncs nothing to the head). Which attempt a
task is, is kept in ``run_dir/attempts.json`` under the sweep's token: a first
attempt starts fresh even when the folder holds an older run. The rows come back
through Ray (and are in each ``eval.json`` too).
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import os
import sys
import time
import uuid
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from learning.dqn.config import (
    DQNConfig,
    config_from_dict,
    config_to_dict,
    max_torch_threads,
    validate_config,
)
from learning.dqn.presets import apply_overrides, get_preset
from learning.experiments.registry import EXPERIMENTS, available, get_experiment, quick_config
from sim.io.atomic import write_json_atomic
from sim.io.limits import (
    MAX_GRID_CELLS,
    MAX_GRID_SEEDS,
    MAX_GRID_VARIANTS,
    MAX_REPEATS,
    MAX_SETTINGS_BYTES,
    MAX_TRIALS,
    check_count,
    read_json_file,
)

GRID_KEYS = (
    "experiments",
    "presets",
    "seeds",
    "variants",
    "quick",
    "trials",
    "repeats",
    "eval_seed",
)
ATTEMPTS_NAME = "attempts.json"
OnRow = Callable[[int, dict[str, Any]], None]


class SweepError(ValueError):
    """A grid that cannot run, or a cell that failed on every attempt (one line)."""


@dataclass(frozen=True)
class Cell:
    """One grid cell: train ``config`` into ``run_dir``, then the reliability test."""

    key: str  #: experiment key (``D1``), or ``-`` for a preset outside the registry
    preset: str
    seed: int
    config: DQNConfig  #: the full configuration (seed and overrides applied)
    run_dir: Path
    trials: int  #: evaluation episodes per repeat
    repeats: int
    eval_seed: int
    variant: int = 0  #: index into the grid's override variants

    @property
    def label(self) -> str:
        extra = f" v{self.variant}" if self.variant else ""
        return f"{self.key} {self.preset} seed {self.seed}{extra}"

    @property
    def num_cpus(self) -> int:
        """CPUs the task reserves: the threads :func:`learning.dqn.train.train` will use."""
        return min(self.config.torch_threads, max_torch_threads(self.config.torch_threads))


# --- grids -------------------------------------------------------------------------------
def load_grid(path: Path, runs_root: Path) -> list[Cell]:
    """The cells of the grid file ``path`` (SweepError naming the file and field)."""
    if not Path(path).is_file():
        raise SweepError(f"{path}: no such grid file")
    spec = read_json_file(path, MAX_SETTINGS_BYTES, "a grid file", SweepError)
    try:
        return grid_cells(spec, runs_root)
    except SweepError as exc:
        raise SweepError(f"{path}: {exc}") from None


def grid_cells(spec: Any, runs_root: Path) -> list[Cell]:
    """The cells of a grid (see the module docstring), every one checked."""
    if not isinstance(spec, dict):
        raise SweepError("a grid is a JSON object")
    unknown = sorted(set(spec) - set(GRID_KEYS))
    if unknown:
        raise SweepError(
            f"unknown grid field(s) {', '.join(unknown)}; known: {', '.join(GRID_KEYS)}"
        )
    keys = _str_list(spec, "experiments")
    for key in keys:
        _user(lambda key=key: get_experiment(key), "experiments")
    presets = _str_list(spec, "presets")
    for name in presets:
        _user(lambda name=name: get_preset(name), "presets")
    if not keys and not presets:
        raise SweepError("a grid needs experiments or presets")
    pairs = [(e.key, p) for e in EXPERIMENTS if e.key in keys for p in e.presets
             if not presets or p in presets]  # fmt: skip
    if not keys:
        owner = {p: e.key for e in EXPERIMENTS for p in e.presets}
        pairs = [(owner.get(p, "-"), p) for p in presets]
    if not pairs:
        raise SweepError("presets: none of them belongs to the experiments named")
    seeds = spec.get("seeds", [0])
    if isinstance(seeds, list):
        check_count(
            "seeds", len(seeds), MAX_GRID_SEEDS, f"a list of {len(seeds):,} seeds", SweepError
        )
    if not isinstance(seeds, list) or not seeds or not all(_is_int(s) for s in seeds):
        raise SweepError(f"seeds: expected a list of integers, got {_short(seeds)}")
    variants = spec.get("variants", [{}])
    if isinstance(variants, list):
        check_count("variants", len(variants), MAX_GRID_VARIANTS,
                    f"a list of {len(variants):,} variants", SweepError)  # fmt: skip
    if (
        not isinstance(variants, list)
        or not variants
        or not all(isinstance(v, dict) for v in variants)
    ):
        raise SweepError("variants: expected a list of objects {field: value}")
    n_cells = len(pairs) * len(seeds) * len(variants)
    check_count("grid", n_cells, MAX_GRID_CELLS,
                f"{len(pairs)} presets x {len(seeds)} seeds x {len(variants)} variants = "
                f"{n_cells:,} cells", SweepError)  # fmt: skip
    quick = spec.get("quick", False)
    if not isinstance(quick, bool):
        raise SweepError(f"quick: expected true or false, got {quick!r}")
    counts = {}
    for name, default, low, high in (("trials", 100, 1, MAX_TRIALS), ("repeats", 1, 1, MAX_REPEATS),
                                     ("eval_seed", 2024, 0, 2**63 - 1)):  # fmt: skip
        value = spec.get(name, default)
        if not _is_int(value) or value < low:
            raise SweepError(f"{name}: expected an integer >= {low}, got {_short(value)}")
        check_count(name, value, high, f"{value:,}", SweepError)
        counts[name] = value
    cells = []
    for (key, name), seed, (v, variant) in itertools.product(pairs, seeds, enumerate(variants)):
        cfg = get_preset(name).config
        cfg = dataclasses.replace(quick_config(cfg) if quick else cfg, seed=seed)
        try:
            cfg = apply_overrides(cfg, _override_strings(variant))
            validate_config(cfg)
        except ValueError as exc:
            raise SweepError(f"variants[{v}] ({key} {name}): {exc}") from None
        suffix = f"__v{v}" if len(variants) > 1 else ""
        trials = counts["trials"]
        if key != "-" and get_experiment(key).trials:
            trials = min(trials, get_experiment(key).trials)
        cells.append(Cell(key, name, seed, cfg, runs_root / f"{key}__{name}__{seed}{suffix}",
                          trials, counts["repeats"], counts["eval_seed"], v))  # fmt: skip
    check_cells(cells)
    return cells


def check_cells(cells: Sequence[Cell]) -> None:
    """SweepError for a cell whose env cannot be made, or two cells sharing a run folder."""
    seen: dict[Path, str] = {}
    for cell in cells:
        if cell.run_dir in seen:
            raise SweepError(f"{cell.label} and {seen[cell.run_dir]} share {cell.run_dir}")
        seen[cell.run_dir] = cell.label
    for env_id in sorted({(c.config.env_id) for c in cells}):
        why = available(env_id)
        if why is not None:
            raise SweepError(f"env {env_id!r} unavailable ({why.splitlines()[0][:120]})")


def _override_strings(variant: dict[str, Any]) -> list[str]:
    """``{"lr": 1e-3, "env_kwargs": {"max_steps": 9}}`` -> ``["lr=0.001", "env_kwargs.max_steps=9"]``."""
    out = []
    for key, value in variant.items():
        if key == "env_kwargs" and isinstance(value, dict):
            out += [f"env_kwargs.{k}={json.dumps(v)}" for k, v in value.items()]
        else:
            out.append(f"{key}={json.dumps(value)}")
    return out


def _str_list(spec: dict[str, Any], name: str) -> list[str]:
    value = spec.get(name, [])
    if not isinstance(value, list) or not all(isinstance(x, str) for x in value):
        raise SweepError(f"{name}: expected a list of names, got {_short(value)}")
    return value


def _short(value: Any) -> str:
    """``repr(value)``, cut to one readable line."""
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _is_int(x: Any) -> bool:
    return isinstance(x, int) and not isinstance(x, bool)


def _user(check: Callable[[], Any], field: str) -> None:
    try:
        check()
    except ValueError as exc:
        raise SweepError(f"{field}: {exc}") from None


# --- running -----------------------------------------------------------------------------
def run_serial(cells: Sequence[Cell], on_row: OnRow | None = None) -> list[dict[str, Any]]:
    """Every cell in this process, in order; ``on_row(index, row)`` after each."""
    from learning.experiments.cell import run_cell  # here, not at the top: see _cell_task

    rows = []
    for i, cell in enumerate(cells):
        rows.append(run_cell(cell.config, cell.run_dir, cell.trials, cell.repeats, cell.eval_seed))
        rows[-1]["attempts"] = 1
        if on_row is not None:
            on_row(i, rows[-1])
    return rows


def init_ray(address: str | None, num_cpus: int | None = None) -> Any:
    """Start or join Ray: None/``local`` = a local instance (``$RAY_ADDRESS`` if set), else join.

    Returns the ``ray`` module. SweepError when Ray is not installed or not reachable.
    """
    try:
        import ray
    except ImportError:
        raise SweepError("Ray is not installed: pip install 'mjpath[ray]'") from None
    if ray.is_initialized():
        return ray
    kwargs: dict[str, Any] = {"include_dashboard": False, "logging_level": "WARNING"}
    if address in (None, "local") and not os.environ.get("RAY_ADDRESS"):
        # "local": a new instance even when `ray start` left one running on this machine
        kwargs.update(address="local", num_cpus=num_cpus)
    else:
        kwargs["address"] = None if address in (None, "local") else address
    try:
        ray.init(**kwargs)
    except (ConnectionError, RuntimeError, ValueError) as exc:
        raise SweepError(
            f"--ray {address or ''}: cannot start or reach Ray ({exc})".strip()
        ) from None
    return ray


def run_on_ray(
    cells: Sequence[Cell],
    address: str | None = None,
    *,
    max_retries: int = 3,
    on_row: OnRow | None = None,
) -> list[dict[str, Any]]:
    """Every cell as a Ray task (see the module docstring); the rows in cell order.

    ``on_row(index, row)`` is called as each task finishes (in finishing order).
    Raises SweepError when a cell needs more CPUs than any node has, or fails.
    """
    ray = init_ray(address)
    need = max(c.num_cpus for c in cells)
    have = max((n["Resources"].get("CPU", 0) for n in ray.nodes() if n["Alive"]), default=0)
    if need > have:  # Ray would wait for such a node forever
        raise SweepError(f"a cell needs {need} CPUs; the largest Ray node has {have:g}")
    task = ray.remote(_cell_task)
    token = uuid.uuid4().hex  # tells a retry of this sweep from a first attempt
    refs = {
        task.options(num_cpus=c.num_cpus, max_retries=max_retries, name=c.run_dir.name)
        .remote(_payload(c), token): i
        for i, c in enumerate(cells)
    }  # fmt: skip
    rows: list[dict[str, Any] | None] = [None] * len(cells)
    while refs:
        done, _ = ray.wait(list(refs), num_returns=1)
        i = refs.pop(done[0])
        try:
            rows[i] = ray.get(done[0])
        except ray.exceptions.RayError as exc:
            for ref in refs:
                ray.cancel(ref)
            first = (
                str(exc).strip().splitlines()[-1][:200] if str(exc).strip() else type(exc).__name__
            )
            raise SweepError(f"{cells[i].label} failed: {first}") from None
        if on_row is not None:
            on_row(i, rows[i])
    return rows  # type: ignore[return-value]


def _payload(cell: Cell) -> dict[str, Any]:
    """What a task needs, as JSON-ready values (a worker rebuilds the config)."""
    return {"config": config_to_dict(cell.config), "run_dir": str(cell.run_dir.resolve()),
            "trials": cell.trials, "repeats": cell.repeats, "eval_seed": cell.eval_seed}  # fmt: skip


def _cell_task(payload: dict[str, Any], token: str) -> dict[str, Any]:
    """One attempt at a cell, in a Ray worker: fresh on the first, resumed on a retry."""
    # The trainer (torch) is imported here, in the worker: the driver of a Ray sweep
    # only checks the grid and collects rows, and loading torch there cost ~2 s.
    from learning.experiments import runs
    from learning.experiments.cell import run_cell

    run_dir = Path(payload["run_dir"])
    run_dir.mkdir(parents=True, exist_ok=True)
    record = _read_attempts(run_dir / ATTEMPTS_NAME)
    pids = record["pids"] if record.get("token") == token else []
    resume = bool(pids) and (run_dir / runs.RESUME_NAME).is_file()
    if not pids:  # an older run's sync point is not this sweep's
        (run_dir / runs.RESUME_NAME).unlink(missing_ok=True)
    pids = [*pids, os.getpid()]
    write_json_atomic(run_dir / ATTEMPTS_NAME, {"token": token, "pids": pids})
    cfg = config_from_dict(payload["config"])
    row = run_cell(cfg, run_dir, payload["trials"], payload["repeats"], payload["eval_seed"],
                   resume=resume)  # fmt: skip
    return {**row, "attempts": len(pids), "worker_pid": os.getpid(), "resumed": resume}


def _read_attempts(path: Path) -> dict[str, Any]:
    try:
        record = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
    return record if isinstance(record, dict) and isinstance(record.get("pids"), list) else {}


# --- reporting ---------------------------------------------------------------------------
def progress_printer(cells: Sequence[Cell], prefix: str = "sweep") -> OnRow:
    """An ``on_row`` that prints ``[done/total] cell: found ... collisions ...`` to stderr."""
    done = [0]
    t0 = time.perf_counter()

    def on_row(i: int, row: dict[str, Any]) -> None:
        done[0] += 1
        tries = f", attempt {row['attempts']}" if row.get("attempts", 1) > 1 else ""
        print(f"{prefix} [{done[0]}/{len(cells)}] {cells[i].label}: found {row['found_path_rate']:.1%} "
              f"collisions {row['collision_rate']:.1%} return {row['mean_return']:.2f} "
              f"(train {row['train_wall_time_s']:.0f} s{tries}; {time.perf_counter() - t0:.0f} s in)",
              file=sys.stderr)  # fmt: skip

    return on_row


def summary_table(cells: Sequence[Cell], rows: Sequence[dict[str, Any]]) -> str:
    """A Markdown table, one line per cell: found, collisions, return, train time, attempts."""
    lines = ["| cell | found | collisions | mean return | train s | attempts |",
             "|---|---|---|---|---|---|"]  # fmt: skip
    for cell, row in zip(cells, rows, strict=True):
        lines.append(f"| {cell.label} | {row['found_path_rate']:.1%} | {row['collision_rate']:.1%} | "
                     f"{row['mean_return']:.2f} | {row['train_wall_time_s']:.1f} | "
                     f"{row.get('attempts', 1)} |")  # fmt: skip
    return "\n".join(lines) + "\n"

"""What the report reads from the folders the learners write, beside the demo's files.

Every verb that trains leaves its own records, and :mod:`learning.experiments.report`
shows them: each ``eval.json`` (a DQN run, a BC / DAgger run, every cell of a sweep or a
reproduce folder: one row per run, named by its folder), a tune search's
``search.json`` (one row per trial) and its best preset file, and every
``metrics.csv`` drawn as curves (inline SVG: the page stays the only file written).
"""

from __future__ import annotations

import csv
import html
import io
import json
import math
from collections.abc import Callable
from pathlib import Path, PurePosixPath
from typing import Any

#: bytes read from one metrics.csv (an 800k-step run has ~40k episodes, ~2 MB)
MAX_CSV_BYTES = 64 * 2**20
#: points per drawn curve: longer series are averaged down to this many
MAX_POINTS = 400
#: metrics.csv files drawn on one page (a big sweep links the rest)
MAX_CURVE_FILES = 24
#: columns drawn from a metrics.csv when present, in this order
CURVE_COLUMNS = ("return", "success", "loss", "collisions")
#: eval.json key -> (column header, formatter name): the row of one run
EVAL_KEYS = (
    ("policy", "policy", "str"),
    ("env_id", "env", "str"),
    ("trials", "trials", "str"),
    ("found_path_rate", "found %", "pct"),
    ("collision_rate", "collisions %", "pct"),
    ("mean_path_ratio", "path / A*", "3"),
    ("mean_return", "mean return", "2"),
    ("mean_steps", "mean steps", "1"),
    ("heldout_success_rate", "held-out success %", "pct"),
    ("physics_found_path_rate", "physics found %", "pct"),
    ("train_steps", "train steps", "str"),
    ("train_wall_time_s", "train time (s)", "1"),
)
TUNE_KEYS = (
    ("trial", "trial", "str"),
    ("params", "params", "str"),
    ("found_rate", "found %", "pct"),
    ("mean_return", "mean return", "2"),
    ("env_steps", "env steps", "str"),
    ("state", "state", "str"),
)


def eval_row(raw: dict[str, Any]) -> dict[str, Any]:
    """The table row of one ``eval.json``: its scalar figures, the learners' held-out
    rollout (``heldout.rollout.success_rate``) and the physics found rate where present."""
    row = {k: raw[k] for k, _, _ in EVAL_KEYS if k in raw and not isinstance(raw[k], dict | list)}
    rollout = (
        raw.get("heldout", {}).get("rollout") if isinstance(raw.get("heldout"), dict) else None
    )
    if isinstance(rollout, dict) and "success_rate" in rollout:
        row["heldout_success_rate"] = rollout["success_rate"]
    if isinstance(raw.get("physics"), dict) and "physics_found_path_rate" in raw["physics"]:
        row["physics_found_path_rate"] = raw["physics"]["physics_found_path_rate"]
    return row


def tune_rows(summary: dict[str, Any]) -> list[dict[str, Any]]:
    """One row per trial of a tune ``search.json``; the best one's state reads ``best``."""
    trials = summary.get("trials")
    if not isinstance(trials, list):
        return []
    best = summary.get("best")
    rows = []
    for i, t in enumerate(trials):
        if not isinstance(t, dict):
            continue
        state = "error" if t.get("error") else ("full" if t.get("final") else "stopped")
        if isinstance(best, dict) and t.get("checkpoint") == best.get("checkpoint"):
            state = "best"
        params = t.get("params") if isinstance(t.get("params"), dict) else {}
        rows.append({"trial": i, "params": json.dumps(params, sort_keys=True), "state": state,
                     **{k: t[k] for k in ("found_rate", "mean_return", "env_steps") if k in t}})  # fmt: skip
    return rows


def read_curves(path: Path) -> dict[str, tuple[list[float], list[float]]]:
    """``column -> (x, y)`` of a metrics.csv: x is ``step`` (else ``episode``, else the row);
    columns of :data:`CURVE_COLUMNS` with at least two finite values. Unreadable: ValueError."""
    with path.open("rb") as f:
        data = f.read(MAX_CSV_BYTES + 1)
    if len(data) > MAX_CSV_BYTES:
        raise ValueError(f"{path}: larger than {MAX_CSV_BYTES >> 20} MiB")
    try:
        rows = list(csv.DictReader(io.StringIO(data.decode("utf-8"))))
    except (UnicodeDecodeError, csv.Error) as exc:
        raise ValueError(f"{path}: not a CSV file ({type(exc).__name__})") from None
    x_key = next((k for k in ("step", "episode") if rows and k in rows[0]), None)
    out = {}
    for column in CURVE_COLUMNS:
        xs, ys = [], []
        for i, r in enumerate(rows):
            y, x = _float(r.get(column)), _float(r.get(x_key)) if x_key else float(i)
            if y is not None and x is not None:
                xs.append(x)
                ys.append(y)
        if len(ys) >= 2:
            out[column] = (xs, ys)
    return out


def _float(text: Any) -> float | None:
    try:
        value = float(text)
    except (TypeError, ValueError):
        return None
    return value if math.isfinite(value) else None


def _averaged(xs: list[float], ys: list[float]) -> tuple[list[float], list[float]]:
    """At most :data:`MAX_POINTS` points: consecutive blocks averaged."""
    n = max(1, math.ceil(len(ys) / MAX_POINTS))
    bx = [sum(xs[i : i + n]) / len(xs[i : i + n]) for i in range(0, len(xs), n)]
    by = [sum(ys[i : i + n]) / len(ys[i : i + n]) for i in range(0, len(ys), n)]
    return bx, by


def curve_svg(title: str, xs: list[float], ys: list[float], x_label: str) -> str:
    """An inline SVG line chart of ``ys`` against ``xs`` (block means, min/max labelled)."""
    w, h, pad = 420, 200, 36
    bx, by = _averaged(xs, ys)
    x0, x1, y0, y1 = min(bx), max(bx), min(by), max(by)
    sx = (w - 2 * pad) / ((x1 - x0) or 1.0)
    sy = (h - 2 * pad) / ((y1 - y0) or 1.0)
    points = " ".join(
        f"{pad + (x - x0) * sx:.1f},{h - pad - (y - y0) * sy:.1f}"
        for x, y in zip(bx, by, strict=True)
    )
    esc = html.escape
    return (
        f'<svg class="curve" width="{w}" height="{h}" viewBox="0 0 {w} {h}" role="img" '
        f'aria-label="{esc(title)}"><title>{esc(title)}</title>'
        f'<rect x="{pad}" y="{pad}" width="{w - 2 * pad}" height="{h - 2 * pad}" fill="none" stroke="#ccc"/>'
        f'<polyline fill="none" stroke="#1f6fb4" stroke-width="1.5" points="{points}"/>'
        f'<text x="{pad}" y="{pad - 8}" font-size="12">{esc(title)}</text>'
        f'<text x="2" y="{pad + 4}" font-size="10">{y1:.3g}</text>'
        f'<text x="2" y="{h - pad}" font-size="10">{y0:.3g}</text>'
        f'<text x="{pad}" y="{h - pad + 14}" font-size="10">{x0:.3g}</text>'
        f'<text x="{w - pad}" y="{h - pad + 14}" font-size="10" text-anchor="end">'
        f"{x1:.3g} {esc(x_label)}</text></svg>"
    )  # fmt: skip


def curves_html(run_dir: Path, csvs: tuple[PurePosixPath, ...]) -> list[str]:
    """One figure of SVG curves per metrics.csv (the first :data:`MAX_CURVE_FILES`)."""
    parts = []
    for rel in csvs[:MAX_CURVE_FILES]:
        curves = read_curves(run_dir / rel)
        with (run_dir / rel).open(encoding="utf-8") as f:
            header = f.readline()
        x_label = "step" if "step" in header.split(",") else "episode"
        svgs = [curve_svg(f"{rel.parent}: {column}", *xy, x_label) for column, xy in curves.items()]
        if svgs:
            caption = html.escape(str(rel))
            parts.append(f"<figure>{''.join(svgs)}<figcaption>{caption}</figcaption></figure>")
    return parts


def formatter(kind: str) -> Callable[[Any], str]:
    """``pct``: 100 x with 1 decimal; a digit: that many decimals; ``str``: as it is."""

    def fmt(x: Any) -> str:
        if kind == "str" or isinstance(x, bool) or not isinstance(x, int | float):
            return "n/a" if x is None else str(x)
        if not math.isfinite(x):
            return "n/a"
        return f"{100 * x:.1f}" if kind == "pct" else f"{x:.{int(kind)}f}"

    return fmt


def columns(keys: tuple[tuple[str, str, str], ...]) -> dict[str, tuple[str, Callable[[Any], str]]]:
    """``keys`` as the report's column map: key -> (header, formatter)."""
    return {k: (head, formatter(kind)) for k, head, kind in keys}

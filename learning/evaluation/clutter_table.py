"""The fly-by-sensing table: policies x cells of ``mjpath/UavClutter-v0``, and its plot.

A cell is one setting of the env options (vehicle, density, wind, ...); every policy of
the table meets the same held-out layouts in every cell (:func:`learning.evaluation.clutter.evaluate_clutter`,
one seed). :func:`run_table` returns one row per (cell, policy) with the figures of
:meth:`~learning.evaluation.clutter.ClutterReport.summary`; :func:`markdown` writes them
as RESULTS' table, :func:`plot_success` draws success against wind, one panel per
vehicle and density, one line per policy.
"""

from __future__ import annotations

import io
import itertools
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

from learning.evaluation.clutter import evaluate_clutter
from learning.evaluation.harness import Policy
from sim.io.atomic import write_bytes_atomic


def cells(vehicles: Sequence[str], densities: Sequence[Any], winds: Sequence[float],
          extra: Mapping[str, Any] | None = None) -> list[dict[str, Any]]:  # fmt: skip
    """Every combination as env options, vehicle slowest, wind fastest."""
    return [{"vehicle": v, "density": d, "wind": float(w), **dict(extra or {})}
            for v, d, w in itertools.product(vehicles, densities, winds)]  # fmt: skip


def run_table(policies: Mapping[str, Callable[[], Policy]], table_cells: Iterable[Mapping[str, Any]],
              trials: int, seed: int, log: Callable[[str], None] | None = None) -> list[dict]:  # fmt: skip
    """One row per (cell, policy): the cell's options, then the policy's summary.

    ``policies`` maps a row name to a factory (a fresh policy per cell: baselines keep
    per-episode maps)."""
    rows = []
    for cell in table_cells:
        for name, make in policies.items():
            report = evaluate_clutter(make(), cell, trials=trials, seed=seed)
            row = {**dict(cell), **report.summary(), "policy": name}
            rows.append(row)
            if log is not None:
                log(line(row))
    return rows


def _pct(x: float) -> str:
    return "n/a" if math.isnan(x) else f"{100 * x:.1f}"


def _num(x: float, digits: int) -> str:
    return "n/a" if math.isnan(x) else f"{x:.{digits}f}"


def line(row: Mapping[str, Any]) -> str:
    """One row as a markdown table line (the columns of :data:`HEADER`)."""
    return (
        f"| {row['vehicle']} | {row['density']} | {row['wind']:g} | {row['policy']} | "
        f"{row['trials']} | {_pct(row['success_rate'])} | {_pct(row['collision_rate'])} | "
        f"{_pct(row['timeout_rate'])} | {_num(row['mean_time_to_goal_s'], 2)} | "
        f"{_num(row['mean_path_ratio'], 3)} | {_num(row['mean_min_clearance_m'], 3)} |"
    )


HEADER = (
    "| vehicle | density | gusts m/s | policy | layouts | success % | collisions % | "
    "timeouts % | time to goal s | path / optimum | min clearance m |\n"
    "|---|---|---|---|---|---|---|---|---|---|---|"
)


def markdown(rows: Iterable[Mapping[str, Any]]) -> str:
    return "\n".join([HEADER, *(line(r) for r in rows)]) + "\n"


def plot_success(rows: Sequence[Mapping[str, Any]], path: str, title: str = "") -> None:
    """Success (%) against gust intensity: a panel per (vehicle, density), a line per policy."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = list(dict.fromkeys((r["vehicle"], r["density"]) for r in rows))
    names = list(dict.fromkeys(r["policy"] for r in rows))
    cols = min(3, len(panels))
    nrows = math.ceil(len(panels) / cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(4.2 * cols, 3.2 * nrows), squeeze=False,
                             sharey=True)  # fmt: skip
    for ax, (vehicle, density) in zip(axes.flat, panels, strict=False):
        for name in names:
            pts = sorted((r["wind"], 100 * r["success_rate"]) for r in rows
                         if (r["vehicle"], r["density"], r["policy"]) == (vehicle, density, name))  # fmt: skip
            if pts:
                ax.plot(*zip(*pts, strict=True), marker="o", label=name)
        ax.set_title(f"{vehicle}, {density} density")
        ax.set_xlabel("gust intensity (m/s)")
        ax.grid(alpha=0.3)
    for ax in axes[:, 0]:
        ax.set_ylabel("success (%)")
    for ax in list(axes.flat)[len(panels) :]:
        ax.axis("off")
    axes.flat[0].legend(loc="lower left", fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    plt.close(fig)
    write_bytes_atomic(path, buffer.getvalue())

"""The time-to-99 % figure: found rate against training seconds, one curve per learner.

Each run's evaluations (found rate at the training seconds it was scored, evaluations
excluded) are dots, and read as a step function: at time t a run shows its latest score,
and holds its last one after it stopped (at the bar, the cap or its budget). Over the
seeds of a learner the line is the median and the band the min-max of those step
functions, drawn from the first time every seed has a score. matplotlib, Agg; the PNG is
written atomically (:func:`sim.io.atomic.write_bytes_atomic`).
"""

from __future__ import annotations

import io
import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from sim.io.atomic import write_bytes_atomic

_COLOURS = ("#0077bb", "#cc3311", "#009988", "#ee7733", "#ee3377", "#33bbee", "#555555")


def band(curves: Sequence[Sequence[dict[str, float]]], grid: np.ndarray) -> np.ndarray:
    """``(3, len(grid))``: min, median, max over runs of each run's latest ``found`` at or
    before each time of ``grid`` (s); NaN where some run has no score yet."""
    held = np.full((len(curves), len(grid)), np.nan)
    for i, curve in enumerate(curves):
        times = np.array([p["train_s"] for p in curve])
        found = np.array([p["found"] for p in curve])
        latest = np.searchsorted(times, grid, side="right") - 1
        held[i, latest >= 0] = found[latest[latest >= 0]]
    out = np.full((3, len(grid)), np.nan)
    ready = ~np.isnan(held).any(axis=0)
    if ready.any():
        out[:, ready] = np.stack([held[:, ready].min(0), np.median(held[:, ready], 0),
                                  held[:, ready].max(0)])  # fmt: skip
    return out


def plot_found_against_time(rows: Sequence[dict[str, Any]], out_png: str | os.PathLike[str],
                            *, threshold: float = 0.99, points: int = 400) -> None:  # fmt: skip
    """Draw ``rows`` (``time_to_threshold``'s, any learners and seeds) to ``out_png``."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    learners = list(dict.fromkeys(r["learner"] for r in rows))
    end = 1.04 * max((p["train_s"] for r in rows for p in r["curve"]), default=1.0)
    grid = np.linspace(0.0, end, points)
    fig, ax = plt.subplots(figsize=(9, 4.5))
    try:
        for i, learner in enumerate(learners):
            runs = [r for r in rows if r["learner"] == learner and r["curve"]]
            if not runs:
                continue
            lo, mid, hi = band([r["curve"] for r in runs], grid)
            colour = _COLOURS[i % len(_COLOURS)]
            reached = sum(r["reached"] for r in runs)
            label = f"{learner} ({reached}/{len(runs)} seeds reached)"
            ax.plot(grid, mid, color=colour, label=label, drawstyle="steps-post")
            ax.fill_between(grid, lo, hi, color=colour, alpha=0.2, step="post", linewidth=0)
            for r in runs:  # the evaluations themselves: a run scored once is still seen
                ax.plot([p["train_s"] for p in r["curve"]], [p["found"] for p in r["curve"]],
                        "o", color=colour, markersize=3, alpha=0.7)  # fmt: skip
        ax.axhline(threshold, color="0.4", linestyle="--", linewidth=1)
        ax.set_xlabel("training wall time (s), evaluations excluded")
        ax.set_ylabel("found rate (held-out trials)")
        # from a little under the lowest score (in 0.05 steps): the race is decided in the
        # last few points below 1, which a 0-1 axis squeezes into a line
        lowest = min((p["found"] for r in rows for p in r["curve"]), default=0.0)
        ax.set_ylim(max(0.0, np.floor((min(lowest, threshold) - 0.02) / 0.05) * 0.05), 1.005)
        ax.set_xlim(0.0, end)
        ax.set_title("D4 (delta 0.5): time to 99 % found; median and range over seeds")
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)  # off the curves
        ax.grid(alpha=0.3)
        buffer = io.BytesIO()
        fig.savefig(buffer, dpi=120, format="png", bbox_inches="tight")
    finally:
        plt.close(fig)
    write_bytes_atomic(out_png, buffer.getvalue())

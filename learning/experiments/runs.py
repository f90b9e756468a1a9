"""Run folders, atomic writes and checkpoint IO.

A run folder ``runs/<env>__<algo>__<seed>__<time>/`` holds ``config.json``,
``metrics.csv`` (one row per episode, append-only), TensorBoard events
(:mod:`learning.dqn.train_log`), ``checkpoint.safetensors`` (what a policy
needs: network weights, network shape, config, env id and kwargs, normalisation),
``resume.safetensors`` (what an exact resume needs on top: target network,
optimiser, replay buffer, RNG states, counters), ``reward.png`` and ``eval.json``.
Both checkpoints are :mod:`learning.experiments.checkpoint_file` files: tensors and JSON,
nothing pickled.
Every file but ``metrics.csv`` is written to a temporary sibling and renamed, so a
killed run never leaves a half-written file behind. ``metrics.csv`` grows by the rows
of each sync point (:func:`append_metrics_csv`), so a long run does not rewrite its
history; a killed run may leave rows past its last sync point (or a torn last row),
which :func:`resume_metrics_csv` cuts off before the resumed run appends its own.
"""

from __future__ import annotations

import csv
import io
import os
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from learning.dqn.networks import ObsNormaliser, QNetwork
from learning.experiments.checkpoint_file import (
    CheckpointError,
    check_network_size,
    load_checkpoint,
    load_weights,
    save_checkpoint,
)

# re-exported only for mjpath/commands/* (their owner moves them to sim.io.atomic);
# tests/test_architecture.py's KNOWN lists each caller
from sim.io.atomic import write_bytes_atomic

#: the ``format`` of a policy checkpoint (v1 was a torch pickle, no longer read)
CHECKPOINT_FORMAT = "mjpath-dqn-v2"
#: the ``format`` of the resume state beside it
RESUME_FORMAT = "mjpath-dqn-resume-v2"
CHECKPOINT_NAME, RESUME_NAME = "checkpoint.safetensors", "resume.safetensors"

#: metrics.csv columns, in order.
METRIC_FIELDS = ("episode", "step", "return", "length", "epsilon", "loss", "success", "collisions")


def default_run_dir(
    env_id: str, algo: str, seed: int, root: str | os.PathLike[str] = "runs"
) -> Path:
    """``<root>/<env>__<algo>__<seed>__<unix time>`` with ``/`` in the env id made ``-``."""
    return Path(root) / f"{env_id.replace('/', '-')}__{algo}__{seed}__{int(time.time())}"


def _csv_text(rows: Sequence[dict[str, Any]], header: bool) -> str:
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=METRIC_FIELDS, lineterminator="\n")
    if header:
        writer.writeheader()
    for row in rows:
        writer.writerow({k: row[k] for k in METRIC_FIELDS})
    return out.getvalue()


def write_metrics_csv(path: str | os.PathLike[str], rows: Sequence[dict[str, Any]]) -> None:
    """A new metrics.csv holding ``rows`` (a fresh run: the header alone), atomically."""
    write_bytes_atomic(path, _csv_text(rows, header=True).encode())


def append_metrics_csv(path: str | os.PathLike[str], rows: Sequence[dict[str, Any]]) -> None:
    """Append episode rows to a metrics.csv that :func:`write_metrics_csv` started."""
    if rows:
        with open(path, "a", newline="") as f:
            f.write(_csv_text(rows, header=False))


def resume_metrics_csv(path: str | os.PathLike[str], rows: Sequence[dict[str, Any]]) -> None:
    """Make metrics.csv hold exactly ``rows`` (a sync point's episodes) before a resume.

    The file's first ``len(rows)`` rows are kept as they are and anything after them
    (rows the killed run wrote past its sync point, a torn last line) is truncated
    away; rows the file lacks are appended. A file without our header is replaced.
    """
    path = Path(path)
    header = _csv_text([], header=True).encode()
    data = path.read_bytes() if path.is_file() else b""
    if not data.startswith(header):
        write_metrics_csv(path, rows)
        return
    end, kept = len(header), 0
    while kept < len(rows):
        newline = data.find(b"\n", end)
        if newline < 0:  # a torn last row: cut it
            break
        end, kept = newline + 1, kept + 1
    os.truncate(path, end)
    append_metrics_csv(path, rows[kept:])


def metrics_to_state(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The episode rows of a resume state as columns, one per :data:`METRIC_FIELDS` entry:
    an int64 or float64 array (stored in the safetensors body) where every value of the
    field is an ``int`` or every one a ``float``, the JSON list of values otherwise.

    A long run's resume state holds every episode it has had (~130k rows at 2M steps of
    ``pqn-d4``), and it is saved at every sync point: as JSON rows that cost ~2 s a save,
    as arrays ~10 ms. :func:`metrics_from_state` gives the rows back, value types included,
    so metrics.csv and a resumed run's metrics are unchanged byte for byte.
    """
    columns: dict[str, Any] = {}
    for name in METRIC_FIELDS:
        values = [row[name] for row in rows]
        kinds = {type(v) for v in values}
        if kinds == {int}:
            columns[name] = np.array(values, np.int64)
        elif kinds == {float}:
            columns[name] = np.array(values, np.float64)
        else:  # mixed, bool, numpy scalars, or no rows: as the JSON tree holds them
            columns[name] = values
    return {"columns": columns}


def metrics_from_state(state: Any, path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """The rows :func:`metrics_to_state` stored (or an older state's JSON list of rows).

    Raises:
        CheckpointError: naming ``path`` and the field, for columns that are missing, of
            unequal lengths or of another type.
    """
    if isinstance(state, list):  # resume states written before the columns
        return list(state)
    columns = state.get("columns") if isinstance(state, dict) else None
    if not isinstance(columns, dict) or set(columns) != set(METRIC_FIELDS):
        raise CheckpointError(f"{path}: metrics: expected the columns {', '.join(METRIC_FIELDS)}")
    lists = {}
    for name in METRIC_FIELDS:
        column = columns[name]
        if (
            isinstance(column, np.ndarray)
            and column.ndim == 1
            and column.dtype in (np.int64, np.float64)
        ):
            lists[name] = column.tolist()
        elif isinstance(column, list):
            lists[name] = column
        else:
            raise CheckpointError(f"{path}: metrics column {name!r} is not a list of values")
    lengths = {len(v) for v in lists.values()}
    if len(lengths) != 1:
        raise CheckpointError(f"{path}: metrics columns differ in length ({sorted(lengths)})")
    return [
        dict(zip(METRIC_FIELDS, values, strict=True))
        for values in zip(*lists.values(), strict=True)
    ]


def save_policy_checkpoint(
    path: str | os.PathLike[str],
    q_network: QNetwork,
    normaliser: ObsNormaliser,
    *,
    hidden: Sequence[int],
    config: dict[str, Any],
    env_id: str,
    env_kwargs: dict[str, Any],
    extra: dict[str, Any] | None = None,
) -> None:
    """``checkpoint.safetensors``: everything :func:`load_policy_checkpoint` needs to act."""
    payload = {
        "format": CHECKPOINT_FORMAT,
        "algo": "dqn",
        "env_id": env_id,
        "env_kwargs": dict(env_kwargs),
        "config": config,
        "network": {
            "obs_dim": q_network.obs_dim,
            "n_actions": q_network.n_actions,
            "hidden": list(hidden),
            "dueling": q_network.dueling,
            **({"layer_norm": True} if q_network.layer_norm else {}),
        },
        "normalisation": normaliser.to_dict(),
        "state_dict": q_network.state_dict(),
        **(extra or {}),
    }
    save_checkpoint(path, payload)


def load_policy_checkpoint(
    path: str | os.PathLike[str],
) -> tuple[QNetwork, ObsNormaliser, dict[str, Any]]:
    """The Q-network (eval mode), its observation normaliser and the checkpoint dict.

    Raises:
        CheckpointError: missing, unreadable, foreign or inconsistent file.
    """
    payload = load_checkpoint(path, kind=CHECKPOINT_FORMAT)
    try:
        net = payload["network"]
        check_network_size(net["obs_dim"], net["n_actions"], net["hidden"])
        q = QNetwork(
            int(net["obs_dim"]),
            int(net["n_actions"]),
            tuple(net["hidden"]),
            dueling=bool(net["dueling"]),
            layer_norm=net.get("layer_norm", False) is True,
        )
        load_weights(q, payload["state_dict"])
        normaliser = ObsNormaliser.from_dict(payload["normalisation"])
        if normaliser.offset.shape != (q.obs_dim,) or normaliser.scale.shape != (q.obs_dim,):
            raise ValueError(f"normalisation shape {normaliser.offset.shape} != ({q.obs_dim},)")
    except (KeyError, TypeError, RuntimeError, ValueError) as exc:
        raise CheckpointError(f"checkpoint {path} is inconsistent: {exc}") from None
    q.eval()
    return q, normaliser, payload


def plot_rewards(
    path: str | os.PathLike[str], returns: Sequence[float], *, title: str, window: int = 50
) -> None:
    """Return per episode and its moving average (the thesis' figures 3.2a-3.9a)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    returns = np.asarray(returns, dtype=np.float64)
    fig, ax = plt.subplots(figsize=(7, 3.5), dpi=110)
    episodes = np.arange(1, len(returns) + 1)
    ax.plot(episodes, returns, lw=0.6, alpha=0.45, label="return")
    if len(returns) >= 2:
        w = max(1, min(window, len(returns) // 5 or 1))
        avg = np.convolve(returns, np.ones(w) / w, mode="valid")
        ax.plot(episodes[w - 1 :], avg, lw=1.8, label=f"moving average ({w})")
    ax.set_xlabel("episode")
    ax.set_ylabel("return")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right")
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png")
    plt.close(fig)
    write_bytes_atomic(path, buffer.getvalue())

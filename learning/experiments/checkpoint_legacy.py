"""Convert a pickled checkpoint of mjpath 0.1 into the safetensors format.

mjpath 0.1 wrote checkpoints with ``torch.save``: a pickle, which can run any
code when it is loaded. :mod:`learning.experiments.checkpoint_file` never reads those. This
module is the one place that does, only for a file whose source the user vouches for
(``mjpath convert --trust OLD NEW``), and even then through torch's restricted
unpickler (``weights_only=True``, with :data:`NUMPY_GLOBALS` allowed): a pickle naming
any other callable is refused before anything of it runs. The converted file holds the
same values and is read like any other checkpoint.
"""

from __future__ import annotations

import os
import pickle
import re
from pathlib import Path
from typing import Any

import numpy as np
import torch

from learning.experiments.checkpoint_file import CheckpointError, load_checkpoint, save_checkpoint

#: what torch's restricted unpickler (``weights_only=True``) may build beyond tensors and
#: plain containers: NumPy arrays of plain dtypes, as mjpath 0.1 stored its normaliser and
#: replay arrays. Nothing else: a pickle naming any other callable is refused unrun, even
#: with ``--trust``.
NUMPY_GLOBALS = [
    np._core.multiarray._reconstruct, np.ndarray, np.dtype,
    *(type(np.dtype(t)) for t in (np.bool_, np.int8, np.int16, np.int32, np.int64, np.uint8,
                                  np.uint16, np.uint32, np.uint64, np.float16, np.float32,
                                  np.float64)),
]  # fmt: skip

#: old ``format`` (or shape) -> the format it becomes
_DQN_V1 = "mjpath-dqn-v1"
_UAV_V1 = "mjpath-imitation-uav-v1"


def new_format(tree: dict[str, Any]) -> str:
    """The v2 ``format`` of an unpickled v1 checkpoint tree (CheckpointError when unknown)."""
    from learning.experiments import runs
    from learning.imitation.gridnav.policy import CHECKPOINT_FORMAT as GRIDNAV_FORMAT
    from learning.imitation.uav.policy import CHECKPOINT_FORMAT as UAV_FORMAT

    old = tree.get("format")
    if old == _DQN_V1:
        return runs.RESUME_FORMAT if "q_network" in tree else runs.CHECKPOINT_FORMAT
    if old == _UAV_V1:
        return UAV_FORMAT
    if old is None and {"spec", "state_dict", "hidden"} <= set(tree):
        return GRIDNAV_FORMAT  # the GridNav imitation checkpoint had no format key
    raise CheckpointError(f"format {old!r} is not an mjpath 0.1 checkpoint")


def convert(old: str | os.PathLike[str], new: str | os.PathLike[str], *, trust: bool) -> str:
    """Unpickle ``old`` (only with ``trust``), write it to ``new``; returns the new format.

    The result is read back through :func:`load_checkpoint` before this returns,
    so a file that converts is a file that loads.
    """
    old, new = Path(old), Path(new)
    if not trust:
        raise CheckpointError(
            f"{old}: converting unpickles the file (restricted to tensors, containers and "
            "NumPy arrays); pass --trust if you know where it comes from"
        )
    if not old.is_file():
        raise CheckpointError(f"checkpoint not found: {old}")
    if new.exists():
        raise CheckpointError(f"{new} exists; choose another output")
    try:
        with torch.serialization.safe_globals(NUMPY_GLOBALS):
            tree = torch.load(old, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as exc:  # the restricted unpickler met a callable
        named = re.search(r"GLOBAL (\S+)", str(exc))
        what = f"it names {named.group(1)}" if named else _first_line(exc)
        raise CheckpointError(f"{old}: cannot unpickle: {what}; only tensors, containers and "
                              "NumPy arrays are read, and nothing of the file ran") from None  # fmt: skip
    except Exception as exc:  # torch raises many types for a foreign file
        raise CheckpointError(
            f"{old}: cannot unpickle: {exc.__class__.__name__}: {_first_line(exc)}"
        ) from None
    if not isinstance(tree, dict):
        raise CheckpointError(f"{old} holds a {type(tree).__name__}, not a checkpoint dict")
    fmt = new_format(tree)
    try:
        save_checkpoint(new, {**tree, "format": fmt})
    except TypeError as exc:
        raise CheckpointError(f"{old}: {exc}") from None
    load_checkpoint(new, kind=fmt)
    return fmt


def _first_line(exc: Exception) -> str:
    """The first line of an exception's message, at most 200 characters (errors are one line)."""
    return (str(exc).splitlines() or [""])[0][:200]

"""Convert a pickled checkpoint of mjpath 0.1 into the safetensors format.

mjpath 0.1 wrote checkpoints with ``torch.save``: a pickle, which can run any
code when it is loaded. :mod:`learning.experiments.checkpoint_file` never reads those. This
module is the one place that does, and only for a file whose source the user
vouches for (``mjpath convert --trust OLD NEW``). The converted
file holds the same values and is read like any other checkpoint.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import torch

from learning.experiments.checkpoint_file import CheckpointError, load_checkpoint, save_checkpoint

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
            f"{old}: converting unpickles the file, which runs any code it holds; "
            "pass --trust if you know where it comes from"
        )
    if not old.is_file():
        raise CheckpointError(f"checkpoint not found: {old}")
    if new.exists():
        raise CheckpointError(f"{new} exists; choose another output")
    try:
        tree = torch.load(old, map_location="cpu", weights_only=False)  # the user vouched for it
    except Exception as exc:  # torch raises many types for a foreign file
        raise CheckpointError(f"{old}: cannot unpickle: {exc.__class__.__name__}: {exc}") from None
    if not isinstance(tree, dict):
        raise CheckpointError(f"{old} holds a {type(tree).__name__}, not a checkpoint dict")
    fmt = new_format(tree)
    try:
        save_checkpoint(new, {**tree, "format": fmt})
    except TypeError as exc:
        raise CheckpointError(f"{old}: {exc}") from None
    load_checkpoint(new, kind=fmt)
    return fmt

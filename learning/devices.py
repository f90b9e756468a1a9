"""Where a learner's network runs: ``--device auto|cpu|cuda`` to a :class:`torch.device`.

The learners act and learn on the device and keep everything else (envs, rollouts,
buffers, checkpoints, the returned network) on the CPU, so a run's files are the same
whatever device made them. The project is tested on the CPU; the CUDA path runs only
where torch sees a GPU (the locked torch is the CPU wheel: ``make setup`` never sees one).
"""

from __future__ import annotations

import torch

DEVICES = ("auto", "cpu", "cuda")


def torch_device(name: str) -> torch.device:
    """``"cpu"``, ``"cuda"`` (ValueError, naming the field, when torch sees no GPU) or
    ``"auto"`` (CUDA when torch sees a GPU, else the CPU)."""
    if name not in DEVICES:
        raise ValueError(f"device = {name!r}: expected one of {', '.join(DEVICES)}")
    if name == "auto":
        name = "cuda" if torch.cuda.is_available() else "cpu"
    if name == "cuda" and not torch.cuda.is_available():
        raise ValueError(
            f"device = 'cuda': torch {torch.__version__} sees no GPU "
            "(the locked wheel is CPU-only; use --device cpu or auto)"
        )
    return torch.device(name)

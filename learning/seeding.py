"""One seeding block for every run: ``seed_everything(seed)``.

Seeds Python's ``random``, NumPy's legacy global state and torch, and returns a
fresh ``np.random.Generator`` for the caller's own draws (exploration, env reset
seeds), so no code path needs a global generator.
"""

from __future__ import annotations

import random

import numpy as np
import torch


def seed_everything(seed: int, *, deterministic_torch: bool = True) -> np.random.Generator:
    """Seed every generator a run may touch and return ``np.random.default_rng(seed)``.

    Args:
        seed: non-negative integer seed.
        deterministic_torch: ask torch for deterministic kernels (CPU kernels used
            here are deterministic already; this makes a GPU run fail loudly instead
            of silently differing).

    Raises:
        ValueError: for a negative seed.
    """
    if seed < 0:
        raise ValueError(f"seed must be >= 0, got {seed}")
    random.seed(seed)
    np.random.seed(seed % 2**32)  # noqa: NPY002 -- legacy state for third-party code
    torch.manual_seed(seed)
    if deterministic_torch:
        # = use_deterministic_algorithms(True, warn_only=True), less its import of
        # torch._inductor (for torch.compile, unused here): 1.1 s in a process that builds
        # no optimizer (an Adam imports torch._dynamo, 0.7 of it), 4.4 s uncompiled
        torch.set_deterministic_debug_mode("warn")
    return np.random.default_rng(seed)

"""learning.seeding: one call seeds everything and asks torch for deterministic kernels, cheaply."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
import torch

from learning.seeding import seed_everything

_IMPORTS = """
import sys, torch
{call}
print("torch._inductor" in sys.modules, torch.are_deterministic_algorithms_enabled(),
      torch.is_deterministic_algorithms_warn_only_enabled())
"""


def _in_a_fresh_process(call: str) -> list[str]:
    code = _IMPORTS.format(call=call)
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True).stdout.split()  # fmt: skip


def test_seed_everything_asks_for_deterministic_kernels_without_importing_inductor():
    """Warn-only deterministic mode is on, and torch._inductor (~1 s to import) is not loaded."""
    assert _in_a_fresh_process(
        "from learning.seeding import seed_everything; seed_everything(0)"
    ) == ["False", "True", "True"]


def test_the_import_check_catches_torchs_own_switch():
    """Sibling: torch.use_deterministic_algorithms, the same mode, loads torch._inductor."""
    assert _in_a_fresh_process("torch.use_deterministic_algorithms(True, warn_only=True)") == [
        "True", "True", "True"]  # fmt: skip


def test_the_same_seed_gives_the_same_draws_and_a_negative_one_is_refused():
    draws = []
    for _ in range(2):
        rng = seed_everything(7)
        draws.append((rng.random(), np.random.rand(), torch.rand(1).item()))  # noqa: NPY002
    assert draws[0] == draws[1]
    assert seed_everything(8).random() != draws[0][0]
    with pytest.raises(ValueError, match="seed must be >= 0"):
        seed_everything(-1)

"""Shared fixtures. ``SHARED_DATA`` is the external ground truth beside the repo."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

# two xdist workers on two cores: a best-* preset's 2 torch threads each would
# oversubscribe them (learning.dqn.config.DQNConfig.torch_threads); inherited by subprocesses
os.environ.setdefault("MJPATH_MAX_TORCH_THREADS", "1")

REPO = Path(__file__).resolve().parents[1]
SHARED_DATA = REPO.parent / "shared" / "data"


@pytest.fixture
def shared_data() -> Path:
    """``../shared/data``; skips the test with a reason when it is absent."""
    if not SHARED_DATA.is_dir():
        pytest.skip(f"external ground truth not found at {SHARED_DATA}")
    return SHARED_DATA


def load_script(name: str):
    """``scripts/<name>.py`` as a module, so tests call its ``main(argv)`` in process."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        f"_script_{name}", REPO / "scripts" / f"{name}.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module

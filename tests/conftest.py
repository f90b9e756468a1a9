"""Shared fixtures, and :func:`data_file`: the external ground truth in ``tests/data``."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

# two xdist workers on two cores: a best-* preset's 2 torch threads each would
# oversubscribe them (learning.dqn.config.DQNConfig.torch_threads); inherited by subprocesses
os.environ.setdefault("MJPATH_MAX_TORCH_THREADS", "1")

REPO = Path(__file__).resolve().parents[1]


def data_file(relative: str) -> Path:
    """``tests/data/<relative>`` (or ``$MJPATH_DATA/<relative>``), through the same lookup
    as the code (:func:`sim.core.paths.external_data_dir`).

    A missing file fails the test instead of skipping it: the data is in the repository
    (tests/data/MANIFEST.md), so a missing file means a broken checkout or a wrong
    ``$MJPATH_DATA``, and a skip would hide the exactness evidence.
    """
    from sim.core.paths import external_data_dir

    root = external_data_dir()
    path = (root if root is not None else REPO / "tests" / "data") / relative
    if not path.is_file():
        pytest.fail(
            f"test data missing: {path} (tests/data is part of the repository, see "
            "tests/data/MANIFEST.md; $MJPATH_DATA, when set, must hold the same files)",
            pytrace=False,
        )
    return path


def load_script(name: str):
    """``scripts/<name>.py`` as a module, so tests call its ``main(argv)`` in process."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        f"_script_{name}", REPO / "scripts" / f"{name}.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module

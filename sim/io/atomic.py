"""Atomic file writes: a temporary file in the same folder, fsync, then a rename.

Readers never see a half-written file, and a failed write leaves no debris:
every file the project writes (scenes, paths, reports, checkpoints, videos'
JSON companions) goes through here.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

_UMASK = os.umask(0)
os.umask(_UMASK)


class OutputError(ValueError):
    """An output path that cannot be written (its folder is a file, read-only, ...)."""


def write_bytes_atomic(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same folder + rename.

    Raises:
        OutputError: the folder cannot be made or written; nothing is left behind.
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as exc:
        raise OutputError(f"{path}: cannot write here ({exc.strerror or exc})") from None
    try:
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; give the usual file mode
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def json_ready(value: Any) -> Any:
    """NaN/inf become null (strict JSON has no NaN); NumPy scalars become Python ones."""
    if isinstance(value, dict):
        return {k: json_ready(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_ready(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


def write_json_atomic(
    path: str | os.PathLike[str], payload: Any, *, sort_keys: bool = True
) -> None:
    """Strict JSON (NaN written as null), indented, atomically."""
    text = json.dumps(json_ready(payload), indent=2, sort_keys=sort_keys, allow_nan=False)
    write_bytes_atomic(path, (text + "\n").encode())

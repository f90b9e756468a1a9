"""Where the MJCF models live, in a source checkout and in an installed wheel.

In a wheel, ``models/`` ships as ``sim/models/``; in a checkout ``sim/models`` is a link to
``<repo>/models/`` (the link is what the wheel build packs), and ``<repo>/models/`` itself is
the fallback. Nothing here depends on the working directory.
"""

from __future__ import annotations

from pathlib import Path

_HERE = Path(__file__).resolve().parent.parent  # the sim package


def models_dir() -> Path:
    """The folder that holds ``uav/``, ``arm3/``, ``cartpole/``, ``cubli/``, ``common/``."""
    for candidate in (_HERE / "models", _HERE.parent / "models"):
        if (candidate / "uav" / "scene.xml").is_file():
            return candidate
    raise FileNotFoundError(
        f"mjpath models not found next to {_HERE} (looked for models/uav/scene.xml); "
        "reinstall the package or run from a complete checkout"
    )


def model_path(relative: str) -> Path:
    """Absolute path of one model file, e.g. ``model_path("uav/scene.xml")``.

    Raises FileNotFoundError naming the file when it is missing.
    """
    path = models_dir() / relative
    if not path.is_file():
        raise FileNotFoundError(f"model file not found: {path}")
    return path


def external_data_dir() -> Path | None:
    """The external ground truth (MovingAI maps, the peer navigator dataset), or None.

    ``$MJPATH_DATA`` when set; else ``shared/data`` beside a source checkout (the
    team's layout: ``<checkout>/../shared/data``); else None, and the comparisons
    that need it are skipped with a note.
    """
    import os

    env = os.environ.get("MJPATH_DATA")
    if env:
        return Path(env)
    beside = _HERE.parent.parent / "shared" / "data"
    return beside if beside.is_dir() else None

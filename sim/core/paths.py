"""Where the MJCF models and the external test data live, in a checkout and in a wheel.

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

    ``$MJPATH_DATA`` when set (a folder holding ``movingai/`` and ``robot_navigation/``);
    else ``tests/data`` of a source checkout, where the repository carries these files
    (see its MANIFEST.md); else None: an installed wheel has no ``tests/``, and then
    ``mjpath bench planners_grid`` skips its MovingAI part, saying so in one line, and
    ``mjpath train --env mjpath/GridNav-v0`` leaves out its external comparison. The
    tests treat None or a missing file as a failure, not a skip.
    """
    import os

    env = os.environ.get("MJPATH_DATA")
    if env:
        return Path(env)
    in_checkout = _HERE.parent / "tests" / "data"
    return in_checkout if in_checkout.is_dir() else None


def external_data_file(relative: str) -> Path | None:
    """``external_data_dir() / relative`` when that file exists, else None."""
    root = external_data_dir()
    path = root / relative if root is not None else None
    return path if path is not None and path.is_file() else None

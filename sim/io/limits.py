"""Upper bounds on every size a user's file or command line can ask for.

A scene, a map or a command line that asks for more than the machine holds must be
refused with one line naming the field *before* anything is allocated: NumPy's
``_ArrayMemoryError`` names neither the field nor the limit, and a request that
does fit may still swap the machine to a halt. Each bound is a named constant so a
user who needs more can see what to change, and why it is where it is.

Planners never import ``sim``; :mod:`planners.movingai` keeps its own map bound.
"""

from __future__ import annotations

import argparse
import json
import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

#: Points in a waypoint lattice. The World caches every lattice position
#: (24 B/point) and an edge table of one bool per point and move (26 moves for
#: A*), so 10^7 points is ~0.5 GB; the thesis' largest grid (D4, delta 0.1) has
#: 31^3 = 29791.
MAX_LATTICE_POINTS = 10**7

#: Obstacles in one scene. Every obstacle is a geom slot in three compiled MuJoCo
#: models (physics, single probe, batched probes), and the broad phase of each
#: query is linear in their number.
MAX_OBSTACLES = 1_000

#: Bytes in a scene JSON file (read whole before parsing). A scene at the
#: obstacle limit is ~100 kB.
MAX_SCENE_BYTES = 16 * 2**20

#: Evaluation trials per repeat (each keeps a result row in memory).
MAX_TRIALS = 10**6

#: Evaluation repeats of the trial set.
MAX_REPEATS = 100

#: Training or rendered episodes (per-episode metrics are kept in memory).
MAX_EPISODES = 10**7

#: Training env steps (a budget; nothing is allocated per step but the metrics rows).
MAX_STEPS = 10**10

#: Replay buffer capacity in transitions: two float32 observation rows each, so
#: 10^7 transitions of a 40-feature observation are 3.2 GB.
MAX_BUFFER_SIZE = 10**7

#: Parallel envs of a vector step (each a compiled MuJoCo model and data).
MAX_NUM_ENVS = 1_024

#: Cells of one sweep grid (presets x seeds x variants). Each cell is a whole training
#: run with its own folder; 1000 of the shortest (a D1 run, ~1 min) are a day on 2 cores.
MAX_GRID_CELLS = 1_000

#: Seeds, and override variants, listed in one grid (each list is multiplied by the others).
MAX_GRID_SEEDS = 1_000
MAX_GRID_VARIANTS = 1_000

#: Trials (samples) of one hyperparameter search, each a training run under ASHA.
MAX_SEARCH_SAMPLES = 10_000

#: Fields of a search space, and the values of one ``choice`` (each corner is checked
#: as a full config before the search starts).
MAX_SPACE_FIELDS = 100
MAX_SPACE_CHOICES = 1_000

#: Bytes of a settings JSON file: a sweep grid, a search space, a preset file or a run's
#: config.json (read whole before parsing); a grid at the limits above is ~50 kB.
MAX_SETTINGS_BYTES = 2**20

#: Video frame width or height in pixels (8K; the off-screen buffer is allocated
#: at this size, 4 B/pixel, and every frame is kept until written).
MAX_VIDEO_SIDE = 8_192

#: Video frames per second.
MAX_VIDEO_FPS = 1_000


def power_of_ten(n: int) -> str:
    """``10^k`` when ``n`` is a power of ten, else ``n`` with digit grouping."""
    k = round(math.log10(n)) if n > 0 else 0
    return f"10^{k}" if n > 0 and 10**k == n else f"{n:,}"


def check_count(
    where: str, count: float, limit: int, what: str, error: type[Exception] = ValueError
) -> None:
    """Raise ``error("<where>: <what> exceeds the limit of <limit>")`` when ``count > limit``.

    Args:
        where: the field, e.g. ``"workspace"`` or ``"--trials"``; the message starts with it.
        count: the size asked for.
        limit: the largest size allowed.
        what: the noun phrase for ``count``, e.g. ``"a lattice of 2000001^3 points"``;
            the message reads ``"<what> exceeds ..."``.
        error: the exception class to raise (a module's own, e.g. ``SceneError``).
    """
    if count > limit:
        raise error(f"{where}: {what} exceeds the limit of {power_of_ten(limit)}")


def lattice_points(shape: tuple[float, ...]) -> str:
    """``"2000001^3 points"`` for a cube, ``"11 x 21 x 31 points"`` otherwise.

    Counts may be floats (asked-for sizes before rounding, possibly ``inf``).
    """
    text = [f"{n:.0f}" if n < 1e15 else f"{n:.3g}" for n in shape]
    if len(set(text)) == 1:
        return f"{text[0]}^{len(text)} points"
    return " x ".join(text) + " points"


def bounded_int(limit: int, minimum: int = 1) -> Callable[[str], int]:
    """An argparse ``type=`` that accepts integers in ``[minimum, limit]``.

    Argparse then reports ``argument --trials: 10000000 exceeds the limit of 10^6``
    and exits 2 before the command allocates anything.
    """

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be >= {minimum}, got {value}")
        if value > limit:
            raise argparse.ArgumentTypeError(f"{value} exceeds the limit of {power_of_ten(limit)}")
        return value

    parse.__name__ = "int"  # argparse names the type in its "invalid int value" message
    return parse


def read_json_file(
    path: str | os.PathLike[str], max_bytes: int, what: str, error: type[Exception]
) -> Any:
    """The JSON value in ``path``, reading at most ``max_bytes`` (then ``error``).

    Every problem is ``error("<path>: <problem>")``: unreadable, too large (``what``
    names the file kind, e.g. ``"a scene file"``), not UTF-8, malformed, nested too deeply.
    """
    path = Path(path)
    try:
        with path.open("rb") as f:
            data = f.read(max_bytes + 1)  # never more than the bound into memory
    except OSError as exc:
        raise error(f"{path}: cannot read ({exc.strerror})") from None
    check_count(str(path), len(data), max_bytes, f"{what} this large", error)
    try:
        return json.loads(data.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise error(f"{path}: not UTF-8 text (byte {exc.start})") from None
    except json.JSONDecodeError as exc:
        raise error(f"{path}: malformed JSON at line {exc.lineno}: {exc.msg}") from None
    except RecursionError:
        raise error(f"{path}: JSON nested too deeply") from None

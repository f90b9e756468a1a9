"""``--resume`` of any learner: the run saved in ``--out``, and only that run.

:func:`saved_run` reads the folder's ``config.json`` (bounded, field-first errors), checks it
is a run of the learner asked for, and compares it with the run the rest of the command
line describes: continuing another run's folder would rewrite that run's files under the
requested name, so a difference is one line naming both runs. Nothing is written.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

from sim.io.limits import MAX_SETTINGS_BYTES, read_json_file

Config = TypeVar("Config")


def saved_run(
    out: Path | None,
    algo: str,
    from_dict: Callable[[dict[str, Any]], Config],
    wanted: Callable[[Config], Config],
    asked: str,
) -> Config:
    """The config saved in ``out``.

    Args:
        out: the ``--out`` folder.
        algo: the learner asked for (``config.json``'s ``"algo"``; a DQN run has none).
        from_dict: the learner's config reader (checks names, types and the env id).
        wanted: the config the command line describes, given the saved one as its base.
        asked: what the command line named (a preset, a preset file, or ``"run"``).

    Raises:
        ValueError: no run there, another learner's run, an unreadable config, or a
            command line that describes another run.
    """
    path = out / "config.json" if out is not None else None
    if path is None or not path.is_file():
        raise ValueError("--resume needs --out pointing at a run folder with config.json")
    raw = read_json_file(path, MAX_SETTINGS_BYTES, "a config file", ValueError)
    if not isinstance(raw, dict):
        raise ValueError(f"{path}: expected a JSON object of config fields")
    got = raw.get("algo", "dqn")
    if got != algo:
        raise ValueError(f"--resume: {out} holds a {got!r} run, not a {algo.upper()} run")
    try:
        saved = from_dict({k: v for k, v in raw.items() if k != "algo"})
    except (ValueError, TypeError) as exc:
        raise ValueError(f"{path}: {exc}") from None
    want = wanted(saved)
    if want != saved:
        diff = [f.name for f in dataclasses.fields(saved)
                if getattr(want, f.name) != getattr(saved, f.name)]  # fmt: skip
        raise ValueError(
            f"--resume: {out} holds a run of {saved.env_id} seed {saved.seed}, not the "
            f"requested {asked} on {want.env_id} seed {want.seed} (they differ in "
            f"{', '.join(diff)}); give --resume --out alone to continue the saved run"
        )
    return saved

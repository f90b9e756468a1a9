"""Preset files: a named :class:`~learning.dqn.config.DQNConfig` as JSON, outside the code.

``mjpath tune`` writes its best configuration as one; ``mjpath train --preset-file``
trains from it. The file is plain JSON (never a pickle)::

    {"format": "mjpath-preset-v1", "name": "tuned-best-d4", "source": "mjpath tune ...",
     "config": {...every DQNConfig field...}, "notes": "...", "result": {...}}

Reading it checks the format, every field's name and type and the settings
(:func:`learning.dqn.config.validate_config`), and names the file in the error.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from learning.dqn.config import (
    DQNConfig,
    Preset,
    config_from_dict,
    config_to_dict,
    validate_config,
)
from sim.io.atomic import write_json_atomic
from sim.io.limits import MAX_SETTINGS_BYTES, read_json_file

PRESET_FILE_FORMAT = "mjpath-preset-v1"


def write_preset_file(path: Path, preset: Preset, result: dict[str, Any] | None = None) -> None:
    """``preset`` (and what it measured, ``result``) as a preset file, atomically."""
    write_json_atomic(
        path,
        {
            "format": PRESET_FILE_FORMAT,
            "name": preset.name,
            "source": preset.source,
            "notes": preset.notes,
            "config": config_to_dict(preset.config),
            "result": result or {},
        },
        sort_keys=False,
    )  # fmt: skip  (env_kwargs keep their order: it is in the checkpoint)


def load_preset_file(path: Path) -> Preset:
    """The preset in the file ``path``; ValueError naming the file and the field otherwise."""
    if not Path(path).is_file():
        raise ValueError(f"{path}: no such preset file")
    raw = read_json_file(path, MAX_SETTINGS_BYTES, "a preset file", ValueError)
    if not isinstance(raw, dict) or raw.get("format") != PRESET_FILE_FORMAT:
        raise ValueError(f"{path}: not a preset file (format {PRESET_FILE_FORMAT!r} expected)")
    if not isinstance(raw.get("config"), dict) or not isinstance(raw.get("name", ""), str):
        raise ValueError(f"{path}: config: expected an object of DQNConfig fields")
    try:
        cfg: DQNConfig = config_from_dict(raw["config"])
        validate_config(cfg)
    except (ValueError, TypeError) as exc:
        raise ValueError(f"{path}: config: {exc}") from None
    return Preset(name=raw.get("name") or Path(path).stem, config=cfg,
                  source=str(raw.get("source", path)), notes=str(raw.get("notes", "")))  # fmt: skip

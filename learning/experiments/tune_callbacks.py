"""A Ray Tune callback that writes down which trials ended, so an interrupted search is told apart.

Tune catches Ctrl-C, saves the experiment and returns from ``Tuner.fit`` with the
running trials marked TERMINATED, like trials that finished or that ASHA stopped.
Only ended trials reach ``on_trial_complete`` / ``on_trial_error``; this callback
keeps their ids in a JSON file beside the experiment, which a ``Tuner.restore``
(which restores the callback with the run config) keeps adding to. Imported only
when a search runs: ``import ray.tune`` takes seconds.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from ray.tune import Callback

from sim.io.atomic import write_json_atomic

ENDED_NAME = "mjpath-ended.json"  #: beside Tune's experiment state


class EndedTrials(Callback):
    """Appends the id of every trial that ended (finished, stopped, errored) to ``path``."""

    def __init__(self, path: str) -> None:
        self.path = path

    def on_trial_complete(self, iteration: int, trials: list[Any], trial: Any, **info: Any) -> None:
        self._add(trial.trial_id)

    def on_trial_error(self, iteration: int, trials: list[Any], trial: Any, **info: Any) -> None:
        self._add(trial.trial_id)

    def _add(self, trial_id: str) -> None:
        write_json_atomic(self.path, sorted({*ended_trials(self.path), trial_id}))


def ended_trials(path: str | Path) -> set[str]:
    """The ids :class:`EndedTrials` wrote to ``path`` (empty when there is no file)."""
    try:
        return set(json.loads(Path(path).read_text()))
    except (OSError, ValueError):
        return set()

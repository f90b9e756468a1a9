"""Actuation latency of a whole number of control intervals (0 or 1 in the clutter task).

:class:`ActuationDelay` is a FIFO of commands: with ``intervals = 1`` the command given
at interval ``k`` is the one applied during interval ``k + 1``, and the first interval
applies the command the queue was reset with (the hover setpoint at the start).
"""

from __future__ import annotations

from collections import deque

import numpy as np


class ActuationDelay:
    """Delay commands by ``intervals`` control intervals (0 = pass through)."""

    def __init__(self, intervals: int) -> None:
        if intervals not in (0, 1):
            raise ValueError(f"latency: must be 0 or 1 control interval, got {intervals!r}")
        self.intervals = int(intervals)
        self._queue: deque[np.ndarray] = deque()

    def reset(self, command: np.ndarray) -> None:
        """Empty the queue and fill it with ``command`` (held until real commands arrive)."""
        self._queue.clear()
        for _ in range(self.intervals):
            self._queue.append(np.array(command, dtype=np.float64))

    def push(self, command: np.ndarray) -> np.ndarray:
        """Give ``command`` (now); returns the command to apply over this interval."""
        if self.intervals == 0:
            return command  # the caller's array, used before it changes
        self._queue.append(np.array(command, dtype=np.float64))
        return self._queue.popleft()

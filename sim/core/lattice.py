"""The waypoint lattice: points ``origin + delta * index`` over a box workspace.

A workspace of side ``L`` along an axis with step ``delta`` has ``round(L / delta) + 1``
points on that axis, both faces included, so the thesis' D4 (L = 3 m, delta = 0.1 m)
is a 31 x 31 x 31 lattice. Axes: x forward (start face x = 0, goal face x = L),
y left, z up.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum
from itertools import product
from math import prod

import numpy as np

from sim.io.limits import MAX_LATTICE_POINTS, check_count, lattice_points


class Move(IntEnum):
    """The thesis' six waypoint actions (table 3.7), in its action order."""

    UP = 0  # +z
    DOWN = 1  # -z
    LEFT = 2  # +y
    RIGHT = 3  # -y
    FORWARD = 4  # +x
    BACKWARD = 5  # -x


#: Index offsets of the thesis moves, row ``Move.X`` for action X; shape (6, 3).
THESIS_MOVES = np.array(
    [[0, 0, 1], [0, 0, -1], [0, 1, 0], [0, -1, 0], [1, 0, 0], [-1, 0, 0]], dtype=np.int64
)

#: All 26 neighbour offsets in a fixed (lexicographic) order; shape (26, 3).
MOVES_26 = np.array([m for m in product((-1, 0, 1), repeat=3) if any(m)], dtype=np.int64)


@dataclass(frozen=True)
class Lattice:
    """Regular lattice of waypoints.

    Attributes:
        delta: step between neighbouring points (m).
        shape: number of points per axis ``(nx, ny, nz)``.
        origin: position of index ``(0, 0, 0)`` (m).
    """

    delta: float
    shape: tuple[int, int, int]
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        # every table over the lattice (positions, occupancy, edges) is sized by this
        check_count(
            "lattice",
            prod(self.shape),
            MAX_LATTICE_POINTS,
            f"a lattice of {lattice_points(self.shape)}",
        )

    @classmethod
    def over(cls, workspace: tuple[float, float, float], delta: float) -> Lattice:
        """Lattice covering the box ``[0, workspace]`` with step ``delta``.

        Raises ValueError when ``delta`` is not positive, does not divide the
        workspace into whole steps (to 1e-6 of a step) or the lattice would have
        more than :data:`sim.io.limits.MAX_LATTICE_POINTS` points.
        """
        if not delta > 0:
            raise ValueError(f"lattice step delta must be > 0, got {delta}")
        points = [side / delta + 1 for side in workspace]
        check_count(
            "workspace",
            prod(points),
            MAX_LATTICE_POINTS,
            f"a lattice of {lattice_points(tuple(points))}",
        )
        counts = []
        for side in workspace:
            steps = side / delta
            if abs(steps - round(steps)) > 1e-6 or round(steps) < 1:
                raise ValueError(
                    f"delta={delta} m does not divide the workspace side {side} m into whole steps"
                )
            counts.append(round(steps) + 1)
        return cls(float(delta), (counts[0], counts[1], counts[2]))

    @property
    def size(self) -> int:
        """Total number of lattice points."""
        return self.shape[0] * self.shape[1] * self.shape[2]

    def position(self, index: np.ndarray | tuple[int, ...]) -> np.ndarray:
        """Position (m) of an index ``(..., 3)``; vectorised over leading axes."""
        return np.asarray(self.origin) + self.delta * np.asarray(index, dtype=np.float64)

    def positions(self) -> np.ndarray:
        """Every lattice position, shape ``(nx, ny, nz, 3)`` (m)."""
        grids = np.meshgrid(*(np.arange(n) for n in self.shape), indexing="ij")
        return self.position(np.stack(grids, axis=-1))

    def index(self, position: np.ndarray | tuple[float, ...]) -> np.ndarray:
        """Nearest lattice index of a position (m), shape ``(..., 3)`` int.

        Raises ValueError when the position lies outside the lattice by more than
        half a step.
        """
        raw = (np.asarray(position, dtype=np.float64) - np.asarray(self.origin)) / self.delta
        index = np.rint(raw).astype(np.int64)
        if not self.contains(index).all():
            raise ValueError(f"position {np.asarray(position).tolist()} is outside the lattice")
        return index

    def contains(self, index: np.ndarray) -> np.ndarray:
        """True where an index ``(..., 3)`` lies inside the lattice."""
        index = np.asarray(index)
        return np.all((index >= 0) & (index < np.asarray(self.shape)), axis=-1)

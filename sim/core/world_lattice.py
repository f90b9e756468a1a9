"""A World's lattice tables: occupancy and legal moves at every waypoint, cached.

:class:`LatticeTables` is the half of :class:`sim.core.world.World` that answers for a
whole :class:`~sim.core.lattice.Lattice` at once rather than for one point or segment.
Two ideas make a full table cheap:

* only lattice points (or segments) inside a robot-inflated obstacle AABB --
  MuJoCo's own bounding boxes, read by ``World`` -- are sent to ``mj_collision``;
  all others are free by construction. The lattice is a product of three axes, so
  that box test factors into three 1-D tests and an outer product;
* every query left goes to the batch probe model, many per ``mj_collision``.

Occupancy and edge tables depend only on the placed geometry and the lattice, so
they are kept until ``World.set_obstacles`` changes the geometry (it calls
:meth:`LatticeTables._clear_caches`); callers get copies.
"""

from __future__ import annotations

import numpy as np

from sim.core.lattice import Lattice
from sim.core.probes import ProbeModel
from sim.core.scene import Scene


def move_span(coords: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray]:
    """Per lattice coordinate along one axis, the lowest and highest coordinate a move of
    ``m`` steps along it covers (a point whose target is off the axis covers itself)."""
    other = coords.copy()
    if m > 0:
        other[:-m] = coords[m:]
    elif m < 0:
        other[-m:] = coords[:m]
    return np.minimum(coords, other), np.maximum(coords, other)


class LatticeTables:
    """Mixin of :class:`sim.core.world.World`: the lattice-wide occupancy and edge tables.

    The host sets, and keeps current with the placed obstacles, the attributes
    annotated below.
    """

    scene: Scene
    lattice: Lattice
    _batch: ProbeModel  # the batch probe model
    _aabb_low: np.ndarray  # (K, 3) world-frame obstacle AABB corners (m)
    _aabb_high: np.ndarray

    # tables kept per cache before it is emptied (a World sees few lattices)
    _CACHE_ENTRIES = 8

    def _clear_caches(self) -> None:
        self._occupancy_cache: dict[Lattice, np.ndarray] = {}
        self._edges_cache: dict[tuple, np.ndarray] = {}

    def _axes(self, lattice: Lattice) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per-axis coordinates (m): ``lattice.position(i)[a] == axes[a][i[a]]`` bitwise."""
        return tuple(  # same arithmetic as Lattice.position, so the same floats
            np.asarray(lattice.origin)[a] + lattice.delta * np.arange(n, dtype=np.float64)
            for a, n in enumerate(lattice.shape)
        )

    def _flat_positions(self, lattice: Lattice) -> np.ndarray:
        """``lattice.positions().reshape(-1, 3)``, cached (it does not depend on obstacles)."""
        cache = self.__dict__.setdefault("_position_cache", {})
        pos = cache.get(lattice)
        if pos is None:
            if len(cache) >= self._CACHE_ENTRIES:
                cache.clear()
            pos = cache[lattice] = lattice.positions().reshape(-1, 3)
        return pos

    def _near_lattice(self, lattice: Lattice, move: np.ndarray | None = None) -> np.ndarray:
        """``World._near_obstacles`` for every lattice point, or for every segment from
        each point ``i`` to ``i + move`` -> bool ``lattice.shape``.

        The lattice is a product of three axes, so the box test factors into three
        1-D tests and an outer product. Entries whose ``i + move`` leaves the lattice
        are meaningless (callers mask them out).
        """
        near = np.zeros(lattice.shape, dtype=bool)
        if len(self._aabb_low) == 0:
            return near
        r = self.scene.robot_radius
        lo = self._aabb_low - r
        hi = self._aabb_high + r
        low, high = [], []
        for a, coords in enumerate(self._axes(lattice)):
            lo_a, hi_a = move_span(coords, 0 if move is None else int(move[a]))
            low.append(lo_a)
            high.append(hi_a)
        for k in range(len(lo)):
            x, y, z = ((high[a] >= lo[k, a]) & (low[a] <= hi[k, a]) for a in range(3))
            near |= x[:, None, None] & y[None, :, None] & z[None, None, :]
        return near

    def occupancy(self, lattice: Lattice | None = None) -> np.ndarray:
        """Collision of the robot at every lattice point -> bool ``lattice.shape``.

        Only points inside a robot-inflated obstacle AABB (MuJoCo's own bounding
        boxes) are sent to ``mj_collision``; all others are free by construction.
        The answer is cached until :meth:`set_obstacles` changes the geometry.
        """
        lattice = lattice or self.lattice
        occ = self._occupancy_cache.get(lattice)
        if occ is None:
            occ = np.zeros(lattice.shape, dtype=bool)
            near = np.flatnonzero(self._near_lattice(lattice))
            if len(near):
                occ.reshape(-1)[near] = self._batch.points(self._flat_positions(lattice)[near])
            if len(self._occupancy_cache) >= self._CACHE_ENTRIES:
                self._occupancy_cache.clear()
            self._occupancy_cache[lattice] = occ
        return occ.copy()

    def edges_free(self, moves: np.ndarray, lattice: Lattice | None = None) -> np.ndarray:
        """Which lattice moves are legal -> bool ``(*lattice.shape, len(moves))``.

        A move from index ``i`` by offset ``moves[k]`` is legal when the target is
        inside the lattice, both ends are free and the swept segment is free.
        The answer is cached until :meth:`set_obstacles` changes the geometry.
        """
        lattice = lattice or self.lattice
        moves = np.asarray(moves, dtype=np.int64).reshape(-1, 3)
        key = (lattice, moves.tobytes())
        legal = self._edges_cache.get(key)
        if legal is None:
            legal = self._edges_free(moves, lattice)
            if len(self._edges_cache) >= self._CACHE_ENTRIES:
                self._edges_cache.clear()
            self._edges_cache[key] = legal
        return legal.copy()

    def _edges_free(self, moves: np.ndarray, lattice: Lattice) -> np.ndarray:
        shape = lattice.shape
        free = ~self.occupancy(lattice)
        strides = np.array([shape[1] * shape[2], shape[2], 1], dtype=np.int64)
        legal = np.zeros((len(moves), *shape), dtype=bool)
        sources, targets, where = [], [], []
        for k, move in enumerate(moves):
            # sources whose target i + move stays inside, and those targets
            src = tuple(slice(max(0, -m), n - max(0, m)) for m, n in zip(move, shape, strict=True))
            dst = tuple(slice(max(0, m), n - max(0, -m)) for m, n in zip(move, shape, strict=True))
            if any(s.start >= s.stop for s in src):
                continue
            ok = legal[k]
            ok[src] = free[src] & free[dst]
            check = np.flatnonzero(ok & self._near_lattice(lattice, move))
            sources.append(check)
            targets.append(check + int(move @ strides))
            where.append(check + k * lattice.size)
        if sources and sum(map(len, sources)):
            # one batched query for every move: fewer, fuller mj_collision calls
            pos = self._flat_positions(lattice)
            src, dst = np.concatenate(sources), np.concatenate(targets)
            legal.reshape(-1)[np.concatenate(where)] = ~self._batch.segments(pos[src], pos[dst])
        return np.moveaxis(legal, 0, -1).copy()

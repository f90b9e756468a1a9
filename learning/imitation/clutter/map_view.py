"""The sensor learner's memory: a local view of an occupancy map it builds from its own rays.

The env's observation is one scan: an obstacle that has left the fan (behind the vehicle,
between two rays as it closes in) is forgotten, and the DAgger learner on the bare
observation collided 3x as often as the classical peer, which keeps a map. The navigator
seed's learner saw a local view of its grid; here that view comes from the same rays:
:class:`MapView` adds every scan (``task.last_scan``, what the observation's ranges were
read from) to an online :class:`sim.sensing.occupancy.OccupancyMap` of the lattice, and
gives the learner, around the commanded setpoint's cell ``c``:

* ``occupied``: 1 where a cell ``c + o`` of the crop (offsets ``|o| <= half`` per axis,
  in C order over ``(dx, dy, dz)``) holds a hit, 0 elsewhere and off the grid;
* ``outside``: 1 where ``c + o`` is off the lattice (a move there keeps the setpoint);
* ``legal``: for each of the six moves in action order, 1 when its target cell is on the
  lattice and not blocked on the map inflated by ``radius`` (no hit cell's box within
  ``radius`` of its centre, :meth:`OccupancyMap.inflated`). Where ``c`` itself is not
  blocked this is the sense-plan-act baseline's edge table at ``c``; where it is (the
  vehicle lags its setpoint, which may run into what a later scan shows), the moves out
  of it, the baseline's escape rule.

No privileged input: the map holds only what the rays returned, and the lattice (its
cell, origin and the setpoint's cell) is the vehicle's own command frame. The features
are appended to the env's observation, in that order, so the network's input is
``obs_dim + MapView.size``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from learning.evaluation.clutter_baselines import scan_fields
from sim.core.lattice import THESIS_MOVES
from sim.sensing.occupancy import OccupancyMap, inflation_offsets

#: the SensePlanAct baseline's inflation, which it needs with a 50-ray fan (m)
DEFAULT_RADIUS = 0.2
#: crop half extents (cells) along x, y, z
DEFAULT_HALF = (2, 2, 1)


@dataclass(frozen=True)
class MapViewSpec:
    """What a learner's view holds: stored in its checkpoint's config as ``map_view``."""

    radius: float = DEFAULT_RADIUS
    half: tuple[int, int, int] = DEFAULT_HALF
    mask: bool = True
    """act only on moves the ``legal`` features allow, wherever one is (:meth:`MapView.choose`)"""
    repeats: int = 1
    """a move taken this often from the setpoint's cell is not repeated there while a
    less-taken allowed move is (:meth:`MapView.choose`); 0: no such rule"""

    def __post_init__(self) -> None:
        if not (np.isfinite(self.radius) and 0 <= self.radius <= 1.0):
            raise ValueError(f"map_view.radius: must be in [0, 1] m, got {self.radius!r}")
        half = tuple(self.half)
        if len(half) != 3 or not all(isinstance(h, int) and 0 <= h <= 4 for h in half):
            raise ValueError(f"map_view.half: three whole numbers in [0, 4], got {self.half!r}")
        if not isinstance(self.mask, bool):
            raise ValueError(f"map_view.mask: true or false, got {self.mask!r}")
        if type(self.repeats) is not int or not 0 <= self.repeats <= 1000:
            raise ValueError(f"map_view.repeats: a whole number in [0, 1000], got {self.repeats!r}")

    @property
    def crop_cells(self) -> int:
        return int(np.prod([2 * h + 1 for h in self.half]))

    @property
    def size(self) -> int:
        """Features appended to the observation."""
        return 2 * self.crop_cells + len(THESIS_MOVES)

    def to_dict(self) -> dict[str, Any]:
        return {"radius": self.radius, "half": list(self.half), "mask": self.mask,
                "repeats": self.repeats}  # fmt: skip

    @classmethod
    def from_dict(cls, raw: Any) -> MapViewSpec:
        """The spec of a checkpoint's ``map_view`` entry; ValueError naming a bad field."""
        if not isinstance(raw, dict) or set(raw) - {"radius", "half", "mask", "repeats"}:
            raise ValueError(
                f"map_view: expected {{radius, half, mask, repeats}}, got {raw!r}"[:200]
            )
        half = raw.get("half", list(DEFAULT_HALF))
        if not isinstance(half, list | tuple) or not all(type(h) is int for h in half):
            raise ValueError(f"map_view.half: three whole numbers, got {half!r}"[:200])
        radius = raw.get("radius", DEFAULT_RADIUS)
        if type(radius) not in (int, float):
            raise ValueError(f"map_view.radius: a number, got {radius!r}"[:200])
        mask = raw.get("mask", cls.mask)
        if not isinstance(mask, bool):
            raise ValueError(f"map_view.mask: true or false, got {mask!r}"[:200])
        repeats = raw.get("repeats", cls.repeats)
        if type(repeats) is not int:
            raise ValueError(f"map_view.repeats: a whole number, got {repeats!r}"[:200])
        return cls(float(radius), tuple(half), mask, repeats)


class MapView:
    """One episode's map and its features (module docstring); :meth:`start` it on every reset."""

    def __init__(self, spec: MapViewSpec = MapViewSpec()) -> None:
        self.spec = spec
        self.map: OccupancyMap | None = None
        half = np.array(spec.half)
        axes = [np.arange(-h, h + 1) for h in half]
        self._crop = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
        self._pad = 0  # set in start(): the crop and a neighbour's inflation fit inside
        self._moves = np.asarray(THESIS_MOVES, np.int64)
        self._inflate: np.ndarray | None = None
        self._inside: np.ndarray | None = None  # the lattice's cells, True, in the padded grid
        self._here: tuple[int, int, int] = (0, 0, 0)
        self._taken: dict[tuple[int, int, int], np.ndarray] = {}

    def start(self, task: Any) -> None:
        shape, cell = tuple(int(n) for n in task.lattice_shape), float(task.cell)
        if self.map is None or self.map.shape != shape or self.map.cell != cell:
            self.map = OccupancyMap(shape, cell, task.origin)
            self._inflate = inflation_offsets(self.spec.radius, cell)
            reach = 1 + int(np.abs(self._inflate).max(initial=0))
            self._pad = max(max(self.spec.half), reach)
            self._inside = np.pad(np.ones(shape, bool), self._pad)
        else:
            self.map.origin = np.asarray(task.origin, np.float64).copy()
            self.map.reset()
        self._taken = {}

    def features(self, task: Any) -> np.ndarray:
        """Add ``task.last_scan`` to the map; float32 ``(spec.size,)`` around the setpoint."""
        assert self.map is not None and self._inside is not None and self._inflate is not None, (
            "start() the view first"
        )
        self.map.update(*scan_fields(task.last_scan), float(task.max_range))
        p, inside = self._pad, self._inside
        occupied = np.pad(self.map.occupied, p)
        self._here = tuple(int(i) for i in task.setpoint_index)
        here = np.asarray(self._here, np.int64) + p
        crop = tuple((here + self._crop).T)
        # blocked(t): an occupied cell within radius of t's centre (OccupancyMap.inflated)
        cells = here + self._moves  # (6, 3)
        probe = (cells[:, None, :] + self._inflate[None, :, :]).reshape(-1, 3)
        blocked = occupied[tuple(probe.T)].reshape(len(cells), -1).any(axis=1)
        legal = inside[tuple(cells.T)] & ~blocked
        return np.concatenate([occupied[crop], ~inside[crop], legal]).astype(np.float32)

    def free_table(self) -> np.ndarray:
        """bool ``(nx, ny, nz, 6)``: the map's edge table inflated by ``radius``
        (:meth:`OccupancyMap.edge_free`): the moves between two unblocked cells."""
        assert self.map is not None, "start() the view first"
        return self.map.edge_free(self.spec.radius)

    def legal(self, features: np.ndarray) -> np.ndarray:
        """The six ``legal`` bits of a :meth:`features` vector (or a batch of them)."""
        return np.asarray(features)[..., -len(THESIS_MOVES) :] > 0.5

    def choose(self, q: np.ndarray, features: np.ndarray) -> int:
        """The action for scores ``q`` (6,) at the last :meth:`features` (its cell):

        1. with ``spec.mask``, only the legal moves count, wherever one is (all six where
           none is);
        2. with ``spec.repeats = k > 0``, a best move already taken ``k`` times from this
           cell gives way to the best of the allowed moves taken least often from it. A
           memoryless network can loop between two cells that look alike to it (the
           learner without this rule timed out in 6 % of medium-density episodes, most
           in such a two-cell loop); the rule breaks a loop after k rounds (1 by
           default: the first time a move would be taken again from a cell) and keeps
           the network's choice everywhere else, as the arm's
           :class:`learning.dqn.episode_memory.EpisodeMemoryPolicy` does.

        It does not count the move: :meth:`taken` does, for whoever acted."""
        q = np.asarray(q, np.float64)
        legal = self.legal(features)
        allowed = legal if self.spec.mask and legal.any() else np.ones(len(q), bool)
        best = int(np.where(allowed, q, -np.inf).argmax())
        counts = self._taken.get(self._here)
        if self.spec.repeats and counts is not None and counts[best] >= self.spec.repeats:
            fewest = allowed & (counts == counts[allowed].min())
            best = int(np.where(fewest, q, -np.inf).argmax())
        return best

    def taken(self, action: int) -> None:
        """Count ``action`` as taken from the last :meth:`features` call's cell."""
        self._taken.setdefault(self._here, np.zeros(len(THESIS_MOVES), np.int64))[action] += 1


class MapViewPolicy:
    """A network that reads the observation plus its :class:`MapView`, one view per slot
    (a :class:`learning.evaluation.harness.Policy`). ``inner`` (a QPolicy) scores the
    joined vector; each view picks the action (:meth:`MapView.choose`: its mask and its
    rule against repeats, as the spec says)."""

    def __init__(self, inner: Any, spec: MapViewSpec, name: str | None = None) -> None:
        self.inner, self.spec = inner, spec
        self.name = name or getattr(inner, "name", "dagger")
        self.views: dict[int, MapView] = {}
        self.tasks: dict[int, Any] = {}

    def reset(self, slot: int, env: Any, obs: np.ndarray, info: dict[str, Any]) -> None:
        self.tasks[slot] = env.unwrapped.task
        self.views.setdefault(slot, MapView(self.spec)).start(self.tasks[slot])

    def act(self, obs: np.ndarray, slots: np.ndarray) -> np.ndarray:
        views = [self.views[int(s)] for s in slots]
        extra = np.stack(
            [v.features(self.tasks[int(s)]) for v, s in zip(views, slots, strict=True)]
        )
        q = self.inner.q_values(np.concatenate([np.asarray(obs, np.float32), extra], axis=1))
        actions = np.array([v.choose(qi, x) for v, qi, x in zip(views, q, extra, strict=True)])
        for view, action in zip(views, actions, strict=True):
            view.taken(int(action))
        return actions

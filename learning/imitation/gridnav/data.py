"""GridNav expert data: the A* expert, its datasets, and the split by map.

* **Dataset** (:func:`expert_dataset`): one sample per expert step on each map: the
  features of :class:`sim.gridnav.maps.ObsSpec` at the current cell (history and visits
  as the expert produced them), the label = the A* path's next move (4-connected,
  ``planners.astar.GridSearch``), and the set of *all* optimal moves from the
  distance field (``(N, 4)`` bool), because several moves are often equally short.
  :class:`NavDataset` saves the ``.npz`` layout of
  ``tests/data/robot_navigation/*.npz`` plus map ids, seeds and optimal moves.
* **Expert** (:class:`Expert`): A*'s next move and the optimal-move set from any
  cell of a set of maps (DAgger labels learner states with it).
* **Expert policy** (:class:`ExpertPolicy`): the same A* as a ``learning.evaluation.harness``
  policy on ``mjpath/GridNav-v0`` (``mjpath evaluate --planner astar``).
* **Split** (:func:`split_by_map`): train/val/test by map, never by sample: the
  samples of one map are correlated.

The learners that consume these datasets are in :mod:`learning.imitation.gridnav.train`.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from planners.astar import GridSearch
from sim.gridnav.maps import MOVES, GridMap, GridNavSim, ObsSpec, optimal_moves


@dataclass
class NavDataset:
    """Samples with their maps; ``.npz`` keys extend the external file's layout.

    Attributes:
        X: ``(N, F)`` float32 features (``spec`` layout).
        y: ``(N,)`` int8 expert move.
        optimal: ``(N, 4)`` bool, every move on some shortest path.
        map_ids: ``(N,)`` int64 index into the per-map arrays.
        maps: the maps (per-map arrays are derived from them).
        spec: feature layout.
    """

    X: np.ndarray
    y: np.ndarray
    optimal: np.ndarray
    map_ids: np.ndarray
    maps: list[GridMap]
    spec: ObsSpec

    def __len__(self) -> int:
        return len(self.y)

    def subset_maps(self, keep: np.ndarray) -> NavDataset:
        """The samples of the maps whose index is in ``keep`` (maps renumbered)."""
        keep = np.asarray(keep, dtype=np.int64)
        new_id = np.full(len(self.maps), -1, np.int64)
        new_id[keep] = np.arange(len(keep))
        rows = new_id[self.map_ids] >= 0
        return NavDataset(
            self.X[rows],
            self.y[rows],
            self.optimal[rows],
            new_id[self.map_ids[rows]],
            [self.maps[i] for i in keep],
            self.spec,
        )

    def save(self, path: str | Path) -> None:
        """Write ``.npz`` atomically: ``X_train y_train env_indices path_lengths
        obstacle_counts obstacle_densities`` (external layout; ``path_lengths`` =
        samples + 1 per map) plus ``map_ids map_seeds optimal_moves starts goals
        occupancy obs_spec``."""
        path = Path(path)
        n_cells = np.array([m.occupancy.size for m in self.maps])
        counts = np.array([m.occupancy.sum() for m in self.maps], np.int64)
        tmp = path.with_name(path.name + ".tmp.npz")
        np.savez_compressed(
            tmp,
            X_train=self.X.astype(np.float32),
            y_train=self.y.astype(np.int8),
            env_indices=np.arange(len(self.maps), dtype=np.int64),
            path_lengths=np.bincount(self.map_ids, minlength=len(self.maps)) + 1,
            obstacle_counts=counts,
            obstacle_densities=counts / n_cells,
            map_ids=self.map_ids,
            map_seeds=np.array([m.seed for m in self.maps], np.int64),
            optimal_moves=self.optimal,
            starts=np.array([m.start for m in self.maps], np.int64),
            goals=np.array([m.goal for m in self.maps], np.int64),
            occupancy=np.stack([m.occupancy for m in self.maps]),
            obs_spec=json.dumps(dataclasses.asdict(self.spec)),
        )
        tmp.replace(path)

    @classmethod
    def load(cls, path: str | Path) -> NavDataset:
        """Read a file written by :meth:`save`."""
        with np.load(path) as d:
            maps = [
                GridMap(o, tuple(s), tuple(g), int(seed))
                for o, s, g, seed in zip(
                    d["occupancy"], d["starts"], d["goals"], d["map_seeds"], strict=True
                )
            ]
            spec = ObsSpec(**json.loads(str(d["obs_spec"])))
            return cls(d["X_train"], d["y_train"], d["optimal_moves"], d["map_ids"], maps, spec)


def path_actions(path: np.ndarray) -> np.ndarray:
    """Move indices ``(N-1,)`` along a 4-connected cell path ``(N, 2)``."""
    steps = np.diff(path, axis=0)
    match = np.all(steps[:, None, :] == MOVES[None], axis=2)
    if not np.all(match.sum(axis=1) == 1):
        raise ValueError("path is not a sequence of 4-connected moves")
    return match.argmax(axis=1)


class Expert:
    """The A* expert on a set of maps: next move and optimal-move set from any cell."""

    def __init__(self, maps: list[GridMap]) -> None:
        self.maps = maps
        self.searches = [GridSearch(m.occupancy, connectivity=4, cost="unit") for m in maps]
        self.dist = np.stack([m.distance() for m in maps])

    def act(self, idx: np.ndarray, pos: np.ndarray) -> np.ndarray:
        """A*'s first move from ``pos[i]`` on map ``idx[i]`` (pos must not be the goal)."""
        out = np.empty(len(idx), np.int64)
        for k, (i, p) in enumerate(zip(idx, pos, strict=True)):
            path = self.searches[i].plan(p, self.maps[i].goal).path
            out[k] = path_actions(path[:2])[0]
        return out

    def optimal(self, idx: np.ndarray, pos: np.ndarray) -> np.ndarray:
        """``(B, 4)`` optimal-move masks."""
        return optimal_moves(self.dist[idx], pos)


class ExpertPolicy:
    """A* as a batched ``learning.evaluation.harness.Policy`` on ``mjpath/GridNav-v0``.

    At reset it plans start -> goal on the episode's map (``env.unwrapped.map``) and
    then plays the moves in order; none is refused, since the grid is the geometry.
    """

    name = "astar"

    def __init__(self) -> None:
        self.plans: dict[int, list[int]] = {}

    def reset(self, slot: int, env: Any, obs: np.ndarray, info: dict[str, Any]) -> None:
        m = getattr(env.unwrapped, "map", None)
        if not isinstance(m, GridMap):
            raise ValueError(
                f"{env.spec.id if env.spec else env}: the GridNav expert needs a GridMap"
            )
        path = GridSearch(m.occupancy, connectivity=4, cost="unit").plan(m.start, m.goal).path
        self.plans[slot] = path_actions(path).tolist()[::-1]  # pop() gives the next move

    def act(self, obs: np.ndarray, slots: np.ndarray) -> np.ndarray:
        return np.array([self.plans[s].pop() for s in slots], dtype=np.int64)


def expert_dataset(maps: list[GridMap], spec: ObsSpec) -> NavDataset:
    """One sample per step of the A* path on every map (see the module docstring)."""
    expert = Expert(maps)
    plans = [s.plan(m.start, m.goal) for s, m in zip(expert.searches, maps, strict=True)]
    actions = [path_actions(p.path) for p in plans]
    sim = GridNavSim(maps, spec)
    xs, ys, opts, ids = [], [], [], []
    for t in range(max(len(a) for a in actions)):
        rows = np.flatnonzero(~sim.done)
        a = np.zeros(len(maps), np.int64)
        a[rows] = [actions[i][t] for i in rows]
        xs.append(sim.observe()[rows])
        ys.append(a[rows])
        opts.append(expert.optimal(rows, sim.pos[rows]))
        ids.append(rows)
        sim.step(a)
    if not sim.success.all():
        raise RuntimeError("the A* expert did not reach every goal")
    order = np.argsort(np.concatenate(ids), kind="stable")  # map-contiguous, like the external file
    return NavDataset(
        np.concatenate(xs)[order],
        np.concatenate(ys)[order].astype(np.int8),
        np.concatenate(opts)[order],
        np.concatenate(ids)[order].astype(np.int64),
        maps,
        spec,
    )


def split_by_map(
    n_maps: int, fractions: tuple[float, float, float], rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Disjoint map indices ``(train, val, test)`` in the given proportions."""
    f = np.asarray(fractions, dtype=float)
    if f.shape != (3,) or np.any(f < 0) or not np.isclose(f.sum(), 1.0):
        raise ValueError(
            f"fractions must be three non-negative numbers summing to 1, got {fractions}"
        )
    perm = rng.permutation(n_maps)
    a, b = round(f[0] * n_maps), round((f[0] + f[1]) * n_maps)
    return np.sort(perm[:a]), np.sort(perm[a:b]), np.sort(perm[b:])

"""Random 10x10 navigation grids and what a robot with a local view sees in them.

This is the world of the seed's "2D point-robot navigator" (``mjpath/GridNav-v0``):
a square grid of cells, True = obstacle, a start and a goal cell. The grid *is* the
geometry here (there is no MuJoCo model behind it), so nothing is duplicated.

Maps (:func:`random_gridmap`): the number of obstacles is uniform in
``[round(d_lo * H * W), round(d_hi * H * W)]`` (density 0.1-0.4 by default, the
external dataset's 10..39 obstacles per map), placed uniformly without repetition;
start and goal are distinct free cells at Manhattan distance >= 3; the map is kept
only if the goal is reachable with 4-connected moves (checked with
``planners.astar.distance_field``). Everything random comes from the Generator.

Moves (array axis order, row first): UP(0) = row - 1, DOWN(1) = row + 1,
LEFT(2) = col - 1, RIGHT(3) = col + 1.

Observation features (:class:`ObsSpec`, :func:`encode`), in this order:

======================  ============  ==============================================
block                   length        meaning
======================  ============  ==============================================
view                    ``v * v``     obstacle (1) or free (0) cells of the ``v x v``
                                      window centred on the robot, row-major, rows
                                      top (row - r) to bottom; cells outside the
                                      grid are 1; the centre is always 0
goal delta (optional)   2             goal row - row, goal col - col (cells)
history (optional)      ``4 k``       the last ``k`` actions one-hot, oldest first,
                                      all-zero blocks before the episode's k-th step
visits (optional)       ``v * v``     visits of each view cell so far (current cell
                                      included), ``min(count, 3) / 3``
memory (optional)       ``3 m * m``   egocentric ``m x m`` crop of what the robot has
                                      seen in this episode: known obstacle, seen,
                                      visits ``min(count, 3) / 3`` (three blocks)
======================  ============  ==============================================

``ObsSpec()`` (3x3 view + goal delta, 11 features) is the layout of
``tests/data/robot_navigation/large_training_dataset.npz``;
``ObsSpec(view=5, goal_delta=False, history=3)`` (37 features) is the layout of
``small_training_dataset.npz`` (verified in tests/test_gridnav.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planners.astar import distance_field

UP, DOWN, LEFT, RIGHT = 0, 1, 2, 3
ACTION_NAMES = ("UP", "DOWN", "LEFT", "RIGHT")
MOVES = np.array([[-1, 0], [1, 0], [0, -1], [0, 1]], dtype=np.int64)
VISIT_CAP = 3


@dataclass(frozen=True)
class GridMap:
    """One navigation problem.

    Attributes:
        occupancy: ``(H, W)`` bool, True = obstacle.
        start, goal: ``(row, col)`` free cells.
        seed: the seed of the Generator that drew it (-1 for hand-built maps).
    """

    occupancy: np.ndarray
    start: tuple[int, int]
    goal: tuple[int, int]
    seed: int = -1

    def __post_init__(self) -> None:
        occ = np.asarray(self.occupancy, dtype=bool)
        if occ.ndim != 2:
            raise ValueError(f"occupancy must be 2-D, got shape {occ.shape}")
        for name in ("start", "goal"):
            r, c = getattr(self, name)
            if not (0 <= r < occ.shape[0] and 0 <= c < occ.shape[1]) or occ[r, c]:
                raise ValueError(f"{name} {(r, c)} is outside the grid or blocked")
        object.__setattr__(self, "occupancy", occ)
        object.__setattr__(self, "start", (int(self.start[0]), int(self.start[1])))
        object.__setattr__(self, "goal", (int(self.goal[0]), int(self.goal[1])))

    def distance(self) -> np.ndarray:
        """``(H, W)`` 4-connected cost-to-goal in moves (inf: blocked or unreachable)."""
        return distance_field(self.occupancy, self.goal, 4, "unit")


@dataclass(frozen=True)
class MapConfig:
    """Distribution of random maps.

    Attributes:
        size: grid side (cells).
        density: (low, high) obstacle fraction; the count is uniform in between.
        min_manhattan: least start-goal Manhattan distance (cells).
        max_tries: draws before giving up (a ValueError).
    """

    size: int = 10
    density: tuple[float, float] = (0.1, 0.4)
    min_manhattan: int = 3
    max_tries: int = 1000

    def __post_init__(self) -> None:
        lo, hi = self.density
        if not 0.0 <= lo <= hi < 1.0:
            raise ValueError(f"density must satisfy 0 <= low <= high < 1, got {self.density}")
        if self.size < 2 or self.min_manhattan > 2 * (self.size - 1):
            raise ValueError(f"no start/goal pair of Manhattan >= {self.min_manhattan} fits")


def random_gridmap(
    rng: np.random.Generator, cfg: MapConfig = MapConfig(), seed: int = -1
) -> GridMap:
    """A solvable random map drawn from ``rng`` (see the module docstring)."""
    n = cfg.size * cfg.size
    lo, hi = round(cfg.density[0] * n), round(cfg.density[1] * n)
    for _ in range(cfg.max_tries):
        occ = np.zeros(n, dtype=bool)
        occ[rng.choice(n, size=int(rng.integers(lo, hi + 1)), replace=False)] = True
        occ = occ.reshape(cfg.size, cfg.size)
        free = np.argwhere(~occ)
        if len(free) < 2:
            continue
        s, g = free[rng.choice(len(free), size=2, replace=False)]
        if np.abs(s - g).sum() < cfg.min_manhattan:
            continue
        m = GridMap(occ, (s[0], s[1]), (g[0], g[1]), seed)
        if np.isfinite(m.distance()[m.start]):
            return m
    raise ValueError(f"no solvable map in {cfg.max_tries} draws for {cfg}")


def map_seeds(root: int, n: int) -> np.ndarray:
    """Seeds ``root * 10**6 + i`` for ``i < n``: disjoint for distinct roots."""
    if not 0 <= n <= 10**6 or root < 0:
        raise ValueError(f"need root >= 0 and 0 <= n <= 1e6, got root={root}, n={n}")
    return root * 10**6 + np.arange(n, dtype=np.int64)


def maps_from_seeds(seeds: np.ndarray, cfg: MapConfig = MapConfig()) -> list[GridMap]:
    """One map per seed, each from its own ``np.random.default_rng(seed)``."""
    return [random_gridmap(np.random.default_rng(int(s)), cfg, int(s)) for s in seeds]


def optimal_moves(dist: np.ndarray, pos: np.ndarray) -> np.ndarray:
    """``(B, 4)`` bool: moves from ``pos`` that lie on some shortest path.

    Args:
        dist: ``(B, H, W)`` cost-to-goal fields; pos: ``(B, 2)`` cells.
    All False at the goal itself.
    """
    b = np.arange(len(pos))
    h, w = dist.shape[1:]
    nxt = pos[:, None, :] + MOVES[None]
    inside = (nxt[..., 0] >= 0) & (nxt[..., 0] < h) & (nxt[..., 1] >= 0) & (nxt[..., 1] < w)
    nr, nc = np.clip(nxt[..., 0], 0, h - 1), np.clip(nxt[..., 1], 0, w - 1)
    here = dist[b, pos[:, 0], pos[:, 1]]
    return inside & (dist[b[:, None], nr, nc] == here[:, None] - 1)


@dataclass(frozen=True)
class ObsSpec:
    """Which feature blocks an observation has (see the module docstring table).

    Attributes:
        view: side of the local view window (odd).
        goal_delta: append (goal row - row, goal col - col).
        history: last k actions one-hot (0 = none).
        visits: append the visit-count channel of the view window.
        memory: side of the egocentric seen-map crop (odd; 0 = none).
    """

    view: int = 3
    goal_delta: bool = True
    history: int = 0
    visits: bool = False
    memory: int = 0

    def __post_init__(self) -> None:
        if self.view < 1 or self.view % 2 == 0 or self.history < 0:
            raise ValueError(f"view must be odd >= 1 and history >= 0: {self}")
        if self.memory and self.memory % 2 == 0:
            raise ValueError(f"memory must be odd or 0: {self}")

    @property
    def pad(self) -> int:
        """Border (cells) the simulator keeps around the grid for windows."""
        return max(self.view, self.memory) // 2

    @property
    def size(self) -> int:
        """Feature count."""
        v2 = self.view * self.view
        return (
            v2
            + 2 * self.goal_delta
            + 4 * self.history
            + v2 * self.visits
            + 3 * self.memory * self.memory
        )

    @property
    def stateful(self) -> bool:
        """True when features depend on more than the current cell."""
        return bool(self.history or self.visits or self.memory)

    def names(self) -> list[str]:
        """One name per feature, in layout order (for docs and checks)."""
        r = self.view // 2
        out = [f"view[{i},{j}]" for i in range(-r, r + 1) for j in range(-r, r + 1)]
        if self.goal_delta:
            out += ["goal_drow", "goal_dcol"]
        for k in range(self.history, 0, -1):
            out += [f"act[t-{k}]={a}" for a in ACTION_NAMES]
        if self.visits:
            out += [f"visits[{i},{j}]" for i in range(-r, r + 1) for j in range(-r, r + 1)]
        q = self.memory // 2
        for ch in ("mem_obst", "mem_seen", "mem_visits") if self.memory else ():
            out += [f"{ch}[{i},{j}]" for i in range(-q, q + 1) for j in range(-q, q + 1)]
        return out


def window(grid: np.ndarray, pos: np.ndarray, side: int, pad: int) -> np.ndarray:
    """``(B, side*side)`` row-major windows of padded ``grid (B, H+2p, W+2p)`` at ``pos``."""
    r = side // 2
    off = np.arange(-r, r + 1)
    rows = pos[:, 0, None, None] + pad + off[None, :, None]
    cols = pos[:, 1, None, None] + pad + off[None, None, :]
    return grid[np.arange(len(pos))[:, None, None], rows, cols].reshape(len(pos), -1)


def encode(
    spec: ObsSpec,
    occ_padded: np.ndarray,
    pos: np.ndarray,
    goal: np.ndarray,
    history: np.ndarray | None = None,
    visits_padded: np.ndarray | None = None,
    seen_padded: np.ndarray | None = None,
) -> np.ndarray:
    """``(B, spec.size)`` float32 features.

    Args:
        occ_padded: ``(B, H+2p, W+2p)`` bool occupancy padded with True (outside =
            obstacle) by exactly ``p = spec.pad`` cells.
        pos, goal: ``(B, 2)`` int cells.
        history: ``(B, spec.history)`` int actions oldest first, -1 = none.
        visits_padded: ``(B, H+2p, W+2p)`` int visit counts (0 outside the grid).
        seen_padded: ``(B, H+2p, W+2p)`` bool cells observed so far.
    """
    p = spec.pad
    parts = [window(occ_padded, pos, spec.view, p).astype(np.float32)]
    if spec.goal_delta:
        parts.append((goal - pos).astype(np.float32))
    if spec.history:
        h = np.asarray(history)
        onehot = (h[:, :, None] == np.arange(4)[None, None, :]).astype(np.float32)
        parts.append(onehot.reshape(len(pos), -1))
    if spec.visits:
        v = window(visits_padded, pos, spec.view, p)
        parts.append(np.minimum(v, VISIT_CAP).astype(np.float32) / VISIT_CAP)
    if spec.memory:
        seen = window(seen_padded, pos, spec.memory, p)
        obst = window(occ_padded, pos, spec.memory, p) & seen
        v = window(visits_padded, pos, spec.memory, p)
        parts += [
            obst.astype(np.float32),
            seen.astype(np.float32),
            np.minimum(v, VISIT_CAP).astype(np.float32) / VISIT_CAP,
        ]
    return np.concatenate(parts, axis=1)


class GridNavSim:
    """``B`` GridNav episodes stepped in lockstep (numpy, no Python loop over B).

    The single-episode env and the batched rollouts of DAgger and evaluation both
    step through this class, so they share one definition of a step: a move into an
    obstacle or off the grid is refused (the robot stays) and counted as a
    collision; the attempted action still enters the history; reaching the goal
    ends the episode. Episodes that are done ignore further actions.

    State arrays (public, read-only for callers): ``pos``, ``goal`` ``(B, 2)``;
    ``history`` ``(B, k)`` oldest first, -1 = none; ``visits``/``seen`` padded
    ``(B, H+2p, W+2p)``; ``steps``, ``collisions``, ``moves`` (successful moves)
    ``(B,)`` int; ``success``/``done`` ``(B,)`` bool.
    """

    def __init__(self, maps: list[GridMap], spec: ObsSpec) -> None:
        if not maps:
            raise ValueError("GridNavSim needs at least one map")
        self.spec, self.maps = spec, maps
        p = spec.pad
        occ = np.stack([m.occupancy for m in maps])
        self.shape = occ.shape[1:]
        self.occ = np.pad(occ, ((0, 0), (p, p), (p, p)), constant_values=True)
        self.goal = np.array([m.goal for m in maps], dtype=np.int64)
        self.reset()

    def reset(self) -> None:
        """Every episode back to its start cell."""
        b = len(self.maps)
        self.pos = np.array([m.start for m in self.maps], dtype=np.int64)
        self.history = np.full((b, self.spec.history), -1, dtype=np.int64)
        self.visits = np.zeros(self.occ.shape, dtype=np.int32)
        self.seen = np.zeros(self.occ.shape, dtype=bool)
        self.steps = np.zeros(b, dtype=np.int64)
        self.collisions = np.zeros(b, dtype=np.int64)
        self.moves = np.zeros(b, dtype=np.int64)
        self.success = np.zeros(b, dtype=bool)
        self.done = np.zeros(b, dtype=bool)
        self._arrive(np.ones(b, dtype=bool))

    def _arrive(self, rows: np.ndarray) -> None:
        p, r = self.spec.pad, self.spec.view // 2
        idx = np.flatnonzero(rows)
        pr, pc = self.pos[idx, 0] + p, self.pos[idx, 1] + p
        self.visits[idx, pr, pc] += 1
        for dr in range(-r, r + 1):
            for dc in range(-r, r + 1):
                self.seen[idx, pr + dr, pc + dc] = True

    def observe(self) -> np.ndarray:
        """``(B, spec.size)`` float32 features of the current states."""
        return encode(
            self.spec, self.occ, self.pos, self.goal, self.history, self.visits, self.seen
        )

    def free_moves(self) -> np.ndarray:
        """``(B, 4)`` bool: moves that would not be refused."""
        p = self.spec.pad
        nxt = self.pos[:, None, :] + MOVES[None] + p
        return ~self.occ[np.arange(len(self.pos))[:, None], nxt[..., 0], nxt[..., 1]]

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Apply ``actions (B,)`` to the episodes not done.

        Returns:
            ``(collided, reached)``, ``(B,)`` bool each (False for done rows).
        """
        a = np.asarray(actions, dtype=np.int64)
        if a.shape != (len(self.pos),) or np.any((a < 0) | (a > 3)):
            raise ValueError(f"actions must be ({len(self.pos)},) ints in 0..3")
        act = ~self.done
        free = self.free_moves()[np.arange(len(a)), a]
        collided = act & ~free
        moved = act & free
        self.pos[moved] += MOVES[a[moved]]
        if self.spec.history:
            self.history[act] = np.concatenate([self.history[act, 1:], a[act, None]], axis=1)
        self.steps[act] += 1
        self.collisions[collided] += 1
        self.moves[moved] += 1
        self._arrive(moved)
        reached = moved & np.all(self.pos == self.goal, axis=1)
        self.success |= reached
        self.done |= reached
        return collided, reached

"""Seeded streams of UavGrid episodes for N envs, their new layouts built ahead in bulk.

A reset of :class:`sim.uav.task.UavGridTask` draws from the env's generator: on a new
layout (:func:`sim.core.layouts.random_layout`) the obstacles
(:func:`~sim.core.layouts.draw_obstacles`), then MuJoCo's tables of them, then a start
and goal (:func:`~sim.core.layouts.draw_endpoints`, which reads the tables' component
labels; a layout without endpoints is drawn again); on a kept layout
(``layout_episodes`` > 1, :func:`sim.uav.task.keeps_layout`) only a start and goal.
None of this depends on the actions taken, so env ``e``'s whole sequence of episodes
is fixed by its seed, and :class:`LayoutPool` draws it *ahead*: when an env asks
for an episode and has none ready, every env that streams tops up its queue to
``depth`` episodes, in rounds, and each round's new layouts are tabled together
by one :class:`sim.core.lattice_batch.LatticeBatch` call (many layouts per
``mj_collision``; the tables equal ``World``'s, entry for entry). What the env then reads
off an episode is made per fill too, each in one call over the fill: the component labels
and the start/goal candidates (:class:`sim.core.layouts.Endpoints`, kept with the layout
for its later episodes), the refused-move tables, the kernel's obstacle rows, and every
new episode's fewest moves (:func:`sim.core.lattice_graph.steps_many`, which the single
env searches at the episode's end: the same search, the same number).

Seed-to-episode mapping (the same as the single env's, so nothing that depends on it
changed): after :meth:`LayoutPool.seed` ``(e, s)``, env ``e``'s k-th episode from
:meth:`LayoutPool.take` is the k-th episode of ``UavGridEnv`` after ``reset(seed=s)``
and k - 1 unseeded ``reset()`` calls: the same generator (gymnasium's
``seeding.np_random(s)``), the same draws in the same order, the same obstacles, start
and goal; ``seed(e, None)`` starts an unpredictable stream, as ``reset()`` without a
seed does on a fresh env. A seed drops what was drawn ahead. :meth:`LayoutPool.generator`
is the generator as the single env would hold it after the episodes taken so far (the
state recorded with each episode), not the one running ahead. Nothing else is kept
between seeds, so a run that resets from its saved seeds (the learners' exact resume)
gets the same episodes.

How far ahead: an env just seeded draws only its seeded episode (an evaluation that
seeds every trial builds nothing it does not use); once any env asks for an unseeded
episode, every env past its seeded one streams, ``depth`` episodes ahead (default: up
to 4, fewer where the edge tables of N x depth layouts would pass 32 MiB). A round is
as wide as the envs short of an episode, not as deep as ``depth``, so a small depth
costs little; it bounds the burst of a refill and what a reseed throws away.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium.utils import seeding

from sim.core.lattice import Lattice
from sim.core.lattice_batch import GROUPS, LatticeBatch
from sim.core.lattice_graph import component_labels_many, steps_many
from sim.core.layouts import Endpoints, Layout, LayoutError, draw_obstacles
from sim.core.scene import Box, Obstacle
from sim.uav.config import UavGridConfig
from sim.uav.planning import FORWARD_MOVES
from sim.uav.task import blocked_table, keeps_layout

#: Edge-table bytes the queues may hold before ``depth`` is cut (the default depth).
QUEUE_BYTES = 32 * 2**20
MAX_DEPTH = 4
#: Lattices with more points than this share a model two layouts at a time (measured:
#: T1 3.1 ms a layout at 2 groups, 3.4 at 4, 3.6 at 1; D4 T2 0.075 ms at 30, 0.125 at 10).
FINE_LATTICE, FINE_GROUPS = 4096, 2


@dataclass
class Episode:
    """One reset's draws, and what the env reads off them.

    Attributes:
        start, goal: the endpoints (m), lattice points on x = 0 and x = lambda.
        obstacles: a new layout's obstacles, or None when the previous ones are kept.
        plus: a new layout's forward edge table, bool ``(nx, ny, nz, 3)``
            (:func:`sim.uav.planning.forward_edges`), or None when kept.
        rng_state: the generator's ``bit_generator.state`` after this episode's draws.
        blocked: a new layout's refused-move flags, bool ``(nx, ny, nz, 6)``
            (:func:`sim.uav.task.blocked_table` > 0), when the task observes them.
        optimal: the fewest moves from start to goal (``UavGridTask.optimal_steps``),
            searched for every episode of a fill in one compiled call.
        cells: start and goal lattice indices, int64 ``(6,)``, rounded as
            ``UavGridTask.reset`` rounds them (``round(c / delta)``, half to even).
        cylinders, boxes: a new layout's obstacles as the batched step kernel reads them
            (:mod:`sim.uav.batch`): ``(n, 3)`` centre x, y and radius; ``(n, 2, 3)``
            centre and half extents.
    """

    start: tuple[float, float, float]
    goal: tuple[float, float, float]
    obstacles: tuple[Obstacle, ...] | None
    plus: np.ndarray | None
    rng_state: dict[str, Any]
    blocked: np.ndarray | None = None
    optimal: int = -1
    cells: np.ndarray | None = None
    cylinders: np.ndarray | None = None
    boxes: np.ndarray | None = None


class _Stream:
    """One env's generator and where its drawing stands (ahead of what was taken)."""

    def __init__(self, seed: int | None) -> None:
        self.rng = seeding.np_random(seed)[0]
        self.queue: deque[Episode] = deque()
        self.uses = 0  # episodes the last drawn layout serves so far (0: none drawn)
        self.endpoints: tuple[Endpoints, int] | None = None  # its start/goal table, row
        self.table: np.ndarray | None = None  # its forward edge table
        self.need_layout = True  # the next draw is a new layout (a seed asks for one)
        self.tries = 0  # failed layouts of the current new-layout draw
        self.taken = 0  # episodes taken since the seed
        self.streaming = False  # draws ahead: from its first unseeded episode on
        self.taken_state: dict[str, Any] | None = None


class LayoutPool:
    """N seeded episode streams of one UavGrid configuration (the module docstring is the spec).

    Args:
        config: the task configuration (layout kind, lattice, ``layout_episodes``).
        lattice: its waypoint lattice.
        num_envs: N.
        depth: episodes an env streams ahead (None: the default above).
    """

    def __init__(
        self, config: UavGridConfig, lattice: Lattice, num_envs: int, depth: int | None = None
    ) -> None:
        self.config = config
        self.layout_config = config.layout_config()
        counts = {Layout.EMPTY: (0, 0), Layout.D3: (1, 0), Layout.D4: (0, config.n_cylinders)}
        if config.layout not in counts:
            raise ValueError(f"layout: {config.layout.value!r} has no batched builder")
        # a coarse lattice (D4 T2: 343 points) asks MuJoCo ~50 questions a layout, so Python
        # per layout dominates and many layouts per call pay; a fine one (T1: 29,791) asks
        # thousands, and every call checks its probes against every group's geoms
        groups = GROUPS if lattice.size <= FINE_LATTICE else FINE_GROUPS
        self.batch = LatticeBatch(
            lattice, config.robot_radius, *counts[config.layout], groups=groups
        )
        if depth is None:
            depth = QUEUE_BYTES // max(1, num_envs * lattice.size * 3)
        self.depth = int(min(MAX_DEPTH, max(1, depth)))
        self._streams: list[_Stream | None] = [None] * num_envs
        #: new layouts built so far, and the bulk rounds that built them
        self.layouts_built = 0
        self.rounds = 0

    def seed(self, e: int, seed: int | None) -> None:
        """Start env ``e``'s stream afresh from ``seed`` (None: from fresh entropy)."""
        self._streams[e] = _Stream(seed)

    def seeded(self, e: int) -> bool:
        """Has env ``e`` a stream (was it ever seeded)?"""
        return self._streams[e] is not None

    def generator(self, e: int) -> np.random.Generator | None:
        """Env ``e``'s generator as the single env holds it after the episodes taken so far."""
        stream = self._streams[e]
        if stream is None or stream.taken_state is None:
            return None
        rng = np.random.Generator(type(stream.rng.bit_generator)())
        rng.bit_generator.state = stream.taken_state
        return rng

    def take(self, envs: Sequence[int]) -> list[Episode]:
        """The next episode of each of ``envs`` (seeded streams), in order."""
        streams = [self._streams[e] for e in envs]
        if any(s is None for s in streams):
            raise RuntimeError("LayoutPool.take: seed every env first")
        if any(s.taken > 0 and not s.queue for s in streams):
            # an unseeded episode is asked for: from now on every env that has had its
            # seeded one streams (they autoreset alike), so that the rounds stay wide
            for s in self._streams:
                if s is not None and s.taken > 0:
                    s.streaming = True
        if any(not s.queue for s in streams):
            # every env that streams tops up too
            wanting = {id(s): s for s in streams}
            for s in self._streams:
                if s is not None and s.streaming:
                    wanting[id(s)] = s
            self._fill(list(wanting.values()))
        out = []
        for stream in streams:
            episode = stream.queue.popleft()
            stream.taken_state = episode.rng_state
            stream.taken += 1
            out.append(episode)
        return out

    def _target(self, stream: _Stream) -> int:
        return self.depth if stream.streaming else 1

    def _fill(self, streams: list[_Stream]) -> None:
        """Top ``streams`` up to their targets, drawing in each env's own order."""
        cfg, lcfg = self.config, self.layout_config
        fresh: list[tuple[Episode, np.ndarray]] = []  # every new episode, with its table
        while streams:
            build = []
            for s in streams:
                while len(s.queue) < self._target(s):
                    if not s.need_layout:
                        if keeps_layout(s.uses, cfg.layout_episodes, new_layout=False):
                            table, row = s.endpoints
                            ends = table.draw(row, s.rng)
                            if ends is not None:
                                s.uses += 1
                                episode = Episode(*ends, None, None, s.rng.bit_generator.state)
                                s.queue.append(episode)
                                fresh.append((episode, s.table))
                                continue
                        s.need_layout = True
                    build.append(s)
                    break
            if not build:
                break
            layouts = [tuple(draw_obstacles(cfg.layout, lcfg, s.rng)) for s in build]
            occupancy, plus = self.batch.tables(layouts, FORWARD_MOVES)
            self.rounds += 1
            self.layouts_built += len(build)
            # sim.core.layouts.components, on the batch's tables
            endpoints = Endpoints(component_labels_many(plus, occupancy), lcfg)
            # the kernel's obstacle rows of every layout (a kind's layouts have one count)
            boxes = np.array(
                [[(o.center, o.half_extents) for o in obs if isinstance(o, Box)] for obs in layouts]
            ).reshape(len(build), -1, 2, 3)
            cylinders = np.array(
                [
                    [(*o.center[:2], o.radius) for o in obs if not isinstance(o, Box)]
                    for obs in layouts
                ]
            ).reshape(len(build), -1, 3)
            blocked = blocked_table(plus) > 0 if cfg.observe_blocked else [None] * len(build)
            for row, (s, obstacles, table, refused) in enumerate(
                zip(build, layouts, plus, blocked, strict=True)
            ):
                ends = endpoints.draw(row, s.rng)
                if ends is None:
                    s.tries += 1
                    if s.tries >= lcfg.max_tries:
                        raise LayoutError(
                            f"no solvable {cfg.layout.value} layout in {lcfg.max_tries} tries"
                        )
                    continue
                s.tries, s.uses, s.table, s.need_layout = 0, 1, table, False
                s.endpoints = (endpoints, row)
                episode = Episode(*ends, obstacles, table, s.rng.bit_generator.state, refused)
                episode.boxes, episode.cylinders = boxes[row], cylinders[row]
                s.queue.append(episode)
                fresh.append((episode, table))
            streams = [s for s in streams if len(s.queue) < self._target(s)]
        if fresh:
            # every new episode's optimal length in one compiled call (the single env
            # searches at the episode's end; the same search, the same number)
            ends = np.array([(*episode.start, *episode.goal) for episode, _ in fresh])
            cells = np.rint(ends / cfg.delta).astype(np.int64)  # as the env's reset rounds them
            tables = np.stack([table for _, table in fresh])
            optimal = steps_many(tables, np.arange(len(fresh)), cells)
            for (episode, _), moves, row in zip(fresh, optimal.tolist(), cells, strict=True):
                episode.optimal, episode.cells = moves, row

"""Occupancy and edge tables of many layouts at once: one MuJoCo model, many layouts in it.

:class:`sim.core.world_lattice.LatticeTables` answers for the one layout a
:class:`~sim.core.world.World` holds. A vector env that draws a new layout per episode
spends most of its reset there, and mostly in Python around MuJoCo (~0.4 ms a D4 T2
layout, of which ``mj_collision`` is ~40 us). :class:`LatticeBatch` asks MuJoCo the
same questions for many layouts per ``mj_collision`` call, and decides which questions
to ask, and poses the probes for them, in compiled loops
(:mod:`sim.core.lattice_batch_kernels`): ~30 us a D4 T2 layout, two thirds of it MuJoCo.

How many layouts share one model without seeing each other: collision bitmasks. The
model has :data:`GROUPS` copies of the obstacle slots; the slots of group ``g`` have
conaffinity ``1 << g``, and a probe asking for a layout in group ``g`` gets contype
``1 << g`` (its other geom 0). MuJoCo drops a geom pair whose bits do not meet before
the narrowphase, so every contact it reports is between a probe and an obstacle of
the probe's own layout, at the layout's true coordinates: the narrowphase sees the
same two geoms, poses and sizes as the World's batch probe model (:mod:`sim.core.probes`:
a sphere of the robot radius for a point, the capsule from ``a`` to ``b`` for a
segment, the same pose arithmetic) and gives the same contact. So MuJoCo stays the
geometry truth; nothing here decides a collision by formula.

Which queries are sent is :class:`LatticeTables`'s rule: a point only inside a
robot-inflated obstacle AABB (read from this model's MuJoCo bounds), a move only
when it stays inside the lattice, both ends are free and its segment's box meets an
inflated AABB; everything else is free by construction. ``tests/test_lattice_batch.py``
checks :meth:`LatticeBatch.tables` against ``World.occupancy`` / ``World.edges_free``,
entry for entry, over many layouts of every kind.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from sim.core import lattice_batch_kernels as kernels
from sim.core.lattice import Lattice
from sim.core.mjutil import raise_on_warnings
from sim.core.obstacles import (
    PARK,
    Slots,
    add_obstacle_slots,
    disable_midphase,
    park,
    place_obstacles,
    set_geoms,
)
from sim.core.probes import CONTACT_TOLERANCE, add_probe_bodies, quat_z_to
from sim.core.scene import Box, Obstacle
from sim.core.world_lattice import move_span

#: Layouts placed in the model at once: collision bits 0..29 (contype is a signed int).
GROUPS = 30
#: Every group's bit: what the probes are compiled with (body_contype is their OR).
GROUP_BITS = (1 << GROUPS) - 1


class LatticeBatch:
    """A query-only MuJoCo model holding :data:`GROUPS` layouts and ``probes`` probes.

    Args:
        lattice: the waypoint lattice every layout is tabled on.
        robot_radius: the robot sphere's radius (m).
        n_boxes, n_cylinders: obstacle slots per layout (a layout may use fewer).
        probes: probe bodies, i.e. queries per ``mj_collision``.
        groups: layouts the model holds at once (<= :data:`GROUPS`). Each call's probes
            are checked against every group's obstacle geoms, so a lattice with many
            queries per layout (delta 0.1) is faster with few groups, a coarse one (delta
            0.5, where Python per layout dominates) with many.
    """

    def __init__(
        self,
        lattice: Lattice,
        robot_radius: float,
        n_boxes: int,
        n_cylinders: int,
        probes: int = 128,
        groups: int = GROUPS,
    ) -> None:
        if not 1 <= groups <= GROUPS:
            raise ValueError(f"groups: expected 1..{GROUPS}, got {groups}")
        self.groups = groups
        self.lattice = lattice
        self.radius = float(robot_radius)
        self.n_boxes, self.n_cylinders, self.count = n_boxes, n_cylinders, probes
        self.n_total = n_boxes + n_cylinders
        self._placed = groups  # groups that may hold obstacles (all, until parked)
        spec = mujoco.MjSpec()
        spec.modelname = "mjpath_lattice_batch"
        spec.option.gravity = [0.0, 0.0, 0.0]
        spec.memory = 64 * probes * 1024  # arena: room for every probe touching its obstacles
        add_obstacle_slots(spec, n_boxes * groups, n_cylinders * groups)
        for kind, per in (("box", n_boxes), ("cylinder", n_cylinders)):
            for i in range(per * groups):
                spec.geom(f"{kind}_{i}").conaffinity = 1 << (i // per)
        # compiled with every group bit: body_contype is their OR
        add_probe_bodies(spec, probes, self.radius, GROUP_BITS)
        self.model = model = spec.compile()
        disable_midphase(model)
        self.data = mujoco.MjData(model)
        all_slots = Slots.of(model, n_boxes * groups, n_cylinders * groups)
        self.slots = [
            Slots(
                all_slots.boxes[g * n_boxes : (g + 1) * n_boxes],
                all_slots.cylinders[g * n_cylinders : (g + 1) * n_cylinders],
            )
            for g in range(groups)
        ]
        sphere = np.array([model.geom(f"probe_sphere_{k}").id for k in range(probes)])
        capsule = np.array([model.geom(f"probe_capsule_{k}").id for k in range(probes)])
        if not (np.all(np.diff(sphere) == 2) and np.array_equal(capsule, sphere + 1)):
            raise RuntimeError("LatticeBatch: probe geoms are not laid out as compiled")
        # basic slices of the model arrays write faster than index arrays
        self._sphere, self._capsule = sphere, capsule
        self._geoms = {False: sphere[0], True: capsule[0]}
        self._probe_of_geom = np.full(model.ngeom, -1, dtype=np.int64)
        self._probe_of_geom[self._sphere] = np.arange(probes)
        self._probe_of_geom[self._capsule] = np.arange(probes)
        model.geom_size[self._sphere, 0] = self.radius
        model.geom_rbound[self._sphere] = self.radius
        model.geom_aabb[self._sphere, 3:] = self.radius
        model.geom_size[self._capsule, 0] = self.radius
        self._qpos = self.data.qpos.reshape(probes, 7)
        self._park = np.zeros((probes, 7))
        self._park[:, :3] = PARK + 3.0 * np.arange(probes)[:, None]
        self._park[:, 3] = 1.0
        self._qpos[:] = self._park
        model.geom_contype[self._sphere] = 0
        model.geom_contype[self._capsule] = 0
        # a parked probe's body gets contype 0 too: MuJoCo's broadphase then skips the body
        # (its geoms' contype 0 alone still leaves it in the sweep, ~18 us a call at 128)
        bodies = model.geom_bodyid[sphere]
        if not np.array_equal(bodies, np.arange(bodies[0], bodies[0] + probes)):
            raise RuntimeError("LatticeBatch: probe bodies are not laid out as compiled")
        self._first_body = int(bodies[0])
        model.body_contype[bodies] = 0
        self._positions = lattice.positions()
        pos = self._positions  # per-axis coordinates, the same floats as the positions
        self._axes = (pos[:, 0, 0, 0].copy(), pos[0, :, 0, 1].copy(), pos[0, 0, :, 2].copy())
        self._segment_cache: dict[bytes, tuple[np.ndarray, ...]] = {}
        # a model of one obstacle kind: every group's slots of it, group by group
        self._one_kind = np.concatenate(
            [np.concatenate([s.boxes, s.cylinders]) for s in self.slots]
        ).astype(np.int64)
        # the model arrays every query writes, looked up once (each attribute access of
        # the bindings makes a new NumPy view)
        self._probe_arrays = (
            model.geom_size, model.geom_rbound, model.geom_aabb, model.geom_contype,
            model.body_contype,
        )  # fmt: skip
        #: ``mj_collision`` calls made so far (benchmarks and tests read it)
        self.calls = 0

    # -- MuJoCo ---------------------------------------------------------------------
    def _place(self, layouts: Sequence[Sequence[Obstacle]]) -> tuple[np.ndarray, np.ndarray]:
        """Put ``layouts`` (<= ``groups``) into groups 0.. and return their inflated AABBs
        ``(B, K, 3)`` low and high (m), read from MuJoCo; unused slots get an empty box."""
        model, data = self.model, self.data
        n_used = len(layouts)
        full = all(
            sum(1 for o in obs if isinstance(o, Box)) == self.n_boxes and len(obs) == self.n_total
            for obs in layouts
        )
        if full:  # every layout fills its slots: one call places them all, group by group
            everything = [o for obs in layouts for o in obs]
            if self.n_boxes == 0 or self.n_cylinders == 0:  # one kind: its slots in order
                ids = self._one_kind[: len(everything)]
            else:
                union = Slots(
                    np.concatenate([s.boxes for s in self.slots[:n_used]]),
                    np.concatenate([s.cylinders for s in self.slots[:n_used]]),
                )
                ids = union.ids(everything)
            set_geoms(model, ids, everything)  # every slot of the groups is used
            ids = ids.reshape(n_used, -1)
        else:
            for g, obstacles in enumerate(layouts):
                place_obstacles(model, self.slots[g], obstacles)
            ids = None
        if ids is not None:
            model.geom_conaffinity[ids] = np.left_shift(1, np.arange(n_used))[:, None]
        else:
            for g in range(n_used):
                model.geom_conaffinity[self.slots[g].ids(layouts[g])] = 1 << g
        if n_used < self._placed:  # the groups left over from a wider call: parked at once
            spare = self.slots[n_used : self._placed]
            park(model, np.concatenate([np.concatenate([s.boxes, s.cylinders]) for s in spare]))
        self._placed = n_used
        mujoco.mj_kinematics(model, data)
        k = max(self.n_total, 1)
        low = np.full((n_used, k, 3), np.inf)
        high = np.full((n_used, k, 3), -np.inf)
        rows = [(slice(None), ids)] if ids is not None else [
            (g, self.slots[g].ids(layouts[g])) for g in range(n_used)
        ]  # fmt: skip
        for row, used in rows:
            if used.size == 0:
                continue
            # World._obstacle_aabbs' arithmetic on this model's bounds
            rot = data.geom_xmat[used].reshape(*used.shape, 3, 3)
            center = data.geom_xpos[used] + np.einsum(
                "...ij,...j->...i", rot, model.geom_aabb[used, :3]
            )
            half = np.einsum("...ij,...j->...i", np.abs(rot), model.geom_aabb[used, 3:])
            low[row, : used.shape[-1]] = center - half - self.radius
            high[row, : used.shape[-1]] = center + half + self.radius
        return low, high

    def _collide(
        self, mid: np.ndarray, group: np.ndarray, half: np.ndarray | None = None,
        quat: np.ndarray | None = None,
    ) -> np.ndarray:  # fmt: skip
        """Collision of each query -> bool ``(Q,)``: the robot sphere at ``mid`` (m, ``(Q,
        3)``; ``half`` None) or the capsule of half-length ``half`` there, turned by
        ``quat`` (the segment's pose, :meth:`_segments`), against layout group ``group``."""
        model, data, count, radius = self.model, self.data, self.count, self.radius
        size, rbound, aabb, contype, body_contype = self._probe_arrays
        out = np.empty(len(mid), dtype=bool)
        capsule = half is not None
        first = int(self._geoms[capsule])
        bits = np.left_shift(1, group)
        if not capsule:
            half, quat = np.zeros(0), np.zeros((0, 4))
        hit = np.zeros(count, dtype=bool)
        qpos, park, body = self._qpos, self._park, self._first_body
        for start in range(0, len(mid), count):
            n = min(count, len(mid) - start)
            kernels.arm_probes(
                qpos, size, rbound, aabb, contype, body_contype, first, body, mid, quat, half,
                bits, radius, GROUP_BITS, start, n, capsule,
            )  # fmt: skip
            mujoco.mj_kinematics(model, data)
            mujoco.mj_collision(model, data)
            self.calls += 1
            hit[:] = False
            ncon = data.ncon
            if ncon:
                contact = data.contact
                kernels.contact_hits(
                    contact.dist[:ncon], contact.geom[:ncon], self._probe_of_geom,
                    CONTACT_TOLERANCE, hit,
                )  # fmt: skip
            out[start : start + n] = hit[:n]
            kernels.park_probes(qpos, park, contype, body_contype, first, body, n)
        return out

    # -- tables ---------------------------------------------------------------------
    def _segments(self, moves: np.ndarray) -> tuple[np.ndarray, ...]:
        """Per move, the spans of every lattice index (the kernels' ``lo``/``hi``, move 0
        the points) and every move's capsule pose from each point: half-length ``(K,
        size)``, centre ``(K, size, 3)``, quaternion ``(K, size, 4)`` (``ProbeModel.segments``'
        arithmetic, row-wise: the same floats as computing them per query). Cached per
        ``moves``."""
        key = moves.tobytes()
        if key not in self._segment_cache:
            shape = self.lattice.shape
            longest = max(shape)
            lo = np.zeros((len(moves) + 1, 3, longest))
            hi = np.zeros((len(moves) + 1, 3, longest))
            for m, move in enumerate([np.zeros(3, np.int64), *moves]):
                for a, coords in enumerate(self._axes):
                    lo[m, a, : len(coords)], hi[m, a, : len(coords)] = move_span(
                        coords, int(move[a])
                    )
            pos = self._positions
            flat = pos.reshape(-1, 3)
            half = np.zeros((len(moves), flat.shape[0]))
            mid = np.zeros((len(moves), flat.shape[0], 3))
            quat = np.zeros((len(moves), flat.shape[0], 4))
            index = np.arange(flat.shape[0]).reshape(shape)
            for m, move in enumerate(moves):
                src = tuple(
                    slice(max(0, -d), n - max(0, d)) for d, n in zip(move, shape, strict=True)
                )
                dst = tuple(
                    slice(max(0, d), n - max(0, -d)) for d, n in zip(move, shape, strict=True)
                )
                rows = index[src].ravel()
                a, b = flat[rows], pos[dst].reshape(-1, 3)
                half[m, rows] = np.linalg.norm(b - a, axis=1) / 2
                mid[m, rows] = (a + b) / 2
                if len(rows):
                    quat[m, rows] = quat_z_to(b - a)
            self._segment_cache[key] = (lo, hi, half, mid, quat)
        return self._segment_cache[key]

    def tables(
        self, layouts: Sequence[Sequence[Obstacle]], moves: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Occupancy and legal moves of each layout on :attr:`lattice`.

        Returns ``(occupancy bool (B, *shape), legal bool (B, *shape, len(moves)))``: for
        layout ``b``, ``World(scene with layouts[b]).occupancy()`` and ``.edges_free(moves)``.
        """
        shape, size = self.lattice.shape, self.lattice.size
        moves = np.ascontiguousarray(moves, dtype=np.int64).reshape(-1, 3)
        lo, hi, half, mid, quat = self._segments(moves)
        n_layouts = len(layouts)
        occupancy = np.zeros((n_layouts, size), dtype=bool)
        legal = np.zeros((n_layouts, size, len(moves)), dtype=bool)
        flat_pos = self._positions.reshape(-1, 3)
        step = self.groups
        for first in range(0, n_layouts, step):
            group = layouts[first : first + step]
            g_occ, g_legal = occupancy[first : first + step], legal[first : first + step]
            low, high = self._place(group)
            which, where = kernels.point_queries(low, high, lo, hi, *shape)
            if len(which):
                g_occ[which, where] = self._collide(flat_pos[where], which)
            which, src, move = kernels.edge_queries(
                g_occ, low, high, lo, hi, moves, *shape, g_legal
            )
            if len(which):
                hit = self._collide(mid[move, src], which, half[move, src], quat[move, src])
                g_legal[which[hit], src[hit], move[hit]] = False
        raise_on_warnings(self.data, "LatticeBatch")  # e.g. a full contact arena
        return occupancy.reshape(n_layouts, *shape), legal.reshape(n_layouts, *shape, len(moves))

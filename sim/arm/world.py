"""The 3-DOF arm among box obstacles: kinematics, collision, clearance and IK.

:class:`ArmWorld` compiles ``models/arm3/scene.xml`` once, adds the boxes as static
world geoms (the ``box_<i>`` slots of :mod:`sim.core.obstacles`) and answers every geometry question with MuJoCo on
that model, using a private :class:`mujoco.MjData` (no dynamics are stepped here):

- :meth:`ArmWorld.ee_position` -- forward kinematics of the ``ee`` site,
- :meth:`ArmWorld.collides_arm` -- ``mj_collision`` contacts of the arm,
- :meth:`ArmWorld.clearance_arm` -- ``mj_geomDistance`` over the same geom pairs,
- :meth:`ArmWorld.solve_ik` -- position-only inverse kinematics.

Which geoms the arm can hit is decided by the model's contype/conaffinity bits and
explicit ``<pair>`` elements (see the comment in ``models/arm3/arm3.xml``): the
obstacles, the floor (moving links only) and the forearm against the base column.

IK is a damped-least-squares loop on ``mj_jacSite`` (Nakamura & Hanafusa 1986,
Wampler 1986) with the joint limits enforced by projection after every step,
restarted from random configurations when a run ends in a collision or short of
the target. It is used instead of ``dm_control.utils.inverse_kinematics`` because
it works on the same private MjData as the collision check, honours the joint
limits, and does not pull in dm_control's rendering stack (which probes for a GL
display on import).

Moving obstacles between episodes (:meth:`ArmWorld.set_boxes`) edits the compiled
model in place through :func:`sim.core.obstacles.place_obstacles`, as the UAV's World
does; the midphase is off because the world body's compiled bounding-volume tree
would go stale. Unused slots are parked far away, inert and transparent.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from sim.core.obstacles import Slots, add_obstacle_slots, disable_midphase, place_obstacles
from sim.core.paths import model_path
from sim.core.scene import Box

ARM_JOINTS: tuple[str, str, str] = ("base_yaw", "shoulder", "elbow")
"""Joint names of the arm, in the order of every ``q`` array here."""

EE_SITE = "ee"


@dataclass(frozen=True)
class ArmConfig:
    """Settings of :class:`ArmWorld`.

    Attributes:
        model: model file relative to ``models/``.
        obstacle_slots: obstacle geoms compiled at least, so that
            :meth:`ArmWorld.set_boxes` can take up to ``max(obstacle_slots, len(boxes))``
            boxes without recompiling.
        clearance_max: distance (m) beyond which :meth:`ArmWorld.clearance_arm`
            stops looking; it returns at most this value.
        ik_max_iters: damped-least-squares iterations per IK start.
        ik_damping: damping lambda (m) of the least-squares step.
        ik_max_step: largest joint step (rad, 2-norm) per iteration.
        ik_restarts: random starts tried after the first one.
        goal_attempts: configurations drawn by :meth:`ArmWorld.sample_reachable_goal`
            before it gives up.
    """

    model: str = "arm3/scene.xml"
    obstacle_slots: int = 8
    clearance_max: float = 10.0
    ik_max_iters: int = 200
    ik_damping: float = 1e-2
    ik_max_step: float = 0.5
    ik_restarts: int = 30
    goal_attempts: int = 10_000

    def __post_init__(self) -> None:
        for name in ("obstacle_slots", "ik_restarts"):
            if getattr(self, name) < 0:
                raise ValueError(f"ArmConfig.{name}: must be >= 0, got {getattr(self, name)}")
        for name in ("ik_max_iters", "goal_attempts"):
            if getattr(self, name) < 1:
                raise ValueError(f"ArmConfig.{name}: must be >= 1, got {getattr(self, name)}")
        for name in ("clearance_max", "ik_damping", "ik_max_step"):
            if not getattr(self, name) > 0:
                raise ValueError(f"ArmConfig.{name}: must be > 0, got {getattr(self, name)}")


class ArmWorld:
    """The arm of ``models/arm3`` with box obstacles, compiled once.

    Args:
        boxes: obstacles, axis-aligned, in the world frame (the arm base is at the
            origin, the floor is z = 0).
        config: see :class:`ArmConfig`.

    Every ``q`` is a ``(3,)`` array of joint angles (rad) in :data:`ARM_JOINTS` order.
    """

    def __init__(self, boxes: Sequence[Box] = (), config: ArmConfig | None = None) -> None:
        self.config = config if config is not None else ArmConfig()
        boxes = tuple(boxes)
        spec = mujoco.MjSpec.from_file(str(model_path(self.config.model)))
        slots = max(len(boxes), self.config.obstacle_slots)
        add_obstacle_slots(spec, slots, 0)
        self._model = spec.compile()
        disable_midphase(self._model)
        self._data = mujoco.MjData(self._model)
        m = self._model
        self._qadr = np.array([m.joint(n).qposadr[0] for n in ARM_JOINTS])
        self._dofadr = np.array([m.joint(n).dofadr[0] for n in ARM_JOINTS])
        self._limits = np.array([m.joint(n).range for n in ARM_JOINTS], dtype=float)
        self._site = m.site(EE_SITE).id
        self._slots = Slots.of(m, slots, 0)
        arm_bodies = {m.body(n).id for n in ("base_link", "upper_arm", "forearm")}
        self._arm_geoms = np.array(
            [
                g
                for g in range(m.ngeom)
                if m.geom_bodyid[g] in arm_bodies and (m.geom_contype[g] or m.geom_conaffinity[g])
            ]
        )
        self._is_arm_geom = np.zeros(m.ngeom, dtype=bool)
        self._is_arm_geom[self._arm_geoms] = True
        home = m.key("home").qpos[self._qadr]
        self._home = np.array(home, dtype=float)
        self._boxes: tuple[Box, ...] = ()
        self.set_boxes(boxes)

    # ------------------------------------------------------------------ properties
    @property
    def model(self) -> mujoco.MjModel:
        """The compiled model (obstacle geoms included). Do not recompile it."""
        return self._model

    @property
    def boxes(self) -> tuple[Box, ...]:
        """The obstacles now in the model, in slot order."""
        return self._boxes

    @property
    def capacity(self) -> int:
        """How many boxes :meth:`set_boxes` accepts without a new ArmWorld."""
        return len(self._slots.boxes)

    @property
    def joint_limits(self) -> np.ndarray:
        """``(3, 2)`` array of ``[low, high]`` joint limits (rad), :data:`ARM_JOINTS` order."""
        return self._limits.copy()

    @property
    def home(self) -> np.ndarray:
        """``(3,)`` joint angles (rad) of the ``home`` keyframe."""
        return self._home.copy()

    # ------------------------------------------------------------------ obstacles
    def set_boxes(self, boxes: Sequence[Box]) -> None:
        """Replace the obstacles without recompiling.

        Gives the same answers as ``ArmWorld(boxes)``. Raises ValueError when there
        are more boxes than :attr:`capacity`.
        """
        boxes = tuple(boxes)
        if len(boxes) > self.capacity:
            raise ValueError(
                f"set_boxes: {len(boxes)} boxes but this ArmWorld has {self.capacity} obstacle "
                f"slots; build it with ArmConfig(obstacle_slots={len(boxes)}) or more"
            )
        for i, box in enumerate(boxes):
            if not np.all(np.asarray(box.half_extents, dtype=float) > 0):
                raise ValueError(f"set_boxes: boxes[{i}] has a non-positive edge {box}")
        place_obstacles(self._model, self._slots, boxes)
        self._boxes = boxes
        self._pairs = self._collision_pairs()

    # ------------------------------------------------------------------ queries
    def _set_q(self, q: np.ndarray) -> None:
        q = np.asarray(q, dtype=float)
        if q.shape != (3,):
            raise ValueError(f"q: expected shape (3,), got {q.shape}")
        self._data.qpos[self._qadr] = q
        mujoco.mj_kinematics(self._model, self._data)

    def ee_position(self, q: np.ndarray) -> np.ndarray:
        """``(3,)`` world position (m) of the ``ee`` site at joint angles ``q`` (rad)."""
        self._set_q(q)
        return self._data.site_xpos[self._site].copy()

    def within_limits(self, q: np.ndarray) -> bool:
        """True when every joint angle of ``q`` (rad) is inside its range."""
        q = np.asarray(q, dtype=float)
        return bool(np.all(q >= self._limits[:, 0]) and np.all(q <= self._limits[:, 1]))

    def collides_arm(self, q: np.ndarray) -> bool:
        """True when a geom of the arm is in contact at ``q`` (rad).

        Contacts come from ``mj_collision``; the arm's bits only admit obstacles,
        the floor (moving links) and the forearm/base-column pair.
        """
        self._set_q(q)
        mujoco.mj_collision(self._model, self._data)
        n = self._data.ncon
        if n == 0:
            return False
        contact = self._data.contact
        return bool(
            np.any(self._is_arm_geom[contact.geom1[:n]] | self._is_arm_geom[contact.geom2[:n]])
        )

    def is_valid(self, q: np.ndarray) -> bool:
        """Inside the joint limits and free of collision: a validity callable for planners."""
        return self.within_limits(q) and not self.collides_arm(q)

    def _collision_pairs(self) -> list[tuple[int, int]]:
        m = self._model
        pairs = set()
        for a in self._arm_geoms:
            for b in range(m.ngeom):
                if self._is_arm_geom[b] or m.geom_bodyid[b] == m.geom_bodyid[a]:
                    continue
                if (m.geom_contype[a] & m.geom_conaffinity[b]) or (
                    m.geom_contype[b] & m.geom_conaffinity[a]
                ):
                    pairs.add((int(a), b))
        for a, b in zip(m.pair_geom1, m.pair_geom2, strict=True):
            if self._is_arm_geom[a] or self._is_arm_geom[b]:
                pairs.add((int(a), int(b)))
        return sorted(pairs)

    def clearance_arm(self, q: np.ndarray) -> float:
        """Smallest signed distance (m) from the arm to anything it can collide with.

        Negative means penetration. The same geom pairs as :meth:`collides_arm`
        (obstacles, floor, forearm/base column), capped at ``config.clearance_max``.
        """
        self._set_q(q)
        best = self.config.clearance_max
        for a, b in self._pairs:
            dist = mujoco.mj_geomDistance(self._model, self._data, a, b, best, None)
            best = min(best, dist)
        return float(best)

    @property
    def arm_geoms(self) -> np.ndarray:
        """Geom ids of the arm's collision geoms."""
        return self._arm_geoms.copy()

    @property
    def box_geoms(self) -> np.ndarray:
        """Geom ids holding :attr:`boxes`, in order."""
        return self._slots.boxes[: len(self._boxes)].copy()

    def clearance_boxes(
        self, q: np.ndarray, distmax: float, pairs: list[tuple[int, int]] | None = None
    ) -> float:
        """Smallest signed distance (m) from the arm to the boxes at ``q`` (rad), capped at ``distmax``.

        ``pairs``: (arm geom, box geom) ids to look at (:meth:`box_pairs` when None). ``mj_geomDistance``, negative in penetration.
        """
        self._set_q(q)
        if pairs is None:
            pairs = self.box_pairs()
        m, d, best = self._model, self._data, float(distmax)
        for a, b in pairs:
            dist = mujoco.mj_geomDistance(m, d, a, b, best, None)
            if dist < best:
                best = dist
        return best

    def box_pairs(self) -> list[tuple[int, int]]:
        """(arm geom, box geom) id pairs, as plain ints (a tight loop iterates them)."""
        return [(int(a), int(b)) for a in self._arm_geoms for b in self.box_geoms]

    # ------------------------------------------------------------------ sampling and IK
    def sample_configuration(self, rng: np.random.Generator) -> np.ndarray:
        """``(3,)`` collision-free joint angles (rad), uniform within the limits.

        Raises RuntimeError after ``config.goal_attempts`` colliding draws.
        """
        low, high = self._limits[:, 0], self._limits[:, 1]
        for _ in range(self.config.goal_attempts):
            q = rng.uniform(low, high)
            if not self.collides_arm(q):
                return q
        raise RuntimeError(
            f"no collision-free arm configuration in {self.config.goal_attempts} draws; "
            "the obstacles fill the arm's workspace"
        )

    def sample_reachable_goal(self, rng: np.random.Generator) -> np.ndarray:
        """``(3,)`` ee position (m) of a random collision-free configuration."""
        return self.ee_position(self.sample_configuration(rng))

    def _dls(self, target: np.ndarray, q: np.ndarray, tol: float) -> tuple[np.ndarray, float]:
        """One damped-least-squares run from ``q``; returns (q, |ee - target|)."""
        m, d, cfg = self._model, self._data, self.config
        low, high = self._limits[:, 0], self._limits[:, 1]
        jac = np.zeros((3, m.nv))
        lam2 = cfg.ik_damping**2
        q = np.clip(np.asarray(q, dtype=float), low, high)
        err = np.inf
        for _ in range(cfg.ik_max_iters):
            self._set_q(q)
            residual = target - d.site_xpos[self._site]
            err = float(np.linalg.norm(residual))
            if err <= tol:
                break
            mujoco.mj_comPos(m, d)
            mujoco.mj_jacSite(m, d, jac, None, self._site)
            j = jac[:, self._dofadr]
            step = j.T @ np.linalg.solve(j @ j.T + lam2 * np.eye(3), residual)
            norm = float(np.linalg.norm(step))
            if norm > cfg.ik_max_step:
                step *= cfg.ik_max_step / norm
            q = np.clip(q + step, low, high)
        else:
            self._set_q(q)
            err = float(np.linalg.norm(target - d.site_xpos[self._site]))
        return q, err

    def solve_ik(
        self,
        target_xyz: np.ndarray,
        q0: np.ndarray | None = None,
        *,
        tol: float = 1e-3,
        rng: np.random.Generator | None = None,
    ) -> tuple[np.ndarray, bool]:
        """Joint angles that put the ``ee`` site at ``target_xyz``.

        Args:
            target_xyz: ``(3,)`` world position (m).
            q0: ``(3,)`` first start (rad); the ``home`` keyframe when None.
            tol: accepted distance (m) between the ee site and the target.
            rng: draws the restarts; ``np.random.default_rng(0)`` when None, so the
                answer is reproducible either way.

        Returns:
            ``(q, success)``: ``q`` is ``(3,)`` within the limits. On success it is
            collision-free and within ``tol``; otherwise it is the closest
            collision-free configuration found (or the clipped start when none was).
        """
        target = np.asarray(target_xyz, dtype=float)
        if target.shape != (3,) or not np.all(np.isfinite(target)):
            raise ValueError(f"target_xyz: expected 3 finite numbers, got {target_xyz!r}")
        if not tol > 0:
            raise ValueError(f"tol: must be > 0, got {tol}")
        rng = rng if rng is not None else np.random.default_rng(0)
        low, high = self._limits[:, 0], self._limits[:, 1]
        start = self._home if q0 is None else np.asarray(q0, dtype=float)
        best_q, best_err = np.clip(start, low, high), np.inf
        for attempt in range(self.config.ik_restarts + 1):
            seed_q = start if attempt == 0 else rng.uniform(low, high)
            q, err = self._dls(target, seed_q, tol)
            if self.collides_arm(q):
                continue
            if err <= tol:
                return q, True
            if err < best_err:
                best_q, best_err = q, err
        return best_q, False

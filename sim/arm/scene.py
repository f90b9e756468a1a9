"""Arm scenes: the 3-DOF arm among boxes, a start configuration and an end-effector target.

An arm scene is the scene JSON with ``"robot": "arm3"`` (a file without ``robot`` is a
UAV scene, :mod:`sim.core.scene`, so every version-1 file still reads)::

    {
      "version": 1,
      "robot": "arm3",
      "obstacles": [{"type": "box", "center": [x, y, z], "size": [sx, sy, sz]}],  # m
      "target": [x, y, z],          # end-effector goal (m), world frame, base at the origin
      "start_q": [yaw, sh, el],     # start joint angles (rad), the joint lattice's origin
      "sigma": 0.05,                # reached: end-effector within sigma of the target (m)
      "delta": 0.1,                 # joint lattice step (rad); 0.1 by default, coarser than
                                    # ArmReach's 0.05: the box-aware lattice costs ~8x more there
      "name": "optional label"
    }

:func:`arm_scene_from_dict` checks what needs no geometry (types, signs, boxes only);
:func:`check_arm_scene` asks MuJoCo (:class:`sim.arm.world.ArmWorld`) the rest: every
``start_q`` joint inside its limit, the start free of contact, the target reachable
by a collision-free IK solution. Every problem is one :class:`~sim.core.scene.SceneError`
whose message starts with the field: ``start_q[1]: 2.0 rad is outside the shoulder
limit [-1.5708, 1.5708]``.

:func:`random_arm_scene` draws the ``arm-boxes`` layout: boxes as ArmReachObstacles
draws them, the start at the ``home`` keyframe, the target the end-effector of a
random collision-free configuration, accepted only when the box-aware joint lattice
(:mod:`sim.arm.lattice`) connects the start to the target.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from sim.arm.world import ARM_JOINTS, ArmConfig, ArmWorld
from sim.core.scene import (
    SCHEMA_VERSION,
    Box,
    Scene,
    SceneError,
    obstacle_from_dict,
    read_number,
    read_scene_json,
    read_vec3,
    scene_from_dict,
    short_repr,
)
from sim.io.atomic import write_json_atomic

ROBOT = "arm3"
_KEYS = ("version", "robot", "name", "obstacles", "target", "start_q", "sigma", "delta")
MAX_ARM_BOXES = 64  #: box slots an arm scene may ask for (each is a geom in the model)
IK_TOL = 1e-3  #: m, the IK solution that proves a target reachable


@dataclass(frozen=True)
class ArmScene:
    """An arm planning problem (angles rad, lengths m).

    Attributes:
        boxes: axis-aligned box obstacles.
        target: ``(3,)`` end-effector goal.
        start_q: ``(3,)`` start joint angles, :data:`sim.arm.world.ARM_JOINTS` order.
        sigma: reach tolerance on the end-effector distance.
        delta: joint lattice step.
        name: free-form label.
    """

    boxes: tuple[Box, ...]
    target: tuple[float, float, float]
    start_q: tuple[float, float, float]
    sigma: float = 0.05
    delta: float = 0.1
    name: str = ""

    def __post_init__(self) -> None:
        for field in ("sigma", "delta"):
            if not read_number(getattr(self, field), field) > 0:
                raise SceneError(f"{field}: must be > 0, got {getattr(self, field)}")
        if len(self.boxes) > MAX_ARM_BOXES:
            raise SceneError(f"obstacles: {len(self.boxes)} boxes, at most {MAX_ARM_BOXES}")
        for i, box in enumerate(self.boxes):
            if not isinstance(box, Box):
                raise SceneError(f"obstacles[{i}].type: an arm scene holds boxes only")
            if min(box.size) <= 0:
                raise SceneError(
                    f"obstacles[{i}].size: every edge must be > 0, got {list(box.size)}"
                )

    robot = ROBOT

    def to_dict(self) -> dict[str, Any]:
        return {
            "version": SCHEMA_VERSION,
            "robot": ROBOT,
            "name": self.name,
            "obstacles": [b.to_dict() for b in self.boxes],
            "target": list(self.target),
            "start_q": list(self.start_q),
            "sigma": self.sigma,
            "delta": self.delta,
        }

    def digest(self) -> str:
        """SHA-256 of the canonical JSON: names this exact scene in path files."""
        text = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()

    def world(self, config: ArmConfig | None = None) -> ArmWorld:
        """A fresh :class:`ArmWorld` holding these boxes."""
        cfg = config if config is not None else ArmConfig(obstacle_slots=len(self.boxes))
        return ArmWorld(self.boxes, cfg)


def arm_scene_from_dict(raw: Any) -> ArmScene:
    """Build an :class:`ArmScene` from parsed JSON; raises :class:`SceneError` naming the field."""
    if not isinstance(raw, dict):
        raise SceneError(f"scene: expected a JSON object, got {type(raw).__name__}")
    if raw.get("robot") != ROBOT:
        raise SceneError(
            f"robot: expected {ROBOT!r} for an arm scene, got {short_repr(raw.get('robot'))}"
        )
    unknown = sorted(set(raw) - set(_KEYS))
    if unknown:
        raise SceneError(
            f"scene: unknown field(s) {short_repr(unknown)} (known: {', '.join(_KEYS)})"
        )
    for key in ("target", "start_q"):
        if key not in raw:
            raise SceneError(f"{key}: missing")
    version = raw.get("version", SCHEMA_VERSION)
    if version != SCHEMA_VERSION:
        raise SceneError(f"version: unsupported scene version {short_repr(version)} (expected 1)")
    obstacles = raw.get("obstacles", [])
    if not isinstance(obstacles, list):
        raise SceneError(f"obstacles: expected a list, got {short_repr(obstacles)}")
    if len(obstacles) > MAX_ARM_BOXES:
        raise SceneError(f"obstacles: {len(obstacles)} boxes, at most {MAX_ARM_BOXES}")
    boxes = []
    for i, o in enumerate(obstacles):
        if isinstance(o, dict) and o.get("type") not in (None, "box"):
            raise SceneError(
                f"obstacles[{i}].type: an arm scene holds boxes only, got {short_repr(o.get('type'))}"
            )
        boxes.append(obstacle_from_dict(o, f"obstacles[{i}]"))
    name = raw.get("name", "")
    if not isinstance(name, str):
        raise SceneError(f"name: expected a string, got {short_repr(name)}")
    return ArmScene(
        boxes=tuple(boxes),
        target=read_vec3(raw["target"], "target"),
        start_q=read_vec3(raw["start_q"], "start_q"),
        sigma=read_number(raw.get("sigma", 0.05), "sigma"),
        delta=read_number(raw.get("delta", 0.1), "delta"),
        name=name,
    )


def load_any_scene(path: str | os.PathLike[str]) -> Scene | ArmScene:
    """Read a scene file of either robot (``robot`` absent or ``uav``: :class:`Scene`)."""
    raw = read_scene_json(path)
    if isinstance(raw, dict) and raw.get("robot", "uav") == ROBOT:
        return arm_scene_from_dict(raw)
    return scene_from_dict(raw)


def load_arm_scene(path: str | os.PathLike[str]) -> ArmScene:
    """Read an arm scene file; a UAV scene is refused with a ``robot:`` message."""
    raw = read_scene_json(path)
    if isinstance(raw, dict) and raw.get("robot", "uav") != ROBOT:
        raise SceneError(
            f"{path}: robot: {short_repr(raw.get('robot', 'uav'))} is not an arm scene"
        )
    return arm_scene_from_dict(raw)


def save_arm_scene(scene: ArmScene, path: str | os.PathLike[str]) -> None:
    """Write an arm scene as JSON, atomically."""
    write_json_atomic(path, scene.to_dict(), sort_keys=False)


def check_joints(arm: ArmWorld, q: Any, where: str) -> np.ndarray:
    """``q`` as ``(3,)`` rad inside the joint limits, or a :class:`SceneError` naming the joint."""
    q = np.asarray(q, dtype=float)
    limits = arm.joint_limits
    for i, name in enumerate(ARM_JOINTS):
        lo, hi = limits[i]
        if not lo - 1e-9 <= q[i] <= hi + 1e-9:
            raise SceneError(
                f"{where}[{i}]: {q[i]:.6g} rad is outside the {name} limit [{lo:.4f}, {hi:.4f}]"
            )
    return q


def check_arm_scene(scene: ArmScene, arm: ArmWorld | None = None) -> ArmWorld:
    """The geometry checks of an arm scene; returns the :class:`ArmWorld` holding its boxes.

    Raises :class:`SceneError`: a start joint outside its limit, the start in contact,
    or a target no collision-free IK solution reaches (``target: ... out of reach``).
    """
    if arm is None:
        arm = scene.world()
    else:
        arm.set_boxes(scene.boxes)
    q = check_joints(arm, scene.start_q, "start_q")
    if arm.collides_arm(q):
        raise SceneError(
            f"start_q: the arm is in contact at {list(scene.start_q)} (a box or the floor)"
        )
    target = np.asarray(scene.target, dtype=float)
    shoulder = arm.model.body("upper_arm").pos
    reach = float(np.linalg.norm(arm.ee_position(np.zeros(3)) - shoulder))
    far = float(np.linalg.norm(target - shoulder))
    if far > reach + scene.sigma:
        raise SceneError(
            f"target: {list(scene.target)} is out of reach ({far:.3f} m from the shoulder, "
            f"reach {reach:.3f} m)"
        )
    _, ok = arm.solve_ik(target, q, tol=IK_TOL)
    if not ok:
        raise SceneError(
            f"target: {list(scene.target)} is out of reach (no collision-free IK solution "
            f"within {IK_TOL} m)"
        )
    return arm


# -- the arm-boxes layout ------------------------------------------------------------
def random_arm_scene(
    rng: np.random.Generator,
    n_boxes: int = 3,
    *,
    delta: float = 0.1,
    sigma: float = 0.05,
    max_tries: int = 200,
) -> ArmScene:
    """A solvable random ``arm-boxes`` scene (see the module doc); all randomness from ``rng``.

    Raises :class:`SceneError` when ``max_tries`` draws gave no solvable scene.
    """
    from sim.arm.lattice import ArmLattice  # the lattice imports this module's ArmScene users
    from sim.arm.reach_config import BOX_EDGE, BOX_RADIUS, BOX_TOP

    if n_boxes < 0 or n_boxes > MAX_ARM_BOXES:
        raise SceneError(f"boxes: expected 0..{MAX_ARM_BOXES}, got {n_boxes}")
    arm = ArmWorld((), ArmConfig(obstacle_slots=n_boxes))
    home = arm.home
    for _ in range(max_tries):
        boxes: list[Box] = []
        for _ in range(100 * max(1, n_boxes)):
            if len(boxes) == n_boxes:
                break
            edge = rng.uniform(*BOX_EDGE, size=3)
            radius, angle = rng.uniform(*BOX_RADIUS), rng.uniform(-math.pi, math.pi)
            z = rng.uniform(edge[2] / 2, BOX_TOP)
            box = Box((radius * math.cos(angle), radius * math.sin(angle), z), tuple(edge))
            arm.set_boxes((*boxes, box))
            if not arm.collides_arm(home):
                boxes.append(box)
        if len(boxes) < n_boxes:
            continue
        arm.set_boxes(boxes)
        goal_q = arm.sample_configuration(rng)
        target = arm.ee_position(goal_q)
        lattice = ArmLattice(arm, delta, origin=home)
        if lattice.steps_to_goal(home, target, sigma) < 0:
            continue
        return ArmScene(
            boxes=tuple(
                Box(tuple(float(v) for v in b.center), tuple(float(v) for v in b.size))
                for b in boxes
            ),
            target=tuple(float(v) for v in target),
            start_q=tuple(float(v) for v in home),
            sigma=sigma,
            delta=delta,
        )
    raise SceneError(f"boxes: no solvable arm-boxes scene in {max_tries} draws")


def describe_arm(scene: ArmScene, arm: ArmWorld) -> list[str]:
    """Human-readable lines for ``mjpath scene info``."""
    ee = arm.ee_position(np.asarray(scene.start_q))
    lines = [
        f"robot: {ROBOT} (3-DOF arm), {len(scene.boxes)} boxes",
        f"start_q: {[round(v, 4) for v in scene.start_q]} rad (end-effector {np.round(ee, 4).tolist()} m)",
        f"target: {[round(v, 4) for v in scene.target]} m, sigma {scene.sigma} m, "
        f"distance {float(np.linalg.norm(ee - np.asarray(scene.target))):.3f} m",
        f"joint lattice step: {scene.delta} rad",
        f"start clearance: {arm.clearance_arm(np.asarray(scene.start_q)):.3f} m",
    ]
    for i, b in enumerate(scene.boxes):
        lines.append(
            f"obstacles[{i}]: box centre {[round(float(v), 4) for v in b.center]} m, "
            f"size {[round(float(v), 4) for v in b.size]} m"
        )
    return lines

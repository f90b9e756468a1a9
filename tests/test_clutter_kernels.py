"""sim.clutter.kernels: the compiled control interval equals the reference ways, bit for bit.

The point mass's compiled interval (``fly_held``: ``mj_step`` from numba) against one
``mujoco.rollout`` call (``PointMass.fly_rollout``); the quadrotor's (``fly_quadrotor``:
the SE(3) law and ``mj_step`` in one numba loop) against the same loop in Python
(``Quadrotor.fly_python``). Both fly into a tree in gusts, so the contact reading, the
minimum contact distance and the collision flag are compared as well as the state, up to
the interval of the first contact, where the episode ends. (Beyond it the two may part by
1e-17 m/s: MuJoCo 4.2's full-physics state, which a rollout starts from, leaves out the
solver's warm start, which a data stepped on keeps.) A sibling shows that the comparison
sees a setpoint one nanometre off at one interval. A state MuJoCo resets mid-interval
(it does so on a non-finite velocity, instead of carrying a NaN) is one error on every way.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest

from sim.clutter.batch import ClutterBatch
from sim.clutter.config import ClutterConfig
from sim.clutter.task import ClutterTask
from sim.core.mjnative import MJ_STEP
from sim.core.mjutil import MujocoWarning
from sim.core.scene import Cylinder, Scene

REFERENCE = {"point": "fly_rollout", "quadrotor": "fly_python"}


def _tree_task(vehicle: str) -> ClutterTask:
    task = ClutterTask(ClutterConfig(vehicle=vehicle, density=0.1, wind=2.0))
    tree = Cylinder((1.5, 3.0, 1.0), 0.2, 2.0)
    scene = Scene((6.0, 6.0, 2.0), 0.25, (0.25, 3.0, 1.0), (5.5, 3.0, 1.0), (tree,))
    task.reset_to(scene, np.random.default_rng(0))
    return task


def _first_difference(vehicle: str, nudge_at: int | None = None) -> str | None:
    """Fly both ways into the tree; the first interval where they differ (None if none)."""
    fast, slow = _tree_task(vehicle), _tree_task(vehicle)
    reference = getattr(slow.vehicle, REFERENCE[vehicle])
    for k in range(40):
        a = fast.vehicle.fly(fast.move_setpoint(4), fast.wrench(), fast.cfg.substeps)
        setpoint = slow.move_setpoint(4)
        if k == nudge_at:
            setpoint = setpoint + 1e-9
        b = reference(setpoint, slow.wrench(), slow.cfg.substeps)
        for task, hit in ((fast, a), (slow, b)):
            task.observation_after(hit)
        fv, sv = fast.vehicle, slow.vehicle
        same = (
            a == b
            and np.array_equal(fv.data.qpos, sv.data.qpos)
            and np.array_equal(fv.data.qvel, sv.data.qvel)
            and fv.min_contact_dist == sv.min_contact_dist
        )
        if not same:
            return f"interval {k}"
        if a:
            return None
    raise AssertionError("the flight should end in the tree (the contact is part of the check)")


@pytest.mark.parametrize("vehicle", ["point", "quadrotor"])
def test_the_compiled_interval_equals_the_reference_bit_for_bit(vehicle):
    assert _first_difference(vehicle) is None


@pytest.mark.parametrize("vehicle", ["point", "quadrotor"])
def test_the_comparison_sees_a_setpoint_one_nanometre_off(vehicle):
    assert _first_difference(vehicle, nudge_at=3) == "interval 3"


@pytest.mark.skipif(sys.platform != "linux", reason="the library's file name is Linux's here")
def test_mujocos_library_is_found_so_the_compiled_way_is_the_one_tested():
    assert MJ_STEP is not None


@pytest.mark.parametrize(
    ("vehicle", "way"),
    [("point", "fly"), ("point", "fly_rollout"), ("quadrotor", "fly"), ("quadrotor", "fly_python")],
)
def test_a_state_mujoco_resets_mid_interval_is_one_error_naming_vehicle_and_warning(vehicle, way):
    task = _tree_task(vehicle)
    task.vehicle.data.qvel[0] = np.nan  # mj_step warns and resets the data: no NaN shows
    fly = getattr(task.vehicle, way)
    with pytest.raises(MujocoWarning, match=rf"clutter {vehicle}.*mjWARN_BADQVEL"):
        fly(task.setpoint, task.wrench(), task.cfg.substeps)


def test_the_batch_on_threads_names_a_world_mujoco_reset():
    batch = ClutterBatch(ClutterConfig(), 2, threads=2)
    batch.reset(seed=0)
    batch.tasks[1].vehicle.data.qvel[0] = np.nan
    with pytest.raises(MujocoWarning, match=r"clutter point mass.*mjWARN_BADQVEL"):
        batch.step(np.zeros(2, dtype=int))

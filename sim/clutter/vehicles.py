"""The two vehicles of the clutter task, each flying one control interval toward a setpoint.

* :class:`PointMass` -- ``models/clutter/point_scene.xml``: the 0.5 kg sphere of
  ``models/uav`` with the PD of :class:`sim.uav.control.UavControlConfig` built into
  MuJoCo as three position actuators ``px, py, pz``:
  ``f = g (kp (ctrl - q) - kd qdot) + m0 g e_z``, clipped to ``+-max_force`` per axis,
  where ``ctrl`` is the setpoint, ``m0`` the nominal mass (the feed-forward does not
  know a mass error) and ``g`` the thrust factor (1 without thrust error). This is
  the law of :class:`sim.uav.control.UavController` holding a target at rest,
  without its speed clip (a setpoint is never more than a few cells away). One
  interval is one compiled call (:func:`sim.clutter.kernels.fly_held`), or one
  :func:`mujoco.rollout.rollout` call where MuJoCo's library is not found (the same
  numbers): either way the substeps run in C.
* :class:`Quadrotor` -- ``models/clutter/quadrotor_scene.xml``: the Crazyflie-class
  quadrotor, its rotors set by :class:`sim.quadrotor.se3.Se3Controller` (numba kernel)
  tracking the setpoint at rest (``v_ref = a_ref = 0``, yaw 0), at every 2 ms
  substep, nominal mass and thrust in the controller. One interval is one compiled
  call (:func:`sim.clutter.kernels.fly_quadrotor`: the law and ``mj_step`` in one numba
  loop), or the same loop in Python where MuJoCo's library is not found.

Both: contact is MuJoCo's ``hit`` contact sensor on the vehicle body, read at every
substep; a reading with ``dist < -CONTACT_TOLERANCE`` is a real contact. Wind enters
through :mod:`sim.sensing.wind` (drag coefficient :attr:`drag`, N s/m).
"""

from __future__ import annotations

import mujoco
import numpy as np
from mujoco import rollout

from sim.clutter.kernels import fly_held, fly_quadrotor
from sim.core.mjnative import MJ_STEP
from sim.core.mjutil import raise_on_warnings
from sim.core.obstacles import Slots, add_obstacle_slots, disable_midphase, place_obstacles
from sim.core.paths import model_path
from sim.core.probes import CONTACT_TOLERANCE
from sim.core.scene import Scene
from sim.quadrotor.model import ROTORS, QuadrotorParams
from sim.quadrotor.se3 import Se3Controller
from sim.sensing.wind import POINT_DRAG, QUADROTOR_DRAG, set_drag
from sim.uav.control import UavControlConfig

STATE_SPEC = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)
CONTROL_SPEC = int(mujoco.mjtState.mjSTATE_CTRL | mujoco.mjtState.mjSTATE_XFRC_APPLIED)


class Vehicle:
    """What the task needs of a vehicle; subclasses build the model.

    Attributes:
        model, data: the physics model (vehicle + obstacle slots) and its data.
        body: the vehicle's body id. radius: its collision sphere radius (m).
        drag: linear drag coefficient (N s/m) used when the wind is on.
    """

    body_name: str
    collision_geom: str
    scene_file: str
    drag: float
    context: str  #: the vehicle's name in error messages

    def __init__(self, capacity: tuple[int, int]) -> None:
        spec = mujoco.MjSpec.from_file(str(model_path(self.scene_file)))
        add_obstacle_slots(spec, *capacity)
        self.customize(spec)
        self.model = spec.compile()
        disable_midphase(self.model)
        self.data = mujoco.MjData(self.model)
        self.slots = Slots.of(self.model, *capacity)
        self.body = int(self.model.body(self.body_name).id)
        self.radius = float(self.model.geom_size[self.model.geom(self.collision_geom).id, 0])
        self.nominal_mass = float(self.model.body_mass[self.body])
        self._hit = self.model.sensor("hit")
        self._hit_adr = int(self._hit.adr[0])
        joint = self.model.body_jntadr[self.body]
        self.dofs = np.arange(3) + int(self.model.jnt_dofadr[joint])
        self._pos_adr = int(self.model.jnt_qposadr[joint])
        self.qpos_adr = self._pos_adr  #: qpos address of the vehicle's x
        self.dof_adr = int(self.dofs[0])  #: qvel address of its x velocity
        self.min_contact_dist = np.inf
        self.warnings = self.data.warning.number  #: MuJoCo's counters, a live view
        self._min = np.zeros(1)  # a compiled interval's running min contact distance

    def customize(self, spec: mujoco.MjSpec) -> None:
        """Edit the spec before compiling (actuators)."""

    def place(self, scene: Scene) -> None:
        """Put the scene's obstacles into the slots; static geom poses recomputed."""
        place_obstacles(self.model, self.slots, scene.obstacles)

    def randomize(self, mass_factor: float, thrust_factors: np.ndarray, wind_on: bool) -> None:
        """Set this episode's mass, thrust factors and drag."""
        self.model.body_mass[self.body] = self.nominal_mass * mass_factor
        # MuJoCo keeps derived mass constants (body_subtreemass, ...) that the
        # dynamics read: without mj_setConst a new body_mass changes nothing
        mujoco.mj_setConst(self.model, self.data)
        self.set_thrust(np.asarray(thrust_factors, dtype=np.float64))
        set_drag(self.model, self.dofs, self.drag if wind_on else 0.0)

    def set_thrust(self, factors: np.ndarray) -> None:
        raise NotImplementedError

    def raise_if_warned(self, before: int) -> None:
        """Raise :class:`~sim.core.mjutil.MujocoWarning` if MuJoCo counted a warning since
        the count was ``before`` (:attr:`warning_count`).

        A state that turns non-finite or huge never shows as NaN: ``mj_step`` counts a
        warning and resets the data, so the vehicle would reappear at ``qpos0``. Its
        counters are what is checked.
        """
        if self.warning_count > before:
            raise_on_warnings(self.data, self.context)

    def _after_kernel(self, code: int) -> bool:
        """After a compiled interval (:mod:`sim.clutter.kernels`, its return ``code``): the
        min contact distance it kept, MuJoCo's warnings raised, whether it hit."""
        self.min_contact_dist = float(self._min[0])
        if code < 0:
            raise_on_warnings(self.data, self.context)
        return code == 1

    @property
    def warning_count(self) -> int:
        """MuJoCo's warnings counted on :attr:`data` so far, all kinds."""
        return int(self.warnings.sum())

    @property
    def position(self) -> np.ndarray:
        """Vehicle centre ``(3,)`` (m)."""
        return self.data.qpos[self._pos_adr : self._pos_adr + 3].copy()

    @property
    def velocity(self) -> np.ndarray:
        """World-frame linear velocity ``(3,)`` (m/s)."""
        return self.data.qvel[self.dofs].copy()

    @property
    def yaw(self) -> float:
        """Heading (rad) about z; 0 for the point mass."""
        return 0.0

    def contact_in(self, sensordata: np.ndarray) -> bool:
        """Any real contact in rows of sensordata ``(T, nsensordata)``? Updates the min dist."""
        column = sensordata[:, self._hit_adr]
        if column.max() <= 0:
            return False
        found = column > 0
        dist = sensordata[found, self._hit_adr + 1]
        self.min_contact_dist = min(self.min_contact_dist, float(dist.min()))
        return bool((dist < -CONTACT_TOLERANCE).any())


class PointMass(Vehicle):
    """The point-mass UAV with its PD as MuJoCo actuators (module docstring)."""

    body_name = "uav"
    collision_geom = "uav_collision"
    scene_file = "clutter/point_scene.xml"
    drag = POINT_DRAG
    context = "clutter point mass"

    def __init__(self, capacity: tuple[int, int], gains: UavControlConfig | None = None) -> None:
        self.gains = gains or UavControlConfig()
        super().__init__(capacity)
        self.servos = np.array([self.model.actuator(f"p{a}").id for a in "xyz"])
        # the servos are the last three actuators, in x, y, z order: a slice, not fancy indexing
        first = int(self.servos[0])
        if list(self.servos) != [first, first + 1, first + 2]:
            raise ValueError("clutter point mass: actuators px, py, pz must be consecutive")
        self._servo_slice = slice(first, first + 3)
        self._gain0 = self.model.actuator_gainprm[self.servos, 0].copy()
        self._bias0 = self.model.actuator_biasprm[self.servos, :3].copy()
        self.ctrl = np.zeros(self.model.nu)
        ncontrol = mujoco.mj_stateSize(self.model, CONTROL_SPEC)
        self.control = np.zeros((1, 1, ncontrol))
        self._xfrc = (
            self.model.nu + 6 * self.body
        )  # xfrc_applied row of the body in a control vector
        self.state = np.zeros((1, mujoco.mj_stateSize(self.model, STATE_SPEC)))
        self._states: np.ndarray | None = None  # rollout outputs, allocated per substep count
        self._sensordata: np.ndarray | None = None

    def customize(self, spec: mujoco.MjSpec) -> None:
        g = self.gains
        weight = 0.0
        for geom in spec.body("uav").geoms:
            weight += geom.mass if geom.mass > 0 else 0.0
        weight *= 9.81
        for axis in "xyz":
            act = spec.add_actuator(
                name=f"p{axis}",
                target=axis,
                trntype=mujoco.mjtTrn.mjTRN_JOINT,
                gaintype=mujoco.mjtGain.mjGAIN_FIXED,
                biastype=mujoco.mjtBias.mjBIAS_AFFINE,
                forcelimited=True,
                forcerange=[-g.max_force, g.max_force],
            )
            act.gainprm[0] = g.kp
            act.biasprm[0] = weight if axis == "z" else 0.0
            act.biasprm[1] = -g.kp
            act.biasprm[2] = -g.kd

    def set_thrust(self, factors: np.ndarray) -> None:
        f = float(factors[0])
        self.model.actuator_gainprm[self.servos, 0] = self._gain0 * f
        self.model.actuator_biasprm[self.servos, :3] = self._bias0 * f

    def reset(self, position: np.ndarray) -> None:
        """At rest at ``position`` (m), setpoint there."""
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[self._pos_adr : self._pos_adr + 3] = position
        self.ctrl[self.servos] = position
        self.data.ctrl[:] = self.ctrl
        mujoco.mj_forward(self.model, self.data)
        self.min_contact_dist = np.inf

    def prepare(self, setpoint: np.ndarray, wrench: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The rollout inputs of one interval: initial state ``(1, nstate)``, control ``(1, 1, nc)``."""
        self.prepare_into(setpoint, wrench, self.state[0], self.control[0, 0])
        return self.state, self.control

    def prepare_into(
        self, setpoint: np.ndarray, wrench: np.ndarray, state: np.ndarray, control: np.ndarray
    ) -> None:
        """:meth:`prepare` written into a batch's rows ``state`` ``(nstate,)``, ``control`` ``(nc,)``."""
        ctrl = self.ctrl
        ctrl[self._servo_slice] = setpoint
        control[: self.model.nu] = ctrl
        control[self._xfrc : self._xfrc + 6] = wrench
        mujoco.mj_getState(self.model, self.data, state, STATE_SPEC)

    def settle(self, final_state: np.ndarray) -> None:
        """Make ``data`` the rollout's final state ``(nstate,)``."""
        mujoco.mj_setState(self.model, self.data, final_state, STATE_SPEC)
        self.data.ctrl[:] = self.ctrl

    def finish(self, states: np.ndarray, sensordata: np.ndarray) -> bool:
        """Take the rollout's ``(T, nstate)`` states and ``(T, nsensor)`` readings; collided?"""
        self.settle(states[-1])
        return self.contact_in(sensordata)

    def fly(self, setpoint: np.ndarray, wrench: np.ndarray, substeps: int) -> bool:
        """One control interval toward ``setpoint`` under the body wrench; collided?"""
        if MJ_STEP is None:
            return self.fly_rollout(setpoint, wrench, substeps)
        data = self.data
        self.ctrl[self._servo_slice] = setpoint
        data.ctrl[:] = self.ctrl
        data.xfrc_applied[self.body] = wrench
        self._min[0] = self.min_contact_dist
        code = fly_held(
            MJ_STEP, self.model._address, data._address, substeps, data.sensordata,
            self._hit_adr, CONTACT_TOLERANCE, self._min, self.warnings,
        )  # fmt: skip
        return self._after_kernel(code)

    def fly_rollout(self, setpoint: np.ndarray, wrench: np.ndarray, substeps: int) -> bool:
        """:meth:`fly` as one :func:`mujoco.rollout.rollout` call (the same numbers)."""
        before = self.warning_count
        state, control = self.prepare(setpoint, wrench)
        if self._states is None or self._states.shape[1] != substeps:
            self._states = np.zeros((1, substeps, state.shape[1]))
            self._sensordata = np.zeros((1, substeps, self.model.nsensordata))
        rollout.rollout(
            [self.model],
            [self.data],
            state,
            np.repeat(control, substeps, axis=1),
            control_spec=CONTROL_SPEC,
            nstep=substeps,
            state=self._states,
            sensordata=self._sensordata,
            skip_checks=True,
        )
        hit = self.finish(self._states[0], self._sensordata[0])
        self.raise_if_warned(before)  # the rollout stepped this very data
        return hit


class Quadrotor(Vehicle):
    """The quadrotor flown by the SE(3) controller at every substep (module docstring)."""

    body_name = "quadrotor"
    collision_geom = "quad_collision"
    scene_file = "clutter/quadrotor_scene.xml"
    drag = QUADROTOR_DRAG
    context = "clutter quadrotor"

    def __init__(self, capacity: tuple[int, int]) -> None:
        super().__init__(capacity)
        self.params = QuadrotorParams.of(self.model)
        self.controller = Se3Controller(self.params)
        self.rotors = np.array([self.model.actuator(n).id for n in ROTORS])
        self._gear0 = self.model.actuator_gear[self.rotors].copy()
        self._zero = np.zeros(3)
        self._row = np.zeros((1, self.model.nsensordata))
        self._thrust = np.zeros(4)

    def set_thrust(self, factors: np.ndarray) -> None:
        self.model.actuator_gear[self.rotors] = self._gear0 * factors[:, None]

    @property
    def yaw(self) -> float:
        # Python floats (NumPy scalars cost more), NumPy's atan2 (math's differs in the
        # last bit, which would shift every measured flight)
        w, x, y, z = self.data.qpos[3:7].tolist()
        return float(np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))

    def reset(self, position: np.ndarray) -> None:
        """Hovering at rest at ``position`` (m), level, yaw 0."""
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:3] = position
        self.data.qpos[3:7] = (1.0, 0.0, 0.0, 0.0)
        self.data.ctrl[self.rotors] = self.params.hover_thrust
        mujoco.mj_forward(self.model, self.data)
        self.min_contact_dist = np.inf

    def fly(self, setpoint: np.ndarray, wrench: np.ndarray, substeps: int) -> bool:
        """One control interval toward ``setpoint`` under the body wrench; collided?"""
        if MJ_STEP is None:
            return self.fly_python(setpoint, wrench, substeps)
        model, data = self.model, self.data
        data.xfrc_applied[self.body] = wrench
        prm, inverse = self.controller.packed
        self._min[0] = self.min_contact_dist
        code = fly_quadrotor(
            MJ_STEP, model._address, data._address, substeps,
            np.asarray(setpoint, dtype=np.float64), self._zero, data.qpos, data.qvel,
            data.ctrl, data.sensordata, self.rotors, self._hit_adr, CONTACT_TOLERANCE,
            prm, inverse, self._thrust, self._min, self.warnings,
        )  # fmt: skip
        return self._after_kernel(code)

    def fly_python(self, setpoint: np.ndarray, wrench: np.ndarray, substeps: int) -> bool:
        """:meth:`fly` with the substep loop in Python (no compiled ``mj_step``): the same
        numbers, about twice the time."""
        model, data = self.model, self.data
        data.xfrc_applied[self.body] = wrench
        setpoint = np.asarray(setpoint, dtype=np.float64)
        hit = False
        adr = self._hit_adr
        before = self.warning_count
        for _ in range(substeps):
            thrust, _ = self.controller.step(setpoint, self._zero, self._zero, data.qpos, data.qvel)
            data.ctrl[self.rotors] = thrust
            mujoco.mj_step(model, data)
            if data.sensordata[adr] > 0:
                self._row[0] = data.sensordata
                hit |= self.contact_in(self._row)
        self.raise_if_warned(before)
        return hit


def make_vehicle(kind: str, capacity: tuple[int, int]) -> PointMass | Quadrotor:
    """The vehicle named ``kind`` ("point" | "quadrotor") with obstacle slots ``capacity``."""
    return PointMass(capacity) if kind == "point" else Quadrotor(capacity)

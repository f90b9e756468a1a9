"""``mjpath/Cubli-v0``: the thesis' one-wheel Cubli (experiment B).

The spec is the docstring of :class:`CubliEnv` (``help(env.unwrapped)``).
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import gymnasium as gym
import mujoco
import numpy as np

from sim.core.mjutil import raise_on_warnings
from sim.core.paths import model_path
from sim.cubli.physics import (
    BRAKE,
    CCW,
    CUBE_EDGE,
    CW,
    SPEED_UP,
    VY_MAX,
    WHEEL_MARGIN,
    euler_zyx,
)
from sim.envs._common import RenderHook


class CubliEnv(gym.Env):
    """The thesis' one-wheel Cubli (experiment B, table 3.2, eq. 3.2): ``mjpath/Cubli-v0``.

    A 15 cm cube on the floor with one momentum wheel about its x axis
    (``models/cubli``). Spinning the wheel up and braking it hands the wheel's angular
    momentum to the cube, which tips about an edge onto its next face and so advances
    along y by one edge (0.15 m). The task is to travel as far as possible along +y.

    The controller keeps a wheel-speed set point ``direction * speed`` for the velocity
    servo ``wheel_speed`` (direction -1 = cw, +1 = ccw about the wheel's +x axis; braking
    at a cw speed tips the cube towards +y).

    Action Space
    ------------
    ``Discrete(5)``, table 3.2:

    ==  ===================  ===================================================
    id  name                 effect on the set point (the brake is released
                             by every action but 2)
    ==  ===================  ===================================================
    0   rotate the disk cw   direction = -1
    1   rotate the disk ccw  direction = +1
    2   brake disk           brake on (damper ``brake``), set point 0, speed 0
    3   increase velocity    speed += ``speed_step`` (at most 350 rad/s)
    4   decrease velocity    speed -= ``speed_step`` (at least 0)
    ==  ===================  ===================================================

    Observation Space
    -----------------
    ``Box``, float32, table 3.2:

    =====  ===================  =====  ==================================================
    index  name                 unit   range in the space
    =====  ===================  =====  ==================================================
    0      disk velocity        rad/s  [-400, 400], the wheel relative to the cube
    1      distance in Y        m      [y_min - 0.15, y_goal + 0.15], cube centre y (starts at 0)
    2      linear velocity Y    m/s    [-5, 5]
    3      phi (roll, about x)  rad    [0, 2 pi), wrapped; a tip towards +y is -pi/2
    4      theta (pitch, y)     rad    [-pi/2, pi/2]
    5      psi (yaw, z)         rad    [-pi, pi]
    6      set point            rad/s  [-350, 350], ``direction * speed``; only with
                                       ``observe_set_point=True``
    6|7    tip angle            rad    [-pi/4, pi/4], phi from the nearest face (a tip
                                       towards +y makes it negative); only with
                                       ``observe_tip=True`` (index 7 when both are on)
    =====  ===================  =====  ==================================================

    The thesis' observation (indices 0-5) does not say which way the next ``SPEED_UP``
    turns the wheel nor how far the set point is from the wheel speed: after a ``CCW``
    the same observation asks for another action than after a ``CW``. ``observe_set_point``
    (our option, off by default) appends the servo's set point so that the state is Markov.
    ``observe_tip`` (also ours, off by default) appends phi folded onto one face, so that
    "past the apex" is one threshold instead of four angles of the wrapped phi.
    ``observe_y=False`` (ours; the thesis observes y) drops index 1, so that every later
    index moves down by one: rolling is the same at every y, and a policy that sees y
    meets values near y_goal only at the end of the episodes it already solves (a greedy
    best-b policy that observed y stopped at 1.95 m, one face short).

    Euler angles are z-y-x (yaw psi, pitch theta, roll phi) of the cube's orientation.
    Table 3.2's ranges (y in [0, 2] m, theta in [0, 0.2], psi in [0, 0.1] rad) are the
    episode constraints below, read as magnitudes.

    Rewards
    -------
    Eq. 3.2 with the thesis' final weights (``info`` terms ``reward_dy``,
    ``reward_vy``, ``reward_psi``): ``w_dy * (y_t - y_{t-1}) + w_vy * v_y - w_psi *
    |sin psi|`` with w = (2.0, 1.0, 0.5); y in m, v_y in m/s.

    Wheel shaping (our option, ``w_wheel`` > 0; off by default, ``info`` term
    ``reward_wheel``, 0 when off): potential-based shaping (Ng et al. 1999)
    ``shaping_gamma * Phi(s') - Phi(s)`` with ``Phi = w_wheel * max(0, -omega) / 350 rad/s``,
    the cw wheel speed that a brake turns into a forward tip, and ``Phi = 0`` after a
    terminating step. With ``shaping_gamma`` equal to the learner's discount it leaves the
    optimal policy unchanged; it pays for spinning up cw at once instead of only at the
    tip, which random exploration (a brake in one step of five) never reaches, and it
    pays nothing for the ccw rocking that the thesis saw its agent settle into.

    Starting State
    --------------
    The cube at rest on a face at the origin (keyframe ``rest``), the wheel at
    a speed uniform in [-``reset_noise``, ``reset_noise``] rad/s (1), from
    ``self.np_random``.

    Episode End
    -----------
    Terminated when y >= ``y_goal`` (2 m, ``info["is_success"]``), when
    |theta| > 0.2 rad or |psi| > 0.1 rad (the cube left its rolling plane), or when
    y < ``y_min`` (-0.15 m: it rolled a face backwards); truncated after
    ``max_steps`` control steps (400 = 20 s; the thesis gives no length).

    Margin (the scripted yardstick, :mod:`sim.cubli.scripted`; ``scripts/cubli_margin.py``).
    The closed-loop ``ThresholdController`` (``SPEED_UP`` until the wheel turns >= 280 rad/s
    cw, then one ``BRAKE``) tips one face every 16 control steps (0.8 s, 1.25 faces/s,
    0.19 m/s): the servo's torque cap makes the spin-up to ~270 rad/s take 15 steps, and
    that, not the tip (~7 steps, overlapping the next spin-up), sets the pace. It reaches
    y_goal = 2 m in 226 steps (11.3 s) on each of 100 seeds (224-228 from a wheel start in
    +-50 rad/s), and 24 faces (3.6 m) within the
    400-step limit, so the limit leaves 43 % slack: a policy may average up to 28 steps per
    face. The open-loop cycle (``n`` x ``SPEED_UP``, ``b`` x ``BRAKE``) reaches y_goal from
    the default start on every seed only with n >= 14 spin steps, so at periods of 16 steps
    and more (14 + 2 and 15 + 1: 225 steps; n <= 13 with any b <= 6 fails on some seed),
    and it is not robust: from a wheel speed in +-50 rad/s a 16 + 2 cycle tips in only
    78 % of tries, the threshold controller in 100 %.
    The thesis task therefore stays as it is (y_goal 2 m, 400 steps).

    Arguments
    ---------
    ``speed_step`` (50 rad/s), ``control_dt`` (0.05 s = 50 physics steps),
    ``w_dy``, ``w_vy``, ``w_psi``, ``y_goal``, ``y_min``, ``theta_limit``, ``psi_limit``,
    ``max_steps``, ``reset_noise``, ``w_wheel`` (0), ``shaping_gamma`` (0.97),
    ``observe_set_point`` (False), ``observe_tip`` (False), ``observe_y`` (True),
    ``render_mode`` (None or ``"rgb_array"``).

    Version History
    ---------------
    * v0 (the Cubli yardstick): ``info["position"]`` (the cube centre, m; nothing else changes).
    * v0 (the Cubli yardstick): the options ``w_wheel``/``shaping_gamma``, ``observe_set_point``,
      ``observe_tip`` and ``observe_y`` (all off by default: the thesis task is unchanged).
    * v0 (the env-spec clean-up): the spec moved onto this class; no change in behaviour.
    * v0: initial release.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(
        self,
        *,
        speed_step: float = 50.0,
        control_dt: float = 0.05,
        w_dy: float = 2.0,
        w_vy: float = 1.0,
        w_psi: float = 0.5,
        y_goal: float = 2.0,
        y_min: float = -0.15,
        theta_limit: float = 0.2,
        psi_limit: float = 0.1,
        max_steps: int = 400,
        reset_noise: float = 1.0,
        w_wheel: float = 0.0,
        shaping_gamma: float = 0.97,
        observe_set_point: bool = False,
        observe_tip: bool = False,
        observe_y: bool = True,
        render_mode: str | None = None,
    ) -> None:
        m = self.model = mujoco.MjModel.from_xml_path(str(model_path("cubli/scene.xml")))
        self.data = mujoco.MjData(m)
        if max_steps < 1:
            raise ValueError(f"max_steps: must be >= 1, got {max_steps}")
        if not speed_step > 0:
            raise ValueError(f"speed_step: must be > 0, got {speed_step}")
        self.n_substeps = max(1, round(control_dt / m.opt.timestep))
        self.speed_step, self.max_speed = speed_step, float(m.actuator("wheel_speed").ctrlrange[1])
        self.w_dy, self.w_vy, self.w_psi = w_dy, w_vy, w_psi
        self.y_goal, self.y_min = y_goal, y_min
        self.theta_limit, self.psi_limit = theta_limit, psi_limit
        self.max_steps, self.reset_noise = max_steps, reset_noise
        self.observe_set_point, self.observe_tip = bool(observe_set_point), bool(observe_tip)
        self.observe_y = bool(observe_y)
        if w_wheel < 0 or not 0.0 < shaping_gamma <= 1.0:
            raise ValueError(
                f"w_wheel >= 0 and shaping_gamma in (0, 1], got {w_wheel}, {shaping_gamma}"
            )
        self.w_wheel, self.shaping_gamma = float(w_wheel), float(shaping_gamma)
        self._speed_act = m.actuator("wheel_speed").id
        self._brake_act = m.actuator("brake").id
        self._wheel_dof = m.joint("wheel").dofadr[0]
        free = m.joint("cube_free")
        self._pos = free.qposadr[0]
        self._quat = slice(free.qposadr[0] + 3, free.qposadr[0] + 7)
        self._vel = free.dofadr[0]
        self.action_space = gym.spaces.Discrete(5)
        w_max, margin = self.max_speed + WHEEL_MARGIN, CUBE_EDGE
        low = [-w_max, y_min - margin, -VY_MAX, 0.0, -math.pi / 2, -math.pi]
        high = [w_max, y_goal + margin, VY_MAX, 2 * math.pi, math.pi / 2, math.pi]
        if self.observe_set_point:
            low, high = [*low, -self.max_speed], [*high, self.max_speed]
        if self.observe_tip:
            low, high = [*low, -math.pi / 4], [*high, math.pi / 4]
        if not self.observe_y:
            low, high = [low[0], *low[2:]], [high[0], *high[2:]]
        self.observation_space = gym.spaces.Box(
            np.array(low, np.float32), np.array(high, np.float32), dtype=np.float32
        )
        self.render_mode = render_mode
        self._render = RenderHook(render_mode, camera="side")
        self.direction, self.speed, self._steps = -1, 0.0, 0

    @property
    def wheel_speed(self) -> float:
        """Wheel angular velocity relative to the cube (rad/s)."""
        return float(self.data.qvel[self._wheel_dof])

    def _state(self) -> tuple[float, float, float, float, float, float]:
        qpos, qvel = self.data.qpos, self.data.qvel
        phi, theta, psi = euler_zyx(qpos[self._quat])
        y, vy = float(qpos[self._pos + 1]), float(qvel[self._vel + 1])
        return self.wheel_speed, y, vy, phi % (2 * math.pi), theta, psi

    def _potential(self, wheel: float) -> float:
        """The shaping potential of a wheel speed (rad/s); see the module docstring."""
        return self.w_wheel * max(0.0, -wheel) / self.max_speed

    def _obs(self, state: tuple[float, ...]) -> np.ndarray:
        if self.observe_set_point:
            state = (*state, self.direction * self.speed)
        if self.observe_tip:
            state = (*state, (state[3] + math.pi / 4) % (math.pi / 2) - math.pi / 4)
        obs = np.array(state, dtype=np.float32)
        # phi % 2pi can round up to 2pi in float32; the space is [0, 2pi]
        obs[3] = min(obs[3], np.float32(2 * math.pi))
        if not self.observe_y:
            obs = np.delete(obs, 1)
        return obs

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        mujoco.mj_resetDataKeyframe(self.model, self.data, self.model.key("rest").id)
        self.data.qvel[self._wheel_dof] = self.np_random.uniform(
            -self.reset_noise, self.reset_noise
        )
        mujoco.mj_forward(self.model, self.data)
        self.direction, self.speed, self._steps = -1, 0.0, 0
        state = self._state()
        self._y, self._phi = state[1], self._potential(state[0])
        return self._obs(state), {"y": state[1], "position": self._position()}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        a = int(action)
        if not 0 <= a < 5:
            raise ValueError(f"action: expected 0..4, got {action!r}")
        brake = 0.0
        if a == CW:
            self.direction = -1
        elif a == CCW:
            self.direction = 1
        elif a == BRAKE:
            brake, self.speed = 1.0, 0.0
        elif a == SPEED_UP:
            self.speed = min(self.speed + self.speed_step, self.max_speed)
        else:
            self.speed = max(self.speed - self.speed_step, 0.0)
        self.data.ctrl[self._speed_act] = self.direction * self.speed
        self.data.ctrl[self._brake_act] = brake
        mujoco.mj_step(self.model, self.data, nstep=self.n_substeps)
        raise_on_warnings(self.data, "Cubli step")
        self._steps += 1
        state = self._state()
        _, y, vy, _, theta, psi = state
        dy, self._y = y - self._y, y
        success = y >= self.y_goal
        failed = abs(theta) > self.theta_limit or abs(psi) > self.psi_limit or y < self.y_min
        terminated = success or failed
        potential = 0.0 if terminated else self._potential(state[0])
        terms = {
            "reward_dy": self.w_dy * dy,
            "reward_vy": self.w_vy * vy,
            "reward_psi": -self.w_psi * abs(math.sin(psi)),
            "reward_wheel": self.shaping_gamma * potential - self._phi,
        }
        self._phi = potential
        reward = sum(terms.values())
        truncated = not terminated and self._steps >= self.max_steps
        info = {"y": y, "is_success": success, "set_point": self.direction * self.speed,
                "position": self._position(), **terms}  # fmt: skip
        return self._obs(state), reward, terminated, truncated, info

    def _position(self) -> list[float]:
        """The cube centre (x, y, z), m: ``info["position"]``, the evaluation harness's waypoints."""
        return self.data.qpos[self._pos : self._pos + 3].tolist()

    def render(self) -> np.ndarray | None:
        return self._render.frame(self.model, self.data)

    def close(self) -> None:
        self._render.close()
        super().close()

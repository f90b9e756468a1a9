"""``mjpath/CartPole-v0``: the thesis' inverted pendulum (experiment A).

The spec is the docstring of :class:`CartPoleEnv` (``help(env.unwrapped)``).
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import gymnasium as gym
import mujoco
import numpy as np

from sim.core.mjutil import raise_on_warnings
from sim.core.paths import model_path
from sim.envs._common import RenderHook

#: Bounds of the velocity entries (m/s, rad/s). Within an episode the servo holds
#: |v| near ``cart_speed`` (<= 1 m/s) and |theta| < 24 deg keeps |omega| below
#: ~8 rad/s (random and constant policies stay under 1.0 m/s and 2.7 rad/s).
V_MAX, OMEGA_MAX = 5.0, 20.0


class CartPoleEnv(gym.Env):
    """The thesis' inverted pendulum (experiment A, table 3.1, eq. 3.1): ``mjpath/CartPole-v0``.

    A cart on a rail along x carries a pole on a free hinge (``models/cartpole``: cart
    1 kg, pole 0.1 kg and 1 m). The cart is driven by a velocity servo; the two
    actions command a constant cart velocity to the left or to the right.

    Action Space
    ------------
    ``Discrete(2)``:

    ==  ===============  ==========================================
    id  name             effect
    ==  ===============  ==========================================
    0   left movement    servo ``drive`` commands -``cart_speed`` m/s
    1   right movement   servo ``drive`` commands +``cart_speed`` m/s
    ==  ===============  ==========================================

    Observation Space
    -----------------
    ``Box``, float32:

    =====  =====================  ====  ================================================
    index  name                   unit  range in the space
    =====  =====================  ====  ================================================
    0      cart position x        m     [-5.2, 5.2] (the rail's hard stops are at +-5)
    1      cart velocity v        m/s   [-5, 5] (table 3.1: unbounded; see V_MAX)
    2      pole angle theta       rad   [-pi/2, pi/2] (0 = upright, > 0 tilts to +x)
    3      pole angular rate      rad/s [-20, 20] (table 3.1: unbounded)
    =====  =====================  ====  ================================================

    Table 3.1 lists x in [-4.8, 4.8] and theta in [-24, 24] deg: those are the ranges
    that end the episode, and the last observation of an episode lies just outside
    them, so the space is wider.

    Rewards
    -------
    Eq. 3.1 (``info["reward_alive"]``): 1 after a control step that ends with
    |theta| < ``theta_limit`` (24 deg) and |x| < ``x_limit`` (4.8 m), else 0.

    Starting State
    --------------
    Cart and pole at rest near upright, every entry of (x, theta, v, omega)
    uniform in [-``reset_noise``, ``reset_noise``] (0.05), from ``self.np_random``.

    Episode End
    -----------
    Terminated when |theta| >= 24 deg or |x| >= 4.8 m; truncated after
    ``max_steps`` control steps. The thesis gives no episode length; its "average
    reward 195" points at gym's CartPole-v0 cap of 200, the default here (500 is
    gym's CartPole-v1).

    Arguments
    ---------
    ``cart_speed`` (1 m/s, the servo's range), ``control_dt`` (0.02 s, 10
    physics steps of 2 ms), ``theta_limit`` (rad), ``x_limit`` (m), ``max_steps``,
    ``reset_noise``, ``render_mode`` (None or ``"rgb_array"``).

    Version History
    ---------------
    * v0 (the env-spec clean-up): the spec moved onto this class; no change in behaviour.
    * v0: initial release.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(
        self,
        *,
        cart_speed: float = 1.0,
        control_dt: float = 0.02,
        theta_limit: float = math.radians(24.0),
        x_limit: float = 4.8,
        max_steps: int = 200,
        reset_noise: float = 0.05,
        render_mode: str | None = None,
    ) -> None:
        self.model = mujoco.MjModel.from_xml_path(str(model_path("cartpole/scene.xml")))
        self.data = mujoco.MjData(self.model)
        low, high = self.model.actuator("drive").ctrlrange
        if not 0 < cart_speed <= min(-low, high):
            raise ValueError(f"cart_speed: must be in (0, {high}] m/s, got {cart_speed}")
        if max_steps < 1:
            raise ValueError(f"max_steps: must be >= 1, got {max_steps}")
        self.n_substeps = max(1, round(control_dt / self.model.opt.timestep))
        self.cart_speed, self.theta_limit, self.x_limit = cart_speed, theta_limit, x_limit
        self.max_steps, self.reset_noise = max_steps, reset_noise
        self._x = self.model.joint("slider").qposadr[0]
        self._theta = self.model.joint("hinge").qposadr[0]
        self._v = self.model.joint("slider").dofadr[0]
        self._omega = self.model.joint("hinge").dofadr[0]
        self._drive = self.model.actuator("drive").id
        self.action_space = gym.spaces.Discrete(2)
        high = np.array([5.2, V_MAX, math.pi / 2, OMEGA_MAX], dtype=np.float32)
        self.observation_space = gym.spaces.Box(-high, high, dtype=np.float32)
        self.render_mode = render_mode
        self._render = RenderHook(render_mode, camera="side")
        self._steps = 0

    def _obs(self) -> np.ndarray:
        qpos, qvel = self.data.qpos, self.data.qvel
        return np.array(
            [qpos[self._x], qvel[self._v], qpos[self._theta], qvel[self._omega]], dtype=np.float32
        )

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        mujoco.mj_resetDataKeyframe(self.model, self.data, self.model.key("upright").id)
        noise = self.np_random.uniform(-self.reset_noise, self.reset_noise, size=4)
        self.data.qpos[[self._x, self._theta]] = noise[:2]
        self.data.qvel[[self._v, self._omega]] = noise[2:]
        mujoco.mj_forward(self.model, self.data)
        self._steps = 0
        return self._obs(), {}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        a = int(action)
        if a not in (0, 1):
            raise ValueError(f"action: expected 0 or 1, got {action!r}")
        self.data.ctrl[self._drive] = self.cart_speed if a == 1 else -self.cart_speed
        mujoco.mj_step(self.model, self.data, nstep=self.n_substeps)
        raise_on_warnings(self.data, "CartPole step")
        self._steps += 1
        x, theta = float(self.data.qpos[self._x]), float(self.data.qpos[self._theta])
        alive = abs(theta) < self.theta_limit and abs(x) < self.x_limit
        reward = 1.0 if alive else 0.0
        truncated = alive and self._steps >= self.max_steps
        return self._obs(), reward, not alive, truncated, {"reward_alive": reward}

    def render(self) -> np.ndarray | None:
        return self._render.frame(self.model, self.data)

    def close(self) -> None:
        self._render.close()
        super().close()

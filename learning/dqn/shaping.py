"""Training-side aids for the lattice tasks: geodesic progress (UAV and arm), exploring starts.

The env's ``reward_mode="progress"`` pays the drop in *Euclidean* goal distance,
``(d_prev - d) / delta``. Behind an obstacle that potential points the wrong way: the
right move (back out of a pocket, round a cylinder) is paid -1 and the trap is paid
+1, so the greedy policy has to learn, through many bootstrapped steps, that the
paid direction is a dead end; its remaining failures on D4 are exactly such loops.
:class:`GeodesicProgress` swaps that one term for the drop in *geodesic* distance
(fewest lattice moves to the goal on the episode's own edge graph, the breadth-first
distance field of :func:`sim.core.lattice_graph.distance_field`):
``reward - info["reward_progress"] + (D(s) - D(s'))``, i.e. +1 for a move one step
closer, -1 for one step farther, 0 for a refused move; a move refused by the
workspace wall also pays ``collision_penalty`` (see :meth:`GeodesicProgress.reward`). It is the PointNav reward
of Habitat (Savva et al. 2019, "Habitat: A Platform for Embodied AI Research": the
change in geodesic distance to the goal) on our lattice, and potential-based
(Ng et al. 1999) with the potential ``-D``.

Only *training* sees it: the policy still acts on the env's observation alone, and
the reliability test (found / collided) does not depend on the reward at all. The
distance field is computed once per episode from ``task.plus`` (the very edges the
step rule accepts), about a millisecond on the 7^3 lattice of D4 T2.

:class:`ArmGeodesicProgress` does the same for ``mjpath/ArmReach-v0`` in its progress
mode, whose Euclidean term (the drop in end-effector distance) has the same flaw: the
arm must often swing away from the goal to fold round its floor or joint limits. Its
potential is ``-D`` with ``D`` the fewest joint moves to a configuration within sigma of
the goal, on the joint lattice of :mod:`sim.arm.lattice` (~14 ms per episode on 795k
points). Among boxes (``ArmReachObstacles-v0``) the lattice is
:func:`sim.arm.lattice.bounded_box_lattice`: the points the boxes certainly occupy removed
by NumPy bounds (~0.3 s a layout, kept while ``layout_episodes`` reuses the boxes), not
the MuJoCo-certified one (seconds a layout); a potential needs no certificate, only a
good direction. :func:`geodesic_progress` picks the right one for an env.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from sim.arm.lattice import MOVES, ArmLattice, bounded_box_lattice, lattice_for
from sim.core import lattice_graph


def geodesic_progress(
    env: gym.Env, *, repair: bool = False
) -> GeodesicProgress | ArmGeodesicProgress:
    """A fresh geodesic-progress shaper for ``env``; ValueError if it has none.

    ``repair``: :class:`ArmGeodesicProgress`'s edge repair (the arm only; the UAV's field
    is built from the step rule's own edges and needs none)."""
    if getattr(env.unwrapped, "arm", None) is not None:
        ArmGeodesicProgress.check(env)
        return ArmGeodesicProgress(repair=repair)
    if repair:
        raise ValueError("geodesic_repair is for the arm's potential (ArmReach envs)")
    GeodesicProgress.check(env)
    return GeodesicProgress()


class GeodesicProgress:
    """Per-env geodesic progress term (see the module docstring).

    Call :meth:`reset` after every ``env.reset`` and :meth:`reward` after every
    ``env.step`` of the same env.
    """

    def __init__(self) -> None:
        self._field: Any = None
        self._task: Any = None
        self._previous = 0
        self._penalty = 0.0

    @staticmethod
    def check(env: gym.Env, need_progress: bool = True) -> None:
        """ValueError unless ``env`` is a UavGrid env (in ``reward_mode="progress"``)."""
        base = env.unwrapped
        task = getattr(base, "task", None)
        mode = getattr(getattr(base, "config", None), "reward_mode", None)
        if not hasattr(task, "world"):
            raise ValueError(
                "progress_potential='geodesic' needs a UavGrid/UavSensor or ArmReach env, and "
                "random_start_fraction a UavGrid/UavSensor env"
            )
        if need_progress and str(mode) != "progress":
            raise ValueError(
                "progress_potential='geodesic' needs a UavGrid/UavSensor env with "
                "reward_mode='progress' (it replaces that mode's Euclidean progress term)"
            )

    @property
    def field(self) -> np.ndarray:
        """The episode's distance field (fewest moves to the goal, int32 ``(nx, ny, nz)``)."""
        return self._field

    def reset(self, env: gym.Env) -> None:
        task = env.unwrapped.task
        self._task = task
        self._field = lattice_graph.distance_field(task.plus, tuple(task.goal_index))
        self._penalty = float(env.unwrapped.config.collision_penalty)
        self._previous = int(self._field[tuple(task.index)])

    def reward(self, reward: float, info: dict[str, Any]) -> float:
        """``reward`` with its Euclidean progress term replaced by the geodesic one.

        A move refused by the workspace wall also pays the env's collision penalty: both
        are refused moves, and unpenalised wall bumps were the greedy policy's most common
        dead end (a zero-cost self-loop at the start face).
        """
        now = int(self._field[tuple(self._task.index)])
        progress, self._previous = self._previous - now, now
        wall = self._penalty if info["out_of_bounds"] else 0.0
        return reward - info["reward_progress"] + progress - wall


class ArmGeodesicProgress:
    """Per-env geodesic progress for ArmReach (see the module docstring).

    ``reward - info["reward_progress"] + (D(q) - D(q'))``: +1 for a joint move one step
    closer to the goal set, -1 for one farther, 0 for a refused move (which still pays the
    env's refused-move penalty). An episode whose goal set cannot be reached from the start
    (its lattice points near the goal all in contact: rare) keeps the env's own reward.

    ``repair``: among boxes the potential's lattice is optimistic (it checks end
    configurations by bounds; the env's rule may refuse more, above all with
    ``swept_clearance``), so near a box its steepest descent can be a move the env
    refuses and the greedy policy learns a 2-cycle there. With ``repair`` every
    configuration the arm reaches tells the lattice which of its eight moves the env's
    step rule refuses (the bump flags, :meth:`ArmReachTask.blocked`); those edges are
    dropped for the rest of the layout, and when the arm's point has lost its last
    descent the field is searched again before the step is paid, so the progress of a
    step is always measured on one field (the latest). The potential then never points
    at a refused move where the arm is, and every later goal of the layout starts from
    the edges learnt so far.
    """

    def __init__(self, *, repair: bool = False) -> None:
        self.repair = repair
        self.searches = 0  #: distance-field searches so far (one per episode, plus repairs)
        self._field: np.ndarray | None = None
        self._lattice: ArmLattice | None = None
        self._arm_env: Any = None
        self._boxes: tuple = ()  # the boxes self._lattice was built for
        self._index = (0, 0, 0)  # the arm's lattice index after the last step

    @staticmethod
    def check(env: gym.Env) -> None:
        """ValueError unless ``env`` is an ArmReach env in progress mode."""
        if getattr(env.unwrapped, "reward_mode", None) != "progress":
            raise ValueError(
                "progress_potential='geodesic' on the arm needs reward_mode='progress' "
                "(it replaces that mode's Euclidean progress term)"
            )

    @property
    def field(self) -> np.ndarray | None:
        """The current distance field (int32, the lattice's shape); None when unreachable."""
        return self._field

    @property
    def index(self) -> tuple[int, int, int]:
        """The arm's lattice index (of :attr:`field`) after the last reset or step."""
        return self._index

    def reset(self, env: gym.Env) -> None:
        self._arm_env = base = env.unwrapped
        if not base.n_boxes:
            self._lattice = lattice_for(base.arm, base.delta)
        elif self._lattice is None or base.arm.boxes != self._boxes:
            self._boxes = base.arm.boxes
            lattice = bounded_box_lattice(base.arm, base.delta)
            self._lattice = lattice.with_edges() if self.repair else lattice
        self._index = self._lattice.index(base.q)
        self._search()
        self._repair_here()

    def reward(self, reward: float, info: dict[str, Any]) -> float:
        """``reward`` with its Euclidean progress term replaced by the geodesic one."""
        if self._field is None:
            return reward
        before, self._index = self._index, self._lattice.index(self._arm_env.q)
        self._repair_here()
        if self._field is None or self._field[before] < 0:
            return reward
        progress = int(self._field[before]) - int(self._field[self._index])
        return reward - info["reward_progress"] + progress

    def _search(self) -> None:
        base = self._arm_env
        self._field = self._lattice.goal_distances(base.goal, base.sigma)
        self.searches += 1
        if self._field[self._index] < 0:
            self._field = None

    def _descents(self) -> np.ndarray:
        """``(8,)`` bool: the legal moves from the arm's point now to one a move closer."""
        out = np.zeros(len(MOVES), bool)
        index = self._lattice.index(self._arm_env.q)
        here = np.array(index)
        d = self._field[index]
        if d <= 0:
            return out
        target = here + MOVES
        inside = ((target >= 0) & (target < self._field.shape)).all(axis=1)
        t = np.clip(target, 0, np.array(self._field.shape) - 1)
        out[:] = inside & (self._field[t[:, 0], t[:, 1], t[:, 2]] == d - 1)
        if self._lattice.legal is not None:
            out &= self._lattice.legal[index]
        return out

    def _repair_here(self) -> None:
        """With ``repair``: drop the moves the env refuses here; search again if that took
        the point's last descent (see the class docstring)."""
        if not self.repair or self._field is None or self._lattice.legal is None:
            return
        self._lattice.forbid(self._index, np.flatnonzero(self._arm_env.task.blocked()))
        # not only when this call dropped a move: a visit next door may have dropped this
        # point's last descent (as the reverse of its own move) without a search
        if self._field[self._index] > 0 and not self._descents().any():
            self._search()

    def expert_actions(self) -> np.ndarray:
        """``(8,)`` bool: the moves (:data:`sim.arm.lattice.MOVES`) from the arm's joint angles
        now to a lattice point one move closer to the goal set -- an optimal planner's
        choices on this potential's lattice, the labels of the large-margin loss
        (:mod:`learning.dqn.expert_labels`). All False at the goal or where it is unreachable.
        With ``repair`` the lattice has already dropped the moves the env refuses here.
        Otherwise, with the env's ``swept_clearance`` rule, those moves are dropped now (the
        lattice checks end configurations only; an expert move the env refuses would
        teach the opposite of its reward)."""
        if self._field is None:
            return np.zeros(len(MOVES), bool)
        out = self._descents()
        task = self._arm_env.task
        if not self.repair and task.config.swept_clearance is not None and out.any():
            out &= task.blocked() == 0
        return out


def exploring_start(env: gym.Env, rng: np.random.Generator) -> tuple[np.ndarray, dict[str, Any]]:
    """Restart the episode ``env`` was just reset into from a random waypoint.

    Same layout and goal; the start is uniform over the waypoints joined to the goal
    (other than the goal itself). The thesis' starts all lie on the face x = 0, so
    greedy paths that detour onto waypoints that face-starting episodes rarely
    visit (the goal face x = lambda, the far side of a cylinder) meet Q-values
    learnt from few samples; exploring starts (Sutton & Barto 2018, section 5.3) cover
    every waypoint. Returns ``env.reset``'s ``(obs, info)``.
    """
    base = env.unwrapped
    task = base.task
    field = lattice_graph.distance_field(task.plus, tuple(task.goal_index))
    candidates = np.flatnonzero(field.reshape(-1) > 0)
    index = np.unravel_index(candidates[rng.integers(len(candidates))], field.shape)
    start = tuple(float(base.config.delta * i) for i in index)
    return env.reset(options={"scene": task.scene.with_endpoints(start, task.scene.goal)})

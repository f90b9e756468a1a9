"""sim.suite: dm_control environments on the gymnasium envs' models and task rules.

dm_env's own conformance mixin for each task; a seeded episode equal to the
gymnasium env's step for step (and a sibling showing the parity check catches a
deliberate difference); the Physics is the task's compiled model and shows its pose.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from absl.testing import absltest
from dm_control.rl import control
from dm_env import StepType, test_utils

import sim  # noqa: F401  (registers the ids)
from sim import suite

#: (domain, task) -> the gymnasium id of the same task
TWINS = {
    ("uav", "d1"): "mjpath/UavGrid-D1-v0",
    ("uav", "d2"): "mjpath/UavGrid-D2-v0",
    ("uav", "d3"): "mjpath/UavGrid-D3-v0",
    ("uav", "d4"): "mjpath/UavGrid-D4-v0",
    ("uav", "d4t1"): "mjpath/UavGrid-D4T1-v0",
    ("uav", "sensor"): "mjpath/UavSensor-v0",
    ("arm", "reach"): "mjpath/ArmReach-v0",
    ("arm", "reach_obstacles"): "mjpath/ArmReachObstacles-v0",
    ("uav", "clutter"): "mjpath/UavClutter-v0",
}
SHORT = {"max_steps": 40}  # episodes end inside the mixin's action sequence


def _actions(n_actions: int, n: int, seed: int = 0) -> list[int]:
    return [int(a) for a in np.random.default_rng(seed).integers(0, n_actions, size=n)]


def first_mismatch(gym_env: gym.Env, dm_env: control.Environment, seed: int, actions) -> str | None:
    """Where a dm_control episode first differs from the gymnasium one (None: nowhere).

    ``gym_env`` is reset with ``seed`` once, then unseeded after every episode end;
    ``dm_env`` is expected to have been loaded with ``random=seed`` and is stepped
    with the same actions (its step after a LAST starts the next episode).
    """
    obs, _ = gym_env.reset(seed=seed)
    ts = dm_env.reset()
    for t, action in enumerate([None, *actions]):
        if action is not None:
            obs, reward, terminated, truncated, _ = gym_env.step(action)
            ts = dm_env.step(np.int64(action))
            if ts.reward != reward:
                return f"step {t}: reward {ts.reward} != {reward}"
            if ts.last() != (terminated or truncated):
                return f"step {t}: dm LAST {ts.last()}, gym terminated/truncated {terminated}/{truncated}"
            if ts.discount != (0.0 if terminated else 1.0):
                return f"step {t}: discount {ts.discount}, gym terminated {terminated}"
        flat = control.flatten_observation(ts.observation)[control.FLAT_OBSERVATION_KEY]
        if not np.array_equal(flat, obs):
            return f"step {t}: observation {flat.tolist()} != {obs.tolist()}"
        if ts.last():
            obs, _ = gym_env.reset()
            ts = dm_env.step(np.int64(0))  # dm_env: the step after LAST is a FIRST
            if ts.step_type is not StepType.FIRST:
                return f"step {t}: no FIRST after LAST"
            flat = control.flatten_observation(ts.observation)[control.FLAT_OBSERVATION_KEY]
            if not np.array_equal(flat, obs):
                return f"step {t}: first observation of the next episode differs"
    return None


@pytest.mark.parametrize(
    ("twin", "kwargs", "n"),
    [
        (("uav", "d1"), {}, 250),  # two truncations at 100 and a third episode
        (("uav", "d4"), {}, 400),
        (("uav", "d4"), {"obs_mode": "relative", "observe_blocked": True}, 200),
        (("uav", "d4"), {"reward_mode": "progress", "layout_episodes": 2, "max_steps": 30}, 200),
        (("uav", "d4"), {"mode": "dynamic", "max_steps": 8}, 20),
        (("uav", "sensor"), {"max_steps": 50}, 120),
        (("arm", "reach"), {"max_steps": 100}, 250),
        (("arm", "reach_obstacles"), {"observe_joints": True, "max_steps": 60}, 130),
        (("uav", "clutter"), {"max_steps": 30, "wind": 2.0, "range_noise": 0.02}, 80),
    ],
)
def test_a_seeded_episode_equals_the_gymnasium_one_step_for_step(twin, kwargs, n):
    gym_env = gym.make(TWINS[twin], **kwargs).unwrapped
    dm_env = suite.load(*twin, task_kwargs={"random": 3, **kwargs})
    actions = _actions(gym_env.action_space.n, n)
    assert first_mismatch(gym_env, dm_env, 3, actions) is None


def test_a_goal_reached_is_a_terminal_discount_in_both():
    """Success must be seen too: walk D1's lattice-optimal path (empty workspace)."""
    gym_env = gym.make("mjpath/UavGrid-D1-v0").unwrapped
    dm_env = suite.load("uav", "d1", task_kwargs={"random": 5})
    gym_env.reset(seed=5)
    task = gym_env.task
    actions = []
    for axis, (a, b) in enumerate(zip(task.start_index, task.goal_index, strict=True)):
        plus, minus = {0: (4, 5), 1: (2, 3), 2: (0, 1)}[axis]
        actions += [plus if b > a else minus] * abs(b - a)
    assert first_mismatch(gym_env, dm_env, 5, actions) is None
    fresh = suite.load("uav", "d1", task_kwargs={"random": 5})
    fresh.reset()
    for a in actions:
        ts = fresh.step(np.int64(a))
    assert ts.last() and ts.discount == 0.0 and ts.reward == 10.0


@pytest.mark.parametrize(
    ("change", "where"),
    [
        ({"step_penalty": 1.5}, "reward"),  # a different rule
        ({"random": 4}, "observation"),  # a different episode
        ({"max_steps": 99}, "LAST"),  # a different episode end
    ],
)
def test_the_parity_check_catches_a_deliberate_difference(change, where):
    gym_env = gym.make("mjpath/UavGrid-D1-v0").unwrapped
    dm_env = suite.load("uav", "d1", task_kwargs={"random": 3, **change})
    mismatch = first_mismatch(gym_env, dm_env, 3, _actions(6, 250))
    assert mismatch is not None and where in mismatch


def test_every_suite_task_has_a_gymnasium_twin():
    assert set(TWINS) == set(suite.ALL_TASKS)


@pytest.mark.parametrize("twin", list(TWINS))
def test_specs_are_the_gymnasium_spaces_and_name_the_observation_parts(twin):
    dm_env = suite.load(*twin)
    box = gym.make(TWINS[twin]).observation_space
    spec = dm_env.observation_spec()
    np.testing.assert_array_equal(np.concatenate([s.minimum for s in spec.values()]), box.low)
    np.testing.assert_array_equal(np.concatenate([s.maximum for s in spec.values()]), box.high)
    assert all(s.dtype == np.float32 for s in spec.values())
    first = next(iter(spec))
    assert (
        first
        == {"uav": "goal" if twin[1] in ("sensor", "clutter") else "agent", "arm": "goal"}[twin[0]]
    )
    assert dm_env.action_spec().num_values == gym.make(TWINS[twin]).action_space.n


def test_the_physics_is_the_task_model_and_shows_its_pose():
    uav = suite.load("uav", "d4", task_kwargs={"random": 0})
    rules = uav.task.rules
    assert uav.physics.model.ptr is rules.world.model and uav.physics.data.ptr is rules.world.data
    arm = suite.load("arm", "reach", task_kwargs={"random": 0})
    assert arm.physics.model.ptr is arm.task.rules.arm.model
    moved = 0
    for env, read, part in ((uav, "uav_position", "agent"), (arm, "end_effector", "end_effector")):
        ts = env.reset()
        before = getattr(env.physics, read)()
        for a in _actions(env.action_spec().num_values, 60, seed=1):
            ts = env.step(np.int64(a))
            if ts.first():
                continue
            now = getattr(env.physics, read)()
            np.testing.assert_allclose(now, ts.observation[part], atol=1e-6)
            moved += not np.allclose(now, before)
            before = now
    assert moved > 20  # the pose really moves, so the comparison is not vacuous


def test_load_refuses_unknown_tasks_and_fields_in_one_line():
    with pytest.raises(ValueError, match="unknown task uav/d9; known: uav/d1"):
        suite.load("uav", "d9")
    with pytest.raises(ValueError, match=r"task_kwargs.*lamda"):
        suite.load("uav", "d4", task_kwargs={"lamda": 3.0})
    with pytest.raises(ValueError, match=r"task_kwargs.*sigmaa"):
        suite.load("arm", "reach", task_kwargs={"sigmaa": 0.1})
    with pytest.raises(ValueError, match=r"\['time_limit'\].*max_steps"):
        suite.load("uav", "d1", environment_kwargs={"time_limit": 10.0})
    flat = suite.load("uav", "d1", environment_kwargs={"flat_observation": True})
    assert list(flat.reset().observation) == [control.FLAT_OBSERVATION_KEY]


class _Conformance(test_utils.EnvironmentTestMixin):
    twin: tuple[str, str]

    def make_object_under_test(self):
        return suite.load(*self.twin, task_kwargs={"random": 0, **SHORT})

    def make_action_sequence(self):
        n = self.environment.action_spec().num_values
        yield from (np.int64(a) for a in _actions(n, 2 * SHORT["max_steps"] + 5))


class UavD1ConformanceTest(_Conformance, absltest.TestCase):
    twin = ("uav", "d1")


class UavD4ConformanceTest(_Conformance, absltest.TestCase):
    twin = ("uav", "d4")


class ArmReachConformanceTest(_Conformance, absltest.TestCase):
    twin = ("arm", "reach")


def test_importing_sim_does_not_import_dm_control():
    """dm_control probes for a GL backend on import; only sim.suite may pay for that."""
    import subprocess
    import sys

    code = "import sys, sim, sim.envs; assert 'dm_control' not in sys.modules, 'imported'"
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)
    assert "dm_control" in sys.modules  # here sim.suite is imported: the check can fail

"""The Cubli yardstick: the scripted controllers tip the cube, a face turn is one
edge, the env's reward is the thesis' weighted eq. 3.2 recomputed from MuJoCo state, and the
margin figures of the env spec hold. Every check has a sibling that shows it can fail."""

from __future__ import annotations

import math

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import sim.envs  # noqa: F401  (registers the mjpath/ ids)
from sim.core.paths import model_path
from sim.cubli.physics import BRAKE
from sim.cubli.scripted import (
    PeriodicController,
    ThresholdController,
    face_turns,
    rollout,
)


def _edge(env: gym.Env) -> float:
    """The cube's edge (m), from the collision geom of the env's compiled model."""
    return 2.0 * float(env.unwrapped.model.geom("cube_collision").size[0])


def _tips_forward(env: gym.Env, controller, seed: int, settle_steps: int = 10) -> bool:
    """One try: run ``controller`` until it first brakes (at most 60 steps), then
    ``settle_steps`` more of its steps; True if the cube then rests one face forward."""
    obs, _ = env.reset(seed=seed)
    controller.reset()
    phis, braked, after = [obs[3]], False, 0
    for _ in range(60 + settle_steps):
        a = controller(obs)
        braked |= a == BRAKE
        obs, *_ = env.step(a)
        phis.append(obs[3])
        after += braked
        if after >= settle_steps:
            break
    one_face = face_turns(np.array(phis))[-1] == 1
    return bool(one_face and abs(obs[1] - _edge(env)) < 0.01 and abs(obs[2]) < 0.05)


def _tip_rate(controller, tries: int = 100, reset_noise: float = 50.0) -> float:
    # by default the wheel starts anywhere in +-50 rad/s, so the tries differ in their spin-up
    env = gym.make("mjpath/Cubli-v0", reset_noise=reset_noise)
    return float(np.mean([_tips_forward(env, controller, seed) for seed in range(tries)]))


# --- the controller tips the cube forward ------------------------------------------
def test_threshold_controller_tips_forward_in_95_percent_of_100_seeded_tries():
    assert _tip_rate(ThresholdController()) >= 0.95


@pytest.mark.parametrize(
    "controller",
    [ThresholdController(brake=False), ThresholdController(brake_speed=150.0)],
    ids=["never-brakes", "brakes-too-slow"],
)
def test_tip_check_fails_for_a_controller_that_cannot_tip(controller):
    assert _tip_rate(controller, tries=20) == 0.0


def test_open_loop_cycle_tips_from_rest_but_not_from_any_wheel_speed():
    # the open-loop cycle tips from the env's default start (wheel within +-1 rad/s) ...
    cycle = PeriodicController(spin_steps=16, brake_steps=2)
    assert _tip_rate(cycle, tries=20, reset_noise=1.0) == 1.0
    # ... but a wheel starting at up to +50 rad/s (ccw) is not fast enough cw after 16
    # steps: the closed-loop controller, which brakes on the observed speed, is the yardstick
    assert _tip_rate(cycle, tries=20) < 0.95


# --- a face turn moves the cube by its edge ----------------------------------------
def _distance_per_settled_face(env: gym.Env) -> np.ndarray:
    """y / faces turned (m) at every control step where the cube rests on a face."""
    r = rollout(env, ThresholdController(), seed=0)
    faces = face_turns(r.obs[:, 3])
    resting = (np.abs(r.obs[:, 2]) < 1e-3) & (faces > 0)
    assert resting.sum() >= 20 and faces[-1] >= 5  # the check has something to look at
    return (r.obs[resting, 1] - r.obs[0, 1]) / faces[resting]


def test_a_face_turn_moves_the_cube_by_its_edge_length():
    env = gym.make("mjpath/Cubli-v0", y_goal=1.0)
    assert _edge(env) == pytest.approx(0.15)
    assert np.allclose(_distance_per_settled_face(env), _edge(env), atol=2e-3)


def test_face_turn_distance_follows_the_model_geometry():
    # the sibling: a 12 cm cube (collision geom only) rolls 12 cm per face, so the
    # check above measures the model, not a number written into the env
    env = gym.make("mjpath/Cubli-v0", y_goal=1.0)
    env.unwrapped.model.geom("cube_collision").size[:] = 0.06
    per_face = _distance_per_settled_face(env)
    assert np.allclose(per_face, 0.12, atol=3e-3)
    assert not np.allclose(per_face, 0.15, atol=2e-3)


# --- the reward is the thesis' weighted eq. 3.2 --------------------------------------
def _independent_rewards(env: gym.Env, weights: tuple[float, float, float]) -> np.ndarray:
    """Run the scripted controller from a 0.05 rad yaw; return ``(T, 2)``: the env's reward
    and ``w1 dY + w2 V_Y - w3 |sin psi|`` from a separate MjData of a separately loaded
    model (sensors ``cube_pos`` and ``cube_vel``, yaw from the body's rotation matrix)."""
    base = env.unwrapped
    model = mujoco.MjModel.from_xml_path(str(model_path("cubli/scene.xml")))
    data = mujoco.MjData(model)

    def measure() -> tuple[float, float, float]:
        data.qpos[:], data.qvel[:] = base.data.qpos, base.data.qvel
        mujoco.mj_forward(model, data)
        rot = data.body("cube").xmat.reshape(3, 3)
        return (
            data.sensor("cube_pos").data[1],
            data.sensor("cube_vel").data[1],
            math.atan2(rot[1, 0], rot[0, 0]),
        )

    obs, _ = env.reset(seed=3)
    yaw = 0.05  # psi enters the reward; start the cube slightly turned about z
    base.data.qpos[base._quat] = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
    mujoco.mj_forward(base.model, base.data)
    controller, rows = ThresholdController(), []
    y_prev = measure()[0]
    for _ in range(120):
        obs, reward, terminated, truncated, info = env.step(controller(obs))
        y, vy, psi = measure()
        w1, w2, w3 = weights
        rows.append((reward, w1 * (y - y_prev) + w2 * vy - w3 * abs(math.sin(psi))))
        assert reward == pytest.approx(info["reward_dy"] + info["reward_vy"] + info["reward_psi"])
        y_prev = y
        if terminated or truncated:
            break
    out = np.array(rows)
    assert np.abs(out[:, 0]).max() > 0.3  # tips happened: the terms are not all ~0
    return out


def test_reward_terms_match_the_thesis_weighted_reward():
    env = gym.make("mjpath/Cubli-v0")
    r = _independent_rewards(env, (2.0, 1.0, 0.5))
    np.testing.assert_allclose(r[:, 0], r[:, 1], atol=1e-6)


def test_reward_check_tells_the_weights_apart():
    # the sibling: eq. 3.2 before the thesis weighted it (1, 1, 1) is not what the env pays...
    env = gym.make("mjpath/Cubli-v0")
    r = _independent_rewards(env, (1.0, 1.0, 1.0))
    assert np.abs(r[:, 0] - r[:, 1]).max() > 0.01
    # ... unless the env is built with those weights
    env = gym.make("mjpath/Cubli-v0", w_dy=1.0, w_vy=1.0, w_psi=1.0)
    r = _independent_rewards(env, (1.0, 1.0, 1.0))
    np.testing.assert_allclose(r[:, 0], r[:, 1], atol=1e-6)


# --- the margin figures in the env spec --------------------------------------------
def test_scripted_controller_margin_figures():
    env = gym.make("mjpath/Cubli-v0")
    for seed in range(3):
        r = rollout(env, ThresholdController(), seed=seed)
        assert r.success and 224 <= r.steps <= 228  # y_goal 2 m at ~11.3 s
        brakes = np.flatnonzero(r.actions == BRAKE)
        assert set(np.diff(brakes)) == {16}  # one face per 16 control steps (0.8 s)
    r = rollout(gym.make("mjpath/Cubli-v0", y_goal=100.0), ThresholdController(), seed=0)
    assert r.steps == 400 and r.faces == 24  # 3.6 m within the 400-step limit


@pytest.mark.parametrize(
    ("spin", "brake", "reaches"), [(14, 2, True), (13, 2, False), (13, 4, False)]
)
def test_fastest_reliable_open_loop_period_is_16_steps(spin, brake, reaches):
    r = rollout(gym.make("mjpath/Cubli-v0"), PeriodicController(spin, brake), seed=0)
    assert r.success == reaches


# --- the learned-policy yardstick (learning.evaluation.cubli_yardstick) ------------------------
def test_yardstick_rates_the_scripted_controller_as_fast_as_itself():
    from learning.evaluation.cubli_yardstick import ControllerPolicy, compare_to_scripted

    out = compare_to_scripted(ControllerPolicy(), trials=4, repeats=1)
    assert out["policy"]["reach_rate"] == 1.0 and out["speed_ratio"] == pytest.approx(1.0)
    assert 11.0 < out["scripted"]["mean_time_s"] < 11.5


def test_yardstick_sees_a_slower_and_a_failing_policy():
    from learning.evaluation.cubli_yardstick import ControllerPolicy, compare_to_scripted, roll

    # braking later (340 rad/s) costs 4 steps per face: 281 steps to y_goal instead of 225
    slow = compare_to_scripted(
        ControllerPolicy(lambda: ThresholdController(340.0)), trials=2, repeats=1
    )
    assert slow["policy"]["reach_rate"] == 1.0
    assert slow["speed_ratio"] == pytest.approx(225.5 / 281, abs=0.01)
    # a coarser control period is counted in seconds, not steps
    coarse = roll(ControllerPolicy(), {"control_dt": 0.1, "max_steps": 200}, trials=2, repeats=1)
    assert coarse.control_dt == pytest.approx(0.1) and coarse.mean_time_s > 11.5
    never = roll(ControllerPolicy(lambda: ThresholdController(brake=False)), trials=2, repeats=1)
    assert never.reach_rate == 0.0 and math.isnan(never.mean_time_s)


def test_faces_forward_counts_what_the_phi_angle_counts_and_zero_for_no_tip():
    """The travel-based face count agrees with the roll angle's (Rollout.faces) episode by
    episode, and a controller that never brakes tips no face."""
    from learning.evaluation.cubli_yardstick import ControllerPolicy, faces_forward
    from learning.evaluation.harness import trial_seeds

    counted = faces_forward(ControllerPolicy(), trials=3, seed=7)
    env = gym.make("mjpath/Cubli-v0")
    by_phi = [rollout(env, ThresholdController(), seed=int(s)).faces for s in trial_seeds(7, 0, 3)]
    assert counted.tolist() == by_phi and min(by_phi) == 13  # y_goal (13.3 edges) ends the 14th tip
    never = faces_forward(ControllerPolicy(lambda: ThresholdController(brake=False)), trials=2)
    assert never.tolist() == [0, 0]


# --- observe_set_point (our option; the thesis observation is the default) ---------
def test_observe_set_point_appends_the_servo_set_point_and_changes_nothing_else():
    plain, seen = gym.make("mjpath/Cubli-v0"), gym.make("mjpath/Cubli-v0", observe_set_point=True)
    assert plain.observation_space.shape == (6,) and seen.observation_space.shape == (7,)
    a, _ = plain.reset(seed=5)
    b, _ = seen.reset(seed=5)
    set_points = []
    for action in [3, 3, 1, 3, 0, 3, 2, 4, 3]:
        a, *_ = plain.step(action)
        b, *_ = seen.step(action)
        np.testing.assert_array_equal(a, b[:6])
        assert seen.observation_space.contains(b)
        set_points.append(float(b[6]))
    # cw 50, 100; ccw flips the sign; brake zeroes the speed; slow-down stays at 0
    assert set_points == [-50.0, -100.0, 100.0, 150.0, -150.0, -200.0, 0.0, -0.0, -50.0]


def test_observe_tip_folds_phi_onto_one_face():
    env = gym.make("mjpath/Cubli-v0", observe_set_point=True, observe_tip=True)
    assert env.observation_space.shape == (8,)
    r = rollout(env, ThresholdController(), seed=0)
    phi, tip = r.obs[:, 3], r.obs[:, 7]
    assert np.all(np.abs(tip) <= math.pi / 4 + 1e-6)
    k = np.rint((phi - tip) / (math.pi / 2))
    np.testing.assert_allclose(phi - tip, k * math.pi / 2, atol=1e-5)  # off phi by whole faces
    # the first tip: negative (towards +y) until the apex, then the next face's positive side
    first = r.obs[17:24, 7]
    assert first[0] < -0.1 and first.min() > -math.pi / 4 - 1e-6 and first.max() > 0.1


# --- best-b (learning.dqn.presets) -------------------------------------------------------
def test_best_b_keeps_the_thesis_task_and_only_adds_observations():
    from learning.dqn.collector import max_episode_steps
    from learning.dqn.config import validate_config
    from learning.dqn.presets import get_preset

    cfg = get_preset("best-b").config
    assert cfg.env_id == "mjpath/Cubli-v0"
    # goal, limit and the thesis reward terms as the thesis has them; the shaping term's
    # discount is the learner's, so that it leaves the optimal policy alone
    assert set(cfg.env_kwargs) == {
        "observe_set_point", "observe_tip", "observe_y", "w_wheel", "shaping_gamma"
    }  # fmt: skip
    assert cfg.env_kwargs["shaping_gamma"] == cfg.gamma
    env = gym.make(cfg.env_id, **cfg.env_kwargs)
    assert (env.unwrapped.y_goal, env.unwrapped.max_steps) == (2.0, 400)
    validate_config(cfg, max_episode_steps(env))


@pytest.mark.slow
def test_best_b_learns_to_roll_forward_at_80_percent_of_the_scripted_speed():
    # ~2 minutes on a quiet core (seed 0 of RESULTS.md's B rows)
    from learning.dqn.presets import get_preset
    from learning.dqn.train import train
    from learning.evaluation.cubli_yardstick import compare_to_scripted
    from learning.evaluation.harness import QPolicy

    cfg = get_preset("best-b").config
    result = train(cfg)
    out = compare_to_scripted(QPolicy(result.q_network, result.normaliser), cfg.env_kwargs,
                              trials=20, repeats=1, seed=2024)  # fmt: skip
    assert out["policy"]["reach_rate"] >= 0.9 and out["speed_ratio"] >= 0.8


def test_cubli_margin_cli_refuses_a_missing_checkpoint(tmp_path, capsys):
    from mjpath.cli import main as mjpath

    out = tmp_path / "out.json"
    assert (
        mjpath(["results", "cubli", "--checkpoint", str(tmp_path / "nope.pt"), "--json", str(out)])
        == 1
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nope.pt" in err[0] and not out.exists()


# --- wheel shaping (our option; off by default) ---------------------------------------
def _shaping_terms(**kwargs) -> tuple[np.ndarray, np.ndarray]:
    """Per-step ``reward_wheel`` and observed wheel speeds ``(T + 1,)`` of one scripted episode."""
    env = gym.make("mjpath/Cubli-v0", y_goal=0.5, **kwargs)
    obs, _ = env.reset(seed=0)
    controller, terms, wheel = ThresholdController(), [], [obs[0]]
    while True:
        obs, reward, terminated, truncated, info = env.step(controller(obs))
        terms.append(info["reward_wheel"])
        wheel.append(obs[0])
        assert reward == pytest.approx(sum(v for k, v in info.items() if k.startswith("reward_")))
        if terminated or truncated:
            assert terminated  # reached y_goal: the last potential is 0
            return np.array(terms), np.array(wheel, np.float64)


def test_wheel_shaping_is_off_by_default():
    terms, _ = _shaping_terms()
    assert np.all(terms == 0.0)


def test_wheel_shaping_telescopes_with_its_discount():
    gamma = 0.97
    terms, wheel = _shaping_terms(w_wheel=1.0, shaping_gamma=gamma)
    phi = np.maximum(0.0, -wheel) / 350.0
    phi[-1] = 0.0  # terminal
    np.testing.assert_allclose(terms, gamma * phi[1:] - phi[:-1], atol=1e-5)
    assert terms.max() > 0.03 and terms.min() < -0.5  # paid while spinning up, charged at the brake
    discounted = np.sum(terms * gamma ** np.arange(len(terms)))
    assert discounted == pytest.approx(-phi[0], abs=1e-5)  # = gamma^T Phi_T - Phi_0, Phi_T = 0


def test_wheel_shaping_check_sees_a_mismatched_discount():
    # the sibling: undiscounted shaping (gamma 1) seen by a 0.97 learner does not telescope
    terms, wheel = _shaping_terms(w_wheel=1.0, shaping_gamma=1.0)
    discounted = np.sum(terms * 0.97 ** np.arange(len(terms)))
    assert abs(discounted + max(0.0, -wheel[0]) / 350.0) > 0.05


def test_observe_y_false_drops_only_the_distance():
    plain = gym.make("mjpath/Cubli-v0", observe_tip=True)
    blind = gym.make("mjpath/Cubli-v0", observe_tip=True, observe_y=False)
    assert blind.observation_space.shape == (6,)
    np.testing.assert_array_equal(
        blind.observation_space.low, np.delete(plain.observation_space.low, 1)
    )
    a, _ = plain.reset(seed=2)
    b, _ = blind.reset(seed=2)
    for action in [3] * 16 + [2] * 8:
        a, *_ = plain.step(action)
        b, *_ = blind.step(action)
        np.testing.assert_array_equal(np.delete(a, 1), b)
    assert a[1] > 0.1  # the cube tipped, so the dropped index did change

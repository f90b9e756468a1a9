"""The lattice expert's labels and the large-margin loss (``DQNConfig.expert_margin_weight``)."""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from learning.dqn.buffers import NStepAccumulator, ReplayBuffer, ReplaySamples
from learning.dqn.collector import Collector, VectorCollector
from learning.dqn.config import validate_config
from learning.dqn.expert_labels import vector_expert_actions
from learning.dqn.networks import QNetwork
from learning.dqn.presets import get_preset
from learning.dqn.symmetry import BatchAugmenter, uav_symmetries
from learning.dqn.td_step import TDStep, add_margin_
from learning.dqn.train import Learner, train
from learning.env_ids import make_env
from sim.core import lattice_graph
from sim.core.lattice import THESIS_MOVES
from sim.uav.planning import optimal_thesis_actions
from tests.oracles import autograd_step

#: best-d4 made small, with the expert's labels and the margin loss on
D4 = dataclasses.replace(
    get_preset("best-d4").config, total_steps=1_600, num_envs=8, hidden=(32, 32), batch_size=32,
    buffer_size=4_000, learning_starts=400, checkpoint_interval=800, target_update_interval=200,
    torch_threads=1, expert_margin_weight=1.0,
)  # fmt: skip


# -- the labels ----------------------------------------------------------------------
def _d4_envs(n, seed):
    envs = [make_env("mjpath/UavGrid-D4-v0", get_preset("best-d4").config.env_kwargs)]
    envs += [make_env("mjpath/UavGrid-D4-v0", envs[0].spec.kwargs) for _ in range(n - 1)]
    for i, env in enumerate(envs):
        env.reset(seed=seed + i)
    return envs


def _tables(envs, rng):
    """Fields, edge tables and random waypoints (the goal among them) of ``envs``."""
    tasks = [env.unwrapped.task for env in envs]
    fields = np.stack([lattice_graph.distance_field(t.plus, tuple(t.goal_index)) for t in tasks])
    tables = np.stack([t.plus for t in tasks])
    shape = np.array(fields.shape[1:])
    here = rng.integers(0, shape, size=(len(envs), 3))
    here[0] = tasks[0].goal_index
    return fields, tables, here


def test_vector_labels_equal_the_per_env_optimal_actions():
    rng = np.random.default_rng(0)
    envs, checked, moves = _d4_envs(6, seed=10), 0, 0
    for _ in range(40):
        fields, tables, here = _tables(envs, rng)
        got = vector_expert_actions(fields.reshape(len(envs), -1), tables, here)
        for e in range(len(envs)):
            want = optimal_thesis_actions(tables[e], fields[e], tuple(here[e]))
            assert np.array_equal(got[e], want)
            checked, moves = checked + 1, moves + int(want.sum())
        assert not got[0].any()  # the goal: nothing to do
    assert checked == 240 and moves > 240  # several rows with ties, too


def test_the_label_check_catches_labels_that_ignore_the_edge_table():
    """Sibling: the same rule on an all-free edge table (moves through cylinders allowed)
    disagrees with the expert somewhere, so the comparison above can fail."""
    rng = np.random.default_rng(1)
    envs, differ = _d4_envs(6, seed=20), 0
    for _ in range(40):
        fields, tables, here = _tables(envs, rng)
        free = vector_expert_actions(fields.reshape(len(envs), -1), np.ones_like(tables), here)
        differ += int(
            (free != vector_expert_actions(fields.reshape(len(envs), -1), tables, here)).any()
        )
    assert differ > 0


def test_labels_walk_an_optimal_path():
    """Following any labelled action from the start reaches the goal in the optimal steps."""
    env = _d4_envs(1, seed=5)[0]
    task = env.unwrapped.task
    field = lattice_graph.distance_field(task.plus, tuple(task.goal_index))
    here, steps = np.array(task.index), 0
    while tuple(here) != tuple(task.goal_index):
        labels = vector_expert_actions(field.reshape(1, -1), task.plus[None], here[None])[0]
        here = here + THESIS_MOVES[np.flatnonzero(labels)[-1]]
        steps += 1
    assert steps == field[tuple(task.index)] > 0


# -- the large-margin loss ---------------------------------------------------------------
def _margin(q, expert, weight=1.0, margin=0.8):
    dq = torch.zeros_like(q)
    return float(add_margin_(q, expert, dq, weight, margin)), dq


def test_margin_loss_is_zero_when_the_expert_action_leads_by_the_margin():
    q = torch.tensor([[3.0, 2.1, 0.0, -1.0, 2.0, 1.0]])
    expert = torch.tensor([[True, False, False, False, False, False]])
    loss, dq = _margin(q, expert)
    assert loss == 0.0 and not dq.any()


def test_margin_loss_is_positive_and_pushes_the_two_values_apart_otherwise():
    q = torch.tensor([[3.0, 2.5, 0.0, -1.0, 2.0, 1.0]])
    expert = torch.tensor([[True, False, False, False, False, False]])
    loss, dq = _margin(q, expert, weight=0.5)
    assert loss == pytest.approx(0.5 * (2.5 + 0.8 - 3.0))
    assert dq.tolist() == [[-0.5, 0.5, 0.0, 0.0, 0.0, 0.0]]
    # the best of several expert actions counts; a greedy non-expert action costs the most
    q = torch.tensor([[0.0, 1.0, 4.0, 0.0, 0.0, 0.0]])
    expert = torch.tensor([[True, True, False, False, False, False]])
    loss, dq = _margin(q, expert)
    assert loss == pytest.approx(4.0 + 0.8 - 1.0)
    assert dq.tolist() == [[0.0, -1.0, 1.0, 0.0, 0.0, 0.0]]


def test_rows_without_a_choice_add_no_margin_loss():
    q = torch.randn(2, 6)
    expert = torch.tensor([[False] * 6, [True] * 6])  # the goal; every move optimal
    loss, dq = _margin(q, expert)
    assert loss == 0.0 and not dq.any()


def _autograd_step(q, target, optimizer, batch, weight, margin):
    with torch.no_grad():
        next_q = target(batch.next_obs)
        best = q(batch.next_obs).argmax(dim=1, keepdim=True)
        y = batch.rewards + batch.discounts * next_q.gather(1, best).squeeze(1)
    values = q(batch.obs)
    loss = F.smooth_l1_loss(values.gather(1, batch.actions.unsqueeze(1)).squeeze(1), y)
    best_expert = values.masked_fill(~batch.expert, float("-inf")).max(dim=1).values
    best_other = (values + margin).masked_fill(batch.expert, float("-inf")).max(dim=1).values
    labelled = batch.expert.any(dim=1)
    gap = torch.where(labelled, best_other - torch.where(labelled, best_expert, 0.0), 0.0)
    loss = loss + weight * gap.clamp(min=0).mean()
    return autograd_step(q, optimizer, loss, 10.0)


@pytest.mark.parametrize("dueling", [False, True])
def test_the_step_with_the_margin_loss_matches_autograd(dueling):
    torch.manual_seed(0)
    reference = QNetwork(7, 6, (32, 24), dueling=dueling)
    target = QNetwork(7, 6, (32, 24), dueling=dueling)
    ours = copy.deepcopy(reference)
    ref_opt = torch.optim.Adam(reference.parameters(), lr=1e-2)
    our_opt = torch.optim.Adam(ours.parameters(), lr=1e-2, fused=True)
    step = TDStep(ours, target, our_opt, double_dqn=True, max_grad_norm=10.0, expert_weight=0.7,
                  expert_margin=0.8)  # fmt: skip
    g = torch.Generator().manual_seed(1)
    active = 0
    for _ in range(6):
        expert = torch.rand(33, 6, generator=g) < 0.3
        expert[0], expert[1] = False, True  # no label; every action an expert one
        batch = ReplaySamples(torch.randn(33, 7, generator=g), torch.randint(6, (33,), generator=g),
                              torch.randn(33, generator=g), torch.randn(33, 7, generator=g),
                              torch.full((33,), 0.9), expert)  # fmt: skip
        with torch.no_grad():
            _, dq = _margin(ours(batch.obs), expert)
        active += int(dq.any(dim=1).sum())
        ref_loss, ref_grads = _autograd_step(reference, target, ref_opt, batch, 0.7, 0.8)
        assert step(batch) == pytest.approx(ref_loss, rel=1e-5, abs=1e-7)
        for ours_grad, ref_grad in zip(step.grads, ref_grads, strict=True):
            torch.testing.assert_close(ours_grad, ref_grad, rtol=1e-4, atol=1e-6)
    assert active > 20  # the margin term was live in many rows


def test_a_weight_of_zero_or_a_batch_without_labels_is_the_plain_step():
    torch.manual_seed(0)
    nets = [QNetwork(7, 6, (16,)) for _ in range(4)]
    for net in nets[1:]:
        net.load_state_dict(nets[0].state_dict())
    target = QNetwork(7, 6, (16,))
    steps = [
        TDStep(net, target, torch.optim.Adam(net.parameters(), fused=True), double_dqn=True,
               max_grad_norm=10.0, expert_weight=weight)
        for net, weight in zip(nets, (0.0, 1.0, 0.0, 1.0), strict=True)
    ]  # fmt: skip
    g = torch.Generator().manual_seed(2)
    plain = ReplaySamples(torch.randn(9, 7, generator=g), torch.randint(6, (9,), generator=g),
                          torch.randn(9, generator=g), torch.randn(9, 7, generator=g),
                          torch.full((9,), 0.9))  # fmt: skip
    labelled = plain._replace(expert=torch.rand(9, 6, generator=g) < 0.3)
    losses = [
        step(batch) for step, batch in zip(steps, (plain, plain, labelled, labelled), strict=True)
    ]
    assert losses[0] == losses[1] == losses[2] < losses[3]  # only weight > 0 with labels differs
    same = [all(torch.equal(a, b) for a, b in zip(nets[0].parameters(), net.parameters(), strict=True))
            for net in nets[1:]]  # fmt: skip
    assert same == [True, True, False]


# -- the labels travel with their transitions ----------------------------------------------
def test_buffer_and_nstep_keep_each_transitions_first_state_label():
    acc = NStepAccumulator(n=3, gamma=0.5, num_envs=1, obs_dim=1, expert_actions=6)
    buffer = ReplayBuffer(10, 1, expert_actions=6)
    labels = np.eye(6, dtype=bool)
    for t in range(5):
        out = acc.push(np.full((1, 1), t, np.float32), np.array([t % 6]), np.ones(1),
                       np.full((1, 1), t + 1, np.float32), np.array([t == 4]), np.zeros(1, bool),
                       labels[[t]])  # fmt: skip
        if len(out[1]):
            buffer.add(*out)
    assert len(buffer) == 5
    # each stored transition's label is the one pushed with its first observation
    assert np.array_equal(buffer.expert[:5], labels[buffer.obs[:5, 0].astype(int)])
    batch = buffer.sample(64, np.random.default_rng(0))
    assert torch.equal(batch.expert, torch.from_numpy(labels)[batch.obs[:, 0].long()])
    state = buffer.state_dict()
    again = ReplayBuffer(10, 1, expert_actions=6)
    again.load_state_dict(state)
    assert np.array_equal(again.expert, buffer.expert)
    with pytest.raises(ValueError, match="expert labels"):
        ReplayBuffer(10, 1).load_state_dict(state)
    with pytest.raises(ValueError, match="expert labels"):
        buffer.add(*out[:5])


def test_a_mirrored_batch_keeps_the_label_of_the_taken_action():
    env = make_env("mjpath/UavGrid-D4-v0", {"obs_mode": "relative", "observe_blocked": True})
    aug = BatchAugmenter(uav_symmetries(env))
    g = torch.Generator().manual_seed(0)
    expert = torch.rand(256, 6, generator=g) < 0.4
    batch = ReplaySamples(torch.randn(256, 18, generator=g), torch.arange(256) % 6,
                          torch.zeros(256), torch.randn(256, 18, generator=g), torch.ones(256),
                          expert)  # fmt: skip
    mapped = aug.batch(batch, np.random.default_rng(3))
    rows = torch.arange(256)
    assert torch.equal(mapped.expert[rows, mapped.actions], expert[rows, batch.actions])
    assert torch.equal(mapped.expert.sum(dim=1), expert.sum(dim=1))
    assert not torch.equal(mapped.expert, expert)  # some rows were mirrored
    o, a, _ = aug(batch.obs, batch.actions, batch.next_obs, np.random.default_rng(3))
    assert torch.equal(o, mapped.obs) and torch.equal(a, mapped.actions)  # the same draws


def test_labels_are_equal_on_both_collectors_and_are_the_visited_states_optimal_moves():
    collectors = [cls(D4, np.random.default_rng(3)) for cls in (Collector, VectorCollector)]
    actions_rng, labelled = np.random.default_rng(5), 0
    for c in collectors:
        c.reset_all(np.arange(D4.num_envs) + 100)
    for _ in range(150):
        actions = actions_rng.integers(6, size=D4.num_envs)
        shapers = collectors[0].shapers
        listed = [
            optimal_thesis_actions(env.unwrapped.task.plus, shapers[e].field,
                                   tuple(env.unwrapped.task.index))
            for e, env in enumerate(collectors[0].envs)
        ]  # fmt: skip
        (ta, _), (tb, _) = (c.step(actions) for c in collectors)
        assert len(ta) == len(tb) == 7
        assert np.array_equal(ta[6], np.stack(listed)) and np.array_equal(ta[6], tb[6])
        labelled += int(ta[6].any(axis=1).sum())
    assert labelled > 100 * D4.num_envs


def test_expert_labels_are_in_the_learners_batches_and_change_the_run():
    on = train(D4, vector_env=True)
    off = train(dataclasses.replace(D4, expert_margin_weight=0.0), vector_env=True)
    assert on.updates == off.updates > 0
    changed = any(
        not torch.equal(a, b)
        for a, b in zip(on.q_network.parameters(), off.q_network.parameters(), strict=True)
    )
    assert changed
    collector = VectorCollector(D4, np.random.default_rng(0))
    learner = Learner(D4, collector.obs_dim, collector.n_actions)
    collector.reset_all(np.arange(D4.num_envs))
    for _ in range(40):
        learner.store(collector.step(collector.act(learner.td_step, 1.0))[0])
    batch = learner.buffer.sample(256, np.random.default_rng(1))
    assert batch.expert is not None and batch.expert.shape == (256, 6)
    assert 0.5 < float(batch.expert.any(dim=1).float().mean()) <= 1.0
    plain = Learner(dataclasses.replace(D4, expert_margin_weight=0.0), collector.obs_dim, 6)
    assert plain.buffer.expert is None and plain.nstep.expert is None


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"expert_margin_weight": -1.0}, "expert_margin_weight must be >= 0"),
        ({"expert_margin": 0.0}, "expert_margin must be > 0"),
        ({"progress_potential": "euclidean"}, "needs progress_potential='geodesic'"),
    ],
)
def test_bad_expert_settings_are_refused(change, message):
    with pytest.raises(ValueError, match=message):
        validate_config(dataclasses.replace(D4, **change))


class _Killed(Exception):
    pass


def test_resume_with_expert_labels_equals_the_uninterrupted_run(tmp_path):
    """The labels are part of the resume state (the replay buffer's ``expert`` rows)."""
    whole = train(D4, tmp_path / "whole", vector_env=True)

    def kill(step: int) -> None:
        raise _Killed

    with pytest.raises(_Killed):
        train(D4, tmp_path / "killed", on_sync=kill, vector_env=True)
    resumed = train(D4, tmp_path / "killed", resume=True, vector_env=True)
    assert resumed.updates == whole.updates
    pairs = zip(resumed.q_network.parameters(), whole.q_network.parameters(), strict=True)
    assert all(torch.equal(a, b) for a, b in pairs)

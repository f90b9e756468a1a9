"""The hand-written DQN step equals the autograd one: loss, gradients, weights."""

from __future__ import annotations

import copy

import pytest
import torch
import torch.nn.functional as F

from learning.buffers import ReplaySamples
from learning.networks import QNetwork
from learning.td_step import TDStep


def _autograd_step(q, target, optimizer, batch, double_dqn, max_grad_norm):
    with torch.no_grad():
        next_q = target(batch.next_obs)
        if double_dqn:
            next_value = next_q.gather(1, q(batch.next_obs).argmax(dim=1, keepdim=True)).squeeze(1)
        else:
            next_value = next_q.max(dim=1).values
        y = batch.rewards + batch.discounts * next_value
    loss = F.smooth_l1_loss(q(batch.obs).gather(1, batch.actions.unsqueeze(1)).squeeze(1), y)
    optimizer.zero_grad()
    loss.backward()
    torch.nn.utils.clip_grad_norm_(q.parameters(), max_grad_norm)
    grads = [p.grad.clone() for p in q.parameters()]
    optimizer.step()
    return loss.item(), grads


def _batch(generator, size, obs_dim, n_actions, scale):
    return ReplaySamples(
        torch.randn(size, obs_dim, generator=generator),
        torch.randint(n_actions, (size,), generator=generator),
        scale * torch.randn(size, generator=generator),  # large rewards: both Huber branches
        torch.randn(size, obs_dim, generator=generator),
        torch.full((size,), 0.9),
    )


@pytest.mark.parametrize("dueling", [False, True])
@pytest.mark.parametrize("double_dqn", [False, True])
@pytest.mark.parametrize(("hidden", "max_grad_norm"), [((32, 24), 10.0), ((16,), 0.05)])
def test_the_hand_written_step_matches_autograd(dueling, double_dqn, hidden, max_grad_norm):
    torch.manual_seed(0)
    reference = QNetwork(7, 5, hidden, dueling=dueling)
    target = QNetwork(7, 5, hidden, dueling=dueling)
    ours = copy.deepcopy(reference)
    ref_opt = torch.optim.Adam(reference.parameters(), lr=1e-2)
    our_opt = torch.optim.Adam(ours.parameters(), lr=1e-2, fused=True)
    step = TDStep(ours, target, our_opt, double_dqn=double_dqn, max_grad_norm=max_grad_norm)
    generator = torch.Generator().manual_seed(1)
    for i in range(6):
        batch = _batch(generator, 33, 7, 5, scale=3.0 if i % 2 else 0.1)
        ref_loss, ref_grads = _autograd_step(
            reference, target, ref_opt, batch, double_dqn, max_grad_norm
        )
        assert step(batch) == pytest.approx(ref_loss, rel=1e-5, abs=1e-7)
        for ours_grad, ref_grad in zip(step.grads, ref_grads, strict=True):
            torch.testing.assert_close(ours_grad, ref_grad, rtol=1e-4, atol=1e-6)
        for p, r in zip(ours.parameters(), reference.parameters(), strict=True):
            torch.testing.assert_close(p, r, rtol=1e-4, atol=1e-6)

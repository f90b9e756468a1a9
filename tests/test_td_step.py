"""The hand-written DQN step equals the autograd one: loss, gradients, weights."""

from __future__ import annotations

import copy

import pytest
import torch
import torch.nn.functional as F

from learning.dqn import td_step
from learning.dqn.buffers import ReplaySamples
from learning.dqn.networks import QNetwork
from learning.dqn.td_step import PUBLIC, Kernels, TDStep, lerp_, make_adam
from tests.oracles import autograd_step


def _autograd_step(q, target, optimizer, batch, double_dqn, max_grad_norm):
    with torch.no_grad():
        next_q = target(batch.next_obs)
        if double_dqn:
            next_value = next_q.gather(1, q(batch.next_obs).argmax(dim=1, keepdim=True)).squeeze(1)
        else:
            next_value = next_q.max(dim=1).values
        y = batch.rewards + batch.discounts * next_value
    loss = F.smooth_l1_loss(q(batch.obs).gather(1, batch.actions.unsqueeze(1)).squeeze(1), y)
    return autograd_step(q, optimizer, loss, max_grad_norm)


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


@pytest.mark.parametrize("dueling", [False, True])
@pytest.mark.parametrize("public_optimizer", ["fused", "foreach"])
def test_public_fallback_gives_the_private_kernels_weights(dueling, public_optimizer):
    # a torch without _fused_adam_ / _foreach_* / threshold_backward runs the PUBLIC route
    torch.manual_seed(0)
    fast_net = QNetwork(7, 5, (32, 24), dueling=dueling)
    target = QNetwork(7, 5, (32, 24), dueling=dueling)
    public_net = copy.deepcopy(fast_net)
    start = [p.detach().clone() for p in fast_net.parameters()]
    fast = TDStep(fast_net, target, make_adam(fast_net.parameters(), 1e-2), double_dqn=True,
                  max_grad_norm=0.5)  # fmt: skip
    public_opt = torch.optim.Adam(public_net.parameters(), lr=1e-2, **{public_optimizer: True})
    public = TDStep(public_net, target, public_opt, double_dqn=True, max_grad_norm=0.5,
                    kernels=PUBLIC)  # fmt: skip
    assert td_step.KERNELS == Kernels(True, True, True, True), "the tested torch has every kernel"
    assert fast._optimizer_step.fused and not public._optimizer_step.fused
    generator = torch.Generator().manual_seed(1)
    for i in range(8):
        batch = _batch(generator, 33, 7, 5, scale=3.0 if i % 2 else 0.1)
        assert fast(batch) == pytest.approx(public(batch), rel=1e-5, abs=1e-7)
    for p, q in zip(fast_net.parameters(), public_net.parameters(), strict=True):
        torch.testing.assert_close(p, q, rtol=1e-5, atol=1e-6)
    moved = max(
        float((p.detach() - p0).abs().max())
        for p, p0 in zip(fast_net.parameters(), start, strict=True)
    )
    assert moved > 1e-2  # the weights moved: the comparison is not of two untouched nets


def test_missing_private_kernels_are_detected(monkeypatch):
    assert Kernels.detect() == Kernels(True, True, True, True)
    monkeypatch.delattr(torch, "_fused_adam_")
    assert Kernels.detect() == Kernels(foreach=True, fused_adam=False, threshold_backward=True,
                                       layer_norm=True)  # fmt: skip
    monkeypatch.delattr(torch, "_foreach_lerp_")
    assert Kernels.detect() == Kernels(foreach=False, fused_adam=False, threshold_backward=True,
                                       layer_norm=True)  # fmt: skip


def test_lerp_and_make_adam_fall_back_to_public_calls(monkeypatch):
    g = torch.Generator().manual_seed(0)
    dst = [torch.randn(3, 4, generator=g), torch.randn(5, generator=g)]
    src = [torch.randn(3, 4, generator=g), torch.randn(5, generator=g)]
    a, b = [d.clone() for d in dst], [d.clone() for d in dst]
    lerp_(a, src, 0.3)
    lerp_(b, src, 0.3, kernels=PUBLIC)
    for x, y, d, s in zip(a, b, dst, src, strict=True):
        torch.testing.assert_close(x, y)
        torch.testing.assert_close(x, d + 0.3 * (s - d))
    params = [torch.nn.Parameter(torch.zeros(2))]
    assert make_adam(params, 1e-3).param_groups[0]["fused"]
    adam = torch.optim.Adam

    def no_fused(params, lr, fused=None, foreach=None):
        if fused:
            raise RuntimeError("fused=True requires all the params to be floating point CUDA")
        return adam(params, lr=lr, foreach=foreach)

    monkeypatch.setattr(torch.optim, "Adam", no_fused)
    fallback = make_adam(params, 1e-3)
    assert fallback.param_groups[0]["foreach"] and not fallback.param_groups[0]["fused"]

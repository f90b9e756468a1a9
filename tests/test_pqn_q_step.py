"""PQN's hand-written gradient step equals the autograd one: loss, gradients, weights."""

from __future__ import annotations

import copy

import pytest
import torch

from learning.dqn.networks import QNetwork
from learning.dqn.td_step import KERNELS, PUBLIC
from learning.pqn.q_step import QStep
from tests.oracles import autograd_step, margin_loss

OBS, ACTIONS = 7, 6


def _autograd_step(q, optimizer, obs, actions, targets, expert, weight, max_grad_norm):
    values = q(obs)
    loss = 0.5 * (values.gather(1, actions.unsqueeze(1)).squeeze(1) - targets).pow(2).mean()
    if expert is not None:
        loss = loss + weight * margin_loss(values, expert, 0.8)
    return autograd_step(q, optimizer, loss, max_grad_norm)


def _minibatch(generator, size, scale):
    expert = torch.rand(size, ACTIONS, generator=generator) < 0.3
    expert[0] = True  # a row of only expert actions adds no margin
    expert[1] = False  # nor a row without any
    return (
        torch.randn(size, OBS, generator=generator) * scale,
        torch.randint(ACTIONS, (size,), generator=generator),
        3.0 * torch.randn(size, generator=generator),
        expert,
    )


def _compare(layer_norm, hidden, max_grad_norm, kernels, margin, steps=6):
    """Run both steps side by side; the largest weight difference and how far they moved."""
    torch.manual_seed(0)
    reference = QNetwork(OBS, ACTIONS, hidden, layer_norm=layer_norm)
    with torch.no_grad():  # LayerNorm's affine parameters away from (1, 0)
        for p in reference.parameters():
            p.add_(0.1 * torch.randn_like(p))
    ours = copy.deepcopy(reference)
    start = [p.detach().clone() for p in reference.parameters()]
    ref_opt = torch.optim.Adam(reference.parameters(), lr=1e-2)
    fused = {"fused": True} if kernels.fused_adam else {"foreach": False}
    step = QStep(ours, torch.optim.Adam(ours.parameters(), lr=1e-2, **fused),
                 max_grad_norm=max_grad_norm, expert_weight=0.7, kernels=kernels)  # fmt: skip
    generator = torch.Generator().manual_seed(1)
    for i in range(steps):
        obs, actions, targets, expert = _minibatch(generator, 37, 3.0 if i % 2 else 0.3)
        expert = expert if margin else None
        ref_loss, ref_grads = _autograd_step(
            reference, ref_opt, obs, actions, targets, expert, 0.7, max_grad_norm
        )
        # the gradients of this step are those autograd found (the weights are still equal)
        loss = step(obs, actions, targets, expert)
        assert loss == pytest.approx(ref_loss, rel=1e-5, abs=1e-6)
        for g, ref in zip(step.grads, ref_grads, strict=True):
            torch.testing.assert_close(g, ref, rtol=1e-4, atol=1e-6)
    with torch.no_grad():
        q = step.q_values(obs)
    torch.testing.assert_close(q, reference(obs).detach(), rtol=1e-4, atol=1e-5)
    diff = max(
        float((p - r).detach().abs().max())
        for p, r in zip(ours.parameters(), reference.parameters(), strict=True)
    )
    moved = max(
        float((p.detach() - s).abs().max()) for p, s in zip(ours.parameters(), start, strict=True)
    )
    return diff, moved


@pytest.mark.parametrize("kernels", [KERNELS, PUBLIC], ids=["private kernels", "public route"])
@pytest.mark.parametrize("margin", [True, False], ids=["margin", "no margin"])
@pytest.mark.parametrize(
    ("layer_norm", "hidden", "max_grad_norm"),
    [(True, (32, 24), 10.0), (True, (16,), 0.05), (False, (32, 24), 10.0)],
)
def test_the_hand_written_step_matches_autograd(kernels, margin, layer_norm, hidden, max_grad_norm):
    diff, moved = _compare(layer_norm, hidden, max_grad_norm, kernels, margin)
    assert diff < 1e-5
    assert moved > 1e-2  # the weights moved: not a comparison of two untouched nets


def test_a_step_that_skips_layer_norms_gradient_is_caught(monkeypatch):
    # the sibling: LayerNorm's backward left out (its input gradient taken as its output's)
    def skipped(self, dy, z, mean, rstd, norm, grads):
        for g in grads:
            g.zero_()
        return dy

    monkeypatch.setattr(QStep, "_layer_norm_backward", skipped)
    with pytest.raises(AssertionError):
        _compare(True, (32, 24), 10.0, KERNELS, True)


def test_a_dueling_network_is_refused():
    q = QNetwork(OBS, ACTIONS, (8,), dueling=True)
    with pytest.raises(ValueError, match="dueling"):
        QStep(q, torch.optim.Adam(q.parameters()), max_grad_norm=1.0)

"""One PQN gradient step on a LayerNorm :class:`learning.dqn.networks.QNetwork`, backward
pass written out (as :class:`learning.dqn.td_step.TDStep` does for the DQN).

At PQN's sizes (two 256-wide layers with LayerNorm, minibatches of 512, two CPU
threads) an autograd step costs ~3.8 ms, of which ~1 ms is bookkeeping (module calls,
the graph and its engine, ``zero_grad``, the generic clipping) and ~0.45 ms the
single-tensor Adam. :class:`QStep` computes the same step with a few dozen tensor
calls into gradient tensors allocated once:

* forward: ``z_i = h_{i-1} W_i^T + b_i``, ``y_i = LayerNorm(z_i)`` (aten's
  ``native_layer_norm``, the kernel ``nn.LayerNorm`` calls, which also returns each
  row's mean and reciprocal deviation), ``h_i = relu(y_i)``; head ``q = h W^T + b``;
* loss ``0.5 * mean((Q(s, a) - G)^2)`` plus, with expert labels, ``expert_weight``
  times the large-margin loss (:func:`learning.dqn.td_step.add_margin_`);
* backward: the head's and each layer's transposed products, ReLU's mask, and
  ``native_layer_norm_backward`` (autograd's own LayerNorm gradient) with its affine
  weight and bias;
* the global-norm clip and a fused Adam's kernel, as the DQN's step calls them.

Where a private kernel is missing (:class:`learning.dqn.td_step.Kernels`), the public
route replaces it: LayerNorm's gradient is then written out by its formula. A network
without LayerNorm (the DQN's layout) is stepped too. ``tests/test_pqn_q_step.py``
checks losses, gradients and weights against autograd on both routes.
"""

from __future__ import annotations

import torch
from torch import nn

from learning.dqn.networks import QNetwork
from learning.dqn.td_step import KERNELS, AdamStep, Kernels, add_margin_, clip_grads_, relu_backward


class QStep:
    """Gradient steps of ``q_network`` towards given targets (PQN's Q(lambda) returns),
    on the terms of :class:`learning.dqn.td_step.TDStep`: an optimiser over exactly these
    parameters, and ``.grad`` tensors bound once (never ``zero_grad(set_to_none=True)``)."""

    def __init__(
        self,
        q_network: QNetwork,
        optimizer: torch.optim.Optimizer,
        *,
        max_grad_norm: float,
        expert_weight: float = 0.0,
        expert_margin: float = 0.8,
        kernels: Kernels = KERNELS,
    ) -> None:
        if q_network.dueling:
            raise ValueError("QStep steps a network with a plain head (PQN's), not a dueling one")
        self.kernels, self.max_grad_norm = kernels, max_grad_norm
        self.expert_weight, self.expert_margin = expert_weight, expert_margin
        #: (Linear, its LayerNorm or None) per hidden layer, each followed by a ReLU
        self.layers: list[tuple[nn.Linear, nn.LayerNorm | None]] = []
        for module in q_network.body.modules():
            if isinstance(module, nn.Linear):
                self.layers.append((module, None))
            elif isinstance(module, nn.LayerNorm):
                self.layers[-1] = (self.layers[-1][0], module)
        self.head = q_network.head
        self.params = list(q_network.parameters())
        for p in self.params:
            p.grad = torch.zeros_like(p)
        self.grads = [p.grad for p in self.params]
        self._optimizer_step = AdamStep(optimizer, self.params, kernels)

    def _layer_norm(self, z: torch.Tensor, norm: nn.LayerNorm):
        """``norm(z)`` with each row's mean and reciprocal deviation, shaped ``(B, 1)``."""
        if self.kernels.layer_norm:
            return torch.ops.aten.native_layer_norm(
                z, norm.normalized_shape, norm.weight, norm.bias, norm.eps
            )
        mean = z.mean(dim=1, keepdim=True)
        rstd = torch.rsqrt(z.var(dim=1, unbiased=False, keepdim=True) + norm.eps)
        return (z - mean) * rstd * norm.weight + norm.bias, mean, rstd

    def _forward(self, x: torch.Tensor, keep: list | None = None) -> torch.Tensor:
        h = x
        for linear, norm in self.layers:
            z = torch.addmm(linear.bias, h, linear.weight.t())
            mean = rstd = None
            if norm is not None:
                y, mean, rstd = self._layer_norm(z, norm)
            else:
                y = z
            out = y.relu_()
            if keep is not None:
                keep.append((h, z, mean, rstd, out))
            h = out
        return torch.addmm(self.head.bias, h, self.head.weight.t())

    @torch.no_grad()
    def q_values(self, obs: torch.Tensor) -> torch.Tensor:
        """The network's Q-values (``q_network(obs)`` without the module calls)."""
        return self._forward(obs)

    def _layer_norm_backward(self, dy, z, mean, rstd, norm: nn.LayerNorm, grads) -> torch.Tensor:
        """``d loss / d z`` through ``norm``; its weight and bias gradients into ``grads``."""
        weight_grad, bias_grad = grads
        if self.kernels.layer_norm:
            dz, dw, db = torch.ops.aten.native_layer_norm_backward(
                dy, z, norm.normalized_shape, mean, rstd, norm.weight, norm.bias,
                [True, True, True],
            )  # fmt: skip
            weight_grad.copy_(dw)
            bias_grad.copy_(db)
            return dz
        z_hat = (z - mean) * rstd
        torch.sum(dy * z_hat, dim=0, out=weight_grad)
        torch.sum(dy, dim=0, out=bias_grad)
        d_hat = dy * norm.weight
        return rstd * (
            d_hat
            - d_hat.mean(dim=1, keepdim=True)
            - z_hat * (d_hat * z_hat).mean(dim=1, keepdim=True)
        )

    @torch.no_grad()
    def __call__(
        self,
        obs: torch.Tensor,
        actions: torch.Tensor,
        targets: torch.Tensor,
        expert: torch.Tensor | None = None,
    ) -> float:
        """One step on a minibatch; returns the loss before it.

        Args:
            obs: ``(B, obs_dim)`` float32; actions: ``(B,)`` int64; targets: ``(B,)`` float32.
            expert: bool ``(B, n_actions)`` expert labels, or None (no margin loss).
        """
        kept: list[tuple] = []
        q = self._forward(obs, kept)
        taken = actions.unsqueeze(1)
        error = q.gather(1, taken).squeeze(1) - targets
        loss = 0.5 * error.pow(2).mean()
        dq = torch.zeros_like(q).scatter_(1, taken, error.unsqueeze(1))
        if self.expert_weight > 0 and expert is not None:
            loss = loss + add_margin_(q, expert, dq, self.expert_weight, self.expert_margin)
        dq.div_(len(error))
        # parameters() order: per layer its Linear (weight, bias) then its LayerNorm's, the head last
        grads = iter(self.grads)
        layer_grads = [
            ((next(grads), next(grads)), (next(grads), next(grads)) if norm is not None else None)
            for _, norm in self.layers
        ]
        head_weight, head_bias = next(grads), next(grads)
        torch.mm(dq.t(), kept[-1][4], out=head_weight)
        torch.sum(dq, dim=0, out=head_bias)
        dh = dq @ self.head.weight
        for i in range(len(self.layers) - 1, -1, -1):
            (linear, norm), (h_in, z, mean, rstd, out) = self.layers[i], kept[i]
            dz = relu_backward(dh, out, self.kernels)
            if norm is not None:
                dz = self._layer_norm_backward(dz, z, mean, rstd, norm, layer_grads[i][1])
            weight_grad, bias_grad = layer_grads[i][0]
            torch.mm(dz.t(), h_in, out=weight_grad)
            torch.sum(dz, dim=0, out=bias_grad)
            if i > 0:
                dh = dz @ linear.weight
        clip_grads_(self.params, self.grads, self.max_grad_norm, self.kernels)
        self._optimizer_step()
        return float(loss)

"""One DQN gradient step on a :class:`learning.dqn.networks.QNetwork`, backward pass written out.

At the sizes DQN trains here (two 256-wide layers, batches of 256-512, on a CPU
core or two) a gradient step through autograd spends about a millisecond on
bookkeeping -- module calls, the autograd graph and engine, ``zero_grad``, the
generic gradient clipping -- whatever the batch: 1.16 ms at batch 16, 2.53 ms at
batch 256 (one thread). :class:`TDStep` computes the same step with about thirty
tensor calls, writing the gradients into tensors allocated once:

* forward: ``h_i = relu(h_{i-1} W_i^T + b_i)``, head ``q = h W^T + b`` (dueling:
  ``q = v + a - mean(a)``), the activations kept for the backward pass;
* Huber loss (``smooth_l1``, beta 1, mean): its gradient on the taken action's Q is
  ``clamp(q - y, -1, 1) / B``;
* backward: the transposed products of each layer, ReLU masks from the stored
  activations (no input gradient for the first layer);
* the global-norm clip of ``torch.nn.utils.clip_grad_norm_`` and the optimiser's step
  (a fused Adam's kernel called directly).

With ``expert_weight > 0`` and a batch that carries expert labels
(:class:`learning.dqn.buffers.ReplaySamples` with ``batch.expert``, bool ``(B, n_actions)``,
not None), the loss adds ``expert_weight`` times the mean over the batch of the
large-margin loss of DQfD (Hester et al. 2018, eq. 2) generalised to a *set* of
expert actions ``E`` (several lattice moves are often equally short):
``J_E = max(0, max_{a not in E} Q(s, a) + margin - max_{a in E} Q(s, a))``. It is zero
once the best expert action beats every other by the margin, and otherwise pushes the
two Q-values apart (gradient +1 on the best other action, -1 on the best expert one);
rows without an expert action (the goal, or an unreachable state) and rows where
every action is an expert one add nothing.

The fast path calls private torch kernels (``torch._fused_adam_``, ``torch._foreach_*``,
``aten.threshold_backward``): they are not public API and a torch upgrade may rename or
drop them. :data:`KERNELS` records which exist in the running torch; each missing one
is replaced by its public equivalent (``Optimizer.step``, ``clip_grad_norm_``, a ReLU
mask, per-tensor ``lerp_``), slower by ~0.3 ms a step but the same weights to float
tolerance. pyproject.toml pins the torch minor version the fast path is tested on.

``tests/test_td_step.py`` checks it against the autograd step (loss, gradients and
weights after several steps, dueling or not, Double DQN or not).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import torch
from torch import nn

from learning.dqn.buffers import ReplaySamples
from learning.dqn.networks import QNetwork


@dataclass(frozen=True)
class Kernels:
    """Which private torch kernels the fast path may call (False: use the public route)."""

    foreach: bool  #: torch._foreach_norm / _foreach_mul_ / _foreach_add_ / _foreach_lerp_
    fused_adam: bool  #: torch._fused_adam_ (needs ``foreach`` too, for the step counters)
    threshold_backward: bool  #: torch.ops.aten.threshold_backward (ReLU's gradient)
    #: torch.ops.aten.native_layer_norm / native_layer_norm_backward (PQN's LayerNorm,
    #: :mod:`learning.pqn.q_step`); the DQN's networks have none
    layer_norm: bool = False

    @classmethod
    def detect(cls) -> Kernels:
        """The kernels the running torch has."""
        foreach = all(
            hasattr(torch, f"_foreach_{name}") for name in ("norm", "mul_", "add_", "lerp_")
        )
        return cls(
            foreach=foreach,
            fused_adam=foreach and hasattr(torch, "_fused_adam_"),
            threshold_backward=hasattr(torch.ops.aten, "threshold_backward"),
            layer_norm=all(
                hasattr(torch.ops.aten, name)
                for name in ("native_layer_norm", "native_layer_norm_backward")
            ),
        )


#: What this torch provides, detected once at import.
KERNELS = Kernels.detect()
#: Every route public: what a torch without the private kernels runs.
PUBLIC = Kernels(foreach=False, fused_adam=False, threshold_backward=False, layer_norm=False)


def make_adam(params: Iterable[torch.Tensor], lr: float) -> torch.optim.Adam:
    """Adam with ``fused=True`` (one kernel for the whole step), ``foreach`` where unsupported."""
    params = list(params)
    try:
        return torch.optim.Adam(params, lr=lr, fused=True)
    except (RuntimeError, TypeError, ValueError):  # a torch or device without fused Adam
        return torch.optim.Adam(params, lr=lr, foreach=True)


@torch.no_grad()
def lerp_(
    dst: Sequence[torch.Tensor],
    src: Sequence[torch.Tensor],
    weight: float,
    kernels: Kernels = KERNELS,
) -> None:
    """``dst[i] += weight * (src[i] - dst[i])`` in place (Polyak / EMA averaging)."""
    if kernels.foreach:
        torch._foreach_lerp_(list(dst), list(src), weight)
    else:
        for d, s in zip(dst, src, strict=True):
            d.lerp_(s, weight)


def relu_backward(dh: torch.Tensor, out: torch.Tensor, kernels: Kernels) -> torch.Tensor:
    """The gradient through a ReLU whose output was ``out``."""
    if kernels.threshold_backward:
        return torch.ops.aten.threshold_backward(dh, out, 0.0)
    return dh * (out > 0)


def clip_grads_(
    params: Sequence[torch.Tensor], grads: list[torch.Tensor], max_norm: float, kernels: Kernels
) -> None:
    """``torch.nn.utils.clip_grad_norm_``'s rule: scale by max_norm / (norm + 1e-6) when below 1."""
    if kernels.foreach:
        norm = torch.linalg.vector_norm(torch.stack(torch._foreach_norm(grads)))
        torch._foreach_mul_(grads, (max_norm / (norm + 1e-6)).clamp_(max=1.0))
    else:
        torch.nn.utils.clip_grad_norm_(params, max_norm)


def add_margin_(
    q: torch.Tensor, expert: torch.Tensor, dq: torch.Tensor, weight: float, margin: float
) -> torch.Tensor:
    """Add ``weight * d J_E / d q`` (per row, before the batch mean) into ``dq``; return
    ``weight * mean(J_E)`` (the large-margin loss of the module docstring)."""
    best_expert = q.masked_fill(~expert, float("-inf")).max(dim=1)
    best_other = (q + margin).masked_fill(expert, float("-inf")).max(dim=1)
    gap = best_other.values - best_expert.values  # +inf without an expert action
    active = (gap > 0) & expert.any(dim=1)
    row_weight = (active.to(q.dtype) * weight).unsqueeze(1)
    dq.scatter_add_(1, best_other.indices.unsqueeze(1), row_weight)
    dq.scatter_add_(1, best_expert.indices.unsqueeze(1), -row_weight)
    return weight * torch.where(active, gap, 0.0).mean()


class AdamStep:
    """``optimizer.step()`` for gradients written into bound ``.grad`` tensors: a fused
    Adam is stepped by its kernel directly (``Optimizer.step``'s hooks, profiler records
    and tensor grouping cost ~0.2 ms, as much as the kernel at these sizes)."""

    def __init__(self, optimizer: torch.optim.Optimizer, params: list[torch.Tensor],
                 kernels: Kernels) -> None:  # fmt: skip
        self.optimizer, self.params = optimizer, params
        self.grads = [p.grad for p in params]
        group = optimizer.param_groups[0]
        self.fused = (
            kernels.fused_adam
            and type(optimizer) is torch.optim.Adam
            and len(optimizer.param_groups) == 1
            and bool(group["fused"])
            and not (group["amsgrad"] or group["maximize"] or group["weight_decay"])
        )

    def __call__(self) -> None:
        state = self.optimizer.state
        if not self.fused or not state:  # the first step creates Adam's state
            self.optimizer.step()
            return
        group = self.optimizer.param_groups[0]
        states = [state[p] for p in self.params]
        steps = [s["step"] for s in states]
        torch._foreach_add_(steps, 1)
        beta1, beta2 = group["betas"]
        torch._fused_adam_(
            self.params, self.grads, [s["exp_avg"] for s in states],
            [s["exp_avg_sq"] for s in states], [], steps, amsgrad=False, lr=group["lr"],
            beta1=beta1, beta2=beta2, weight_decay=0.0, eps=group["eps"], maximize=False,
            grad_scale=None, found_inf=None,
        )  # fmt: skip


def _linears(net: QNetwork) -> tuple[list[nn.Linear], list[nn.Linear]]:
    body = [m for m in net.body.modules() if isinstance(m, nn.Linear)]
    head = [net.value, net.advantage] if net.dueling else [net.head]
    return body, head


class TDStep:
    """Gradient steps of ``q_network`` towards (Double) DQN targets from ``target_network``.

    The optimiser must hold exactly ``q_network``'s parameters. Gradients are written into
    tensors bound to each parameter's ``.grad`` once, so do not ``zero_grad(set_to_none=True)``.
    """

    def __init__(
        self,
        q_network: QNetwork,
        target_network: QNetwork,
        optimizer: torch.optim.Optimizer,
        *,
        double_dqn: bool,
        max_grad_norm: float,
        kernels: Kernels = KERNELS,
        expert_weight: float = 0.0,
        expert_margin: float = 0.8,
    ) -> None:
        self.optimizer = optimizer
        self.kernels = kernels
        self.expert_weight, self.expert_margin = expert_weight, expert_margin
        self.double_dqn, self.max_grad_norm = double_dqn, max_grad_norm
        self.body, self.head = _linears(q_network)
        self.target_body, self.target_head = _linears(target_network)
        self.dueling = q_network.dueling
        for module in (*self.body, *self.head):
            for p in (module.weight, module.bias):
                p.grad = torch.zeros_like(p)
        self.params = list(q_network.parameters())
        self.grads = [p.grad for p in self.params]
        self._optimizer_step = AdamStep(optimizer, self.params, kernels)

    @staticmethod
    def _forward(body, head, dueling: bool, x: torch.Tensor, keep: list | None = None):
        h = x
        for layer in body:
            h = torch.addmm(layer.bias, h, layer.weight.t()).relu_()
            if keep is not None:
                keep.append(h)
        if not dueling:
            return torch.addmm(head[0].bias, h, head[0].weight.t())
        value, advantage = head
        a = torch.addmm(advantage.bias, h, advantage.weight.t())
        return torch.addmm(value.bias, h, value.weight.t()) + a - a.mean(dim=1, keepdim=True)

    @torch.no_grad()
    def q_values(self, obs: torch.Tensor) -> torch.Tensor:
        """The online network's Q-values (``q_network(obs)`` without the module calls)."""
        return self._forward(self.body, self.head, self.dueling, obs)

    @torch.no_grad()
    def __call__(self, batch: ReplaySamples) -> float:
        """One step on ``batch``; returns the loss before it (Huber, plus the weighted
        large-margin loss when ``expert_weight > 0`` and the batch has expert labels)."""
        next_q = self._forward(self.target_body, self.target_head, self.dueling, batch.next_obs)
        if self.double_dqn:
            online_next = self._forward(self.body, self.head, self.dueling, batch.next_obs)
            next_value = next_q.gather(1, online_next.argmax(dim=1, keepdim=True)).squeeze(1)
        else:
            next_value = next_q.max(dim=1).values
        td_target = batch.rewards + batch.discounts * next_value
        hidden: list[torch.Tensor] = []
        q = self._forward(self.body, self.head, self.dueling, batch.obs, hidden)
        taken = batch.actions.unsqueeze(1)
        error = q.gather(1, taken).squeeze(1) - td_target
        loss = torch.nn.functional.smooth_l1_loss(error, torch.zeros_like(error))
        # d loss / d q: the clipped error on the taken action, spread over the batch mean
        dq = torch.zeros_like(q).scatter_(1, taken, error.clamp(-1.0, 1.0).unsqueeze(1))
        if self.expert_weight > 0 and batch.expert is not None:
            loss = loss + add_margin_(q, batch.expert, dq, self.expert_weight, self.expert_margin)
        dq.div_(len(error))
        grads = iter(self.grads)
        h = hidden[-1]
        if self.dueling:
            value, advantage = self.head
            dv = dq.sum(dim=1, keepdim=True)
            da = dq - dq.mean(dim=1, keepdim=True)
            head_grads = [(value, dv), (advantage, da)]
        else:
            head_grads = [(self.head[0], dq)]
        # parameters() order: body layers first, then the head (value, advantage) -- as built
        body_grads = [(next(grads), next(grads)) for _ in self.body]
        dh = None
        for module, d in head_grads:
            torch.mm(d.t(), h, out=next(grads))
            torch.sum(d, dim=0, out=next(grads))
            dh = d @ module.weight if dh is None else dh.addmm_(d, module.weight)
        for i in range(len(self.body) - 1, -1, -1):
            dh = relu_backward(dh, hidden[i], self.kernels)
            weight_grad, bias_grad = body_grads[i]
            torch.mm(dh.t(), hidden[i - 1] if i > 0 else batch.obs, out=weight_grad)
            torch.sum(dh, dim=0, out=bias_grad)
            if i > 0:
                dh = dh @ self.body[i].weight
        clip_grads_(self.params, self.grads, self.max_grad_norm, self.kernels)
        self._optimizer_step()
        return float(loss)

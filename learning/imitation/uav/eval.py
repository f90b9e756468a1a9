"""Held-out metrics of a UAV imitation policy (or the expert) on ``mjpath/UavSensor-v0``.

:func:`evaluate_uav` runs greedy episodes on the trials of ``learning.evaluation.harness``'s
first repeat (``trial_seeds(eval_seed, 0, trials)``), so its success and refusal
figures are those of ``mjpath evaluate --checkpoint C --repeats 1 --seed eval_seed``
for the same policy and masks (tests/test_imitation_uav.py checks it), and adds what
only the learner has: optimal-move accuracy on the expert's own states of those
scenes, masked and unmasked rollouts, and the time of one decision vs one lattice BFS.
"""

from __future__ import annotations

import time

import numpy as np
import torch

from learning.env_ids import make_env
from learning.evaluation.harness import trial_seeds
from learning.imitation.uav.data import UavDataset, collect
from learning.imitation.uav.policy import (
    D4_KWARGS,
    ENV_ID,
    UavFeatures,
    UavImitationPolicy,
    UavPolicyNet,
)
from sim.core import lattice_graph


def evaluate_uav(
    net: UavPolicyNet | None,
    *,
    trials: int = 1000,
    eval_seed: int = 0,
    env_kwargs: dict | None = None,
    mask_blocked: bool = True,
    mask_refused: bool = True,
) -> dict:
    """Greedy episodes on the trials ``trial_seeds(eval_seed, 0, trials)`` (the first
    repeat of ``mjpath evaluate --seed eval_seed``); ``net`` None = the expert.

    Also: optimal-move accuracy of the net on the expert's own states of those
    scenes, and the time of one decision (batch 1) vs one lattice BFS.
    """
    kw = dict(D4_KWARGS if env_kwargs is None else env_kwargs)
    seeds = trial_seeds(eval_seed, 0, trials)
    rng = np.random.default_rng(0)
    feats = net.features if net is not None else UavFeatures()
    policy = None if net is None else UavImitationPolicy(net, mask_blocked, mask_refused)
    _, stats = collect(
        seeds, policy, feats, beta=0.0 if policy else 1.0, rng=rng, env_kwargs=kw, label=False
    )
    out: dict = {
        "env": ENV_ID,
        "env_kwargs": kw,
        "trials": trials,
        "eval_seed": eval_seed,
        "mask_blocked": mask_blocked,
        "mask_refused": mask_refused,
        "rollout": stats.summary(),
        "seconds": stats.seconds,
    }
    demo, _ = collect(seeds, None, feats, beta=1.0, rng=rng, env_kwargs=kw)
    if net is not None:
        with torch.no_grad():
            pred = net(torch.from_numpy(demo.X)).argmax(dim=1).numpy()
        out["heldout_expert_states"] = {
            "samples": len(demo),
            "step_acc": float(np.mean(pred == demo.y)),
            "optimal_acc": float(demo.optimal[np.arange(len(pred)), pred].mean()),
        }
    out["timing"] = _timing(net, demo, kw)
    return out


def _timing(net: UavPolicyNet | None, demo: UavDataset, kw: dict) -> dict:
    env = make_env(ENV_ID, kw)
    env.reset(seed=0)
    task = env.unwrapped.task
    t = []
    for _ in range(50):
        t0 = time.perf_counter()
        lattice_graph.distance_field(task.plus, tuple(task.goal_index))
        t.append(time.perf_counter() - t0)
    out = {"lattice_bfs_s": float(np.median(t)), "torch_threads": torch.get_num_threads()}
    t = []
    for k in range(20):
        t0 = time.perf_counter()
        env.reset(seed=k + 1)
        t.append(time.perf_counter() - t0)
    out["env_reset_s"] = float(np.median(t))  # layout + MuJoCo occupancy and edge table
    env.close()
    if net is not None:
        one = torch.from_numpy(demo.X[:1])
        t = []
        with torch.no_grad():
            for _ in range(200):
                t0 = time.perf_counter()
                net(one).argmax(dim=1)
                t.append(time.perf_counter() - t0)
        out["policy_decision_s"] = float(np.median(t))
    return out

"""Metrics of GridNav navigators: goal success, path efficiency, collisions, accuracy, time.

A *navigator* maps a :class:`sim.gridnav.maps.GridNavSim` to the moves of its
unfinished episodes (:data:`Navigator`); the A* expert, a random walker and a
trained :class:`learning.imitation.gridnav.policy.PolicyMLP` are all navigators, so one rollout
function (:func:`rollout`, every map stepped in lockstep) scores them all.

Per map (held-out maps, each from its start, at most ``max_steps`` steps):

* ``success`` -- the goal was reached;
* ``efficiency`` -- A* length / moves made, on successes only (1 = optimal; refused
  moves are not moves, they are counted in ``collisions``);
* ``spl`` -- success weighted by path length (Anderson et al. 2018, "On Evaluation
  of Embodied Navigation Agents"): mean over *all* maps of ``success * A* length /
  max(moves, A* length)``; unlike ``efficiency`` it does not flatter a policy that
  only succeeds on easy maps;
* ``collisions`` -- refused moves (into an obstacle or off the grid);
* ``loop`` -- some cell was entered at least 3 times (the episode still runs on);
* ``on_policy_optimal`` -- fraction of the navigator's own decisions that were an
  optimal move from where it stood.

On expert datasets (:func:`dataset_accuracy`): step accuracy (prediction = A*'s
label) and optimal-move accuracy (prediction is any optimal move).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from learning.imitation.gridnav.data import Expert, NavDataset, expert_dataset
from learning.imitation.gridnav.policy import PolicyMLP, policy_actions
from planners.astar import distance_field
from sim.gridnav.maps import GridMap, GridNavSim, ObsSpec, optimal_moves

#: ``navigator(sim, rows) -> moves (len(rows),)`` for the episodes ``rows`` not done.
Navigator = Callable[[GridNavSim, np.ndarray], np.ndarray]
LOOP_VISITS = 3


def learner_navigator(net: PolicyMLP, mask_blocked: bool = True) -> Navigator:
    """Greedy moves of ``net``; with ``mask_blocked`` it never picks a blocked move."""

    def act(sim: GridNavSim, rows: np.ndarray) -> np.ndarray:
        free = sim.free_moves()[rows] if mask_blocked else None
        return policy_actions(net, sim.observe()[rows], free)

    return act


def expert_navigator(expert: Expert) -> Navigator:
    """A*'s next move from the current cell (re-planned every step)."""
    return lambda sim, rows: expert.act(rows, sim.pos[rows])


def optimistic_navigator() -> Navigator:
    """Classical reference under the same partial view: replan every step on the
    map *seen so far*, unseen cells assumed free (the free-space assumption of
    D* Lite, Koenig & Likhachev 2002), via ``planners.astar.distance_field``.

    Among the moves optimal on that map it takes the one along the axis with the
    larger remaining goal offset (a staircase keeps both ways open). It has perfect
    memory of every cell it has seen, which no fixed-size learner input has.
    """

    def act(sim: GridNavSim, rows: np.ndarray) -> np.ndarray:
        p, (h, w) = sim.spec.pad, sim.shape
        out = np.empty(len(rows), np.int64)
        for k, i in enumerate(rows):
            known = (sim.occ[i] & sim.seen[i])[p : p + h, p : p + w]
            dist = distance_field(known, tuple(sim.goal[i]), 4, "unit")
            opt = optimal_moves(dist[None], sim.pos[i : i + 1])[0]
            delta = np.abs(sim.goal[i] - sim.pos[i])
            axis_pref = np.array([delta[0], delta[0], delta[1], delta[1]])
            out[k] = int(np.argmax(np.where(opt, axis_pref + 1, 0)))
        return out

    return act


def random_navigator(rng: np.random.Generator) -> Navigator:
    """Uniformly random moves (blocked ones included)."""
    return lambda sim, rows: rng.integers(0, 4, size=len(rows))


@dataclass
class RolloutStats:
    """Per-map outcomes of one rollout, ``(M,)`` arrays (see the module docstring)."""

    success: np.ndarray
    moves: np.ndarray
    steps: np.ndarray
    collisions: np.ndarray
    loop: np.ndarray
    optimal_length: np.ndarray
    on_policy_optimal: np.ndarray

    def summary(self) -> dict[str, float | None]:
        """Rates over maps; ``path_efficiency`` is None when nothing succeeded."""
        ok = self.success
        eff = self.optimal_length[ok] / np.maximum(self.moves[ok], 1)
        return {
            "maps": len(ok),
            "success_rate": float(ok.mean()),
            "path_efficiency": float(eff.mean()) if ok.any() else None,
            "spl": float(
                np.where(
                    ok, self.optimal_length / np.maximum(self.moves, self.optimal_length), 0
                ).mean()
            ),
            "collisions_per_episode": float(self.collisions.mean()),
            "collision_episode_rate": float((self.collisions > 0).mean()),
            "loop_rate": float(self.loop.mean()),
            "on_policy_optimal_acc": float(
                np.sum(self.on_policy_optimal * self.steps) / max(self.steps.sum(), 1)
            ),
            "mean_steps": float(self.steps.mean()),
            # the keys of learning.evaluation.harness's report, for one table with the DQN
            "found_path_rate": float(ok.mean()),
            "collision_rate": float((self.collisions > 0).mean()),
            "mean_path_ratio": float(np.mean(1.0 / eff)) if ok.any() else None,
        }


def rollout(
    navigator: Navigator,
    maps: list[GridMap],
    spec: ObsSpec,
    max_steps: int = 100,
    expert: Expert | None = None,
) -> RolloutStats:
    """Run ``navigator`` on every map from its start; see :class:`RolloutStats`."""
    expert = expert or Expert(maps)
    sim = GridNavSim(maps, spec)
    good = np.zeros(len(maps), np.int64)
    for _ in range(max_steps):
        rows = np.flatnonzero(~sim.done)
        if len(rows) == 0:
            break
        a = np.asarray(navigator(sim, rows), dtype=np.int64)
        good[rows] += expert.optimal(rows, sim.pos[rows])[np.arange(len(rows)), a]
        full = np.zeros(len(maps), np.int64)
        full[rows] = a
        sim.step(full)
    start = np.array([m.start for m in maps])
    return RolloutStats(
        success=sim.success.copy(),
        moves=sim.moves.copy(),
        steps=sim.steps.copy(),
        collisions=sim.collisions.copy(),
        loop=sim.visits.reshape(len(maps), -1).max(axis=1) >= LOOP_VISITS,
        optimal_length=expert.dist[np.arange(len(maps)), start[:, 0], start[:, 1]],
        on_policy_optimal=good / np.maximum(sim.steps, 1),
    )


def dataset_accuracy(
    net: PolicyMLP, X: np.ndarray, y: np.ndarray, optimal: np.ndarray | None = None
) -> dict[str, float]:
    """Step accuracy vs ``y`` and, given the masks, optimal-move accuracy."""
    pred = policy_actions(net, X)
    out = {"samples": len(y), "step_acc": float(np.mean(pred == y))}
    if optimal is not None:
        out["optimal_acc"] = float(optimal[np.arange(len(pred)), pred].mean())
    return out


def dataset_metrics(net: PolicyMLP, ds: NavDataset) -> dict[str, float]:
    """:func:`dataset_accuracy` on an expert :class:`NavDataset`."""
    if ds.spec != net.spec:
        raise ValueError(f"dataset layout {ds.spec} differs from the policy's {net.spec}")
    return dataset_accuracy(net, ds.X, ds.y, ds.optimal)


def _median_time(fn: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def decision_timing(net: PolicyMLP | None, maps: list[GridMap], repeats: int = 200) -> dict:
    """Measured seconds: one policy decision (batch 1, and per state in a batch of
    all maps) vs one A* plan start -> goal (search only, and with grid setup).

    Median over ``repeats`` calls; torch uses the threads it is set to.
    """
    expert = Expert(maps)
    out: dict[str, float] = {}
    k = min(repeats, len(maps))
    plan_times = [expert.searches[i].plan(maps[i].start, maps[i].goal).time_s for i in range(k)]
    out["astar_search_s"] = float(np.median(plan_times))
    from planners.astar import astar

    setup = [
        _median_time(
            lambda m=m: astar(m.occupancy, m.start, m.goal, connectivity=4, cost="unit"), 3
        )
        for m in maps[:k]
    ]
    out["astar_call_s"] = float(np.median(setup))
    if net is not None:
        sim = GridNavSim(maps, net.spec)
        X = sim.observe()
        free = sim.free_moves()
        one, one_free = X[:1], free[:1]
        with torch.no_grad():
            out["policy_decision_s"] = _median_time(
                lambda: policy_actions(net, one, one_free), repeats
            )
            out["policy_batched_per_state_s"] = _median_time(
                lambda: policy_actions(net, X, free), 20
            ) / len(X)
        out["observe_s"] = _median_time(lambda: GridNavSim(maps[:1], net.spec).observe(), repeats)
    return out


def external_accuracy(net: PolicyMLP, path: str | Path) -> dict[str, float]:
    """Step accuracy on an external ``X_train``/``y_train`` file of the same layout."""
    with np.load(path) as d:
        X, y = d["X_train"], d["y_train"].astype(np.int64)
    if X.shape[1] != net.spec.size:
        raise ValueError(f"{path}: {X.shape[1]} features, the policy takes {net.spec.size}")
    return dataset_accuracy(net, X, y)


def evaluate_navigator(
    algo: str,
    maps: list[GridMap],
    *,
    net: PolicyMLP | None = None,
    max_steps: int = 100,
    test: NavDataset | None = None,
    external: str | Path | None = None,
    timing_repeats: int = 200,
    seed: int = 0,
) -> dict:
    """The full evaluation JSON of one navigator on held-out ``maps``.

    ``algo`` is ``"astar"`` (the expert), ``"optimistic"`` (see
    :func:`optimistic_navigator`), ``"random"`` or a learner name (then
    ``net`` is required). Learners are rolled out with blocked moves masked
    (``rollout``) and without (``rollout_unmasked``); ``heldout_expert_states``
    is step and optimal-move accuracy on the A* paths of ``maps`` themselves,
    ``test_split`` the same on the training pool's map-disjoint test split,
    ``external`` the step accuracy on the external file (11-feature layout only).
    """
    expert = Expert(maps)
    spec = net.spec if net is not None else ObsSpec()
    out: dict = {
        "env": "mjpath/GridNav-v0",
        "algo": algo,
        "max_steps": max_steps,
        "eval_maps": len(maps),
        "eval_seeds": [maps[0].seed, maps[-1].seed],
    }
    if algo == "astar":
        out["rollout"] = rollout(expert_navigator(expert), maps, spec, max_steps, expert).summary()
    elif algo == "optimistic":
        nav = optimistic_navigator()
        out["rollout"] = rollout(nav, maps, spec, max_steps, expert).summary()
    elif algo == "random":
        nav = random_navigator(np.random.default_rng(seed))
        out["rollout"] = rollout(nav, maps, spec, max_steps, expert).summary()
    else:
        if net is None:
            raise ValueError(f"algo {algo!r} needs a trained net")
        for key, mask in (("rollout", True), ("rollout_unmasked", False)):
            out[key] = rollout(
                learner_navigator(net, mask), maps, spec, max_steps, expert
            ).summary()
        out["heldout_expert_states"] = dataset_metrics(net, expert_dataset(maps, net.spec))
        if test is not None:
            out["test_split"] = dataset_metrics(net, test)
        if external is not None and net.spec == ObsSpec():
            out["external"] = {"file": str(external), **external_accuracy(net, external)}
    out["timing"] = decision_timing(net, maps, timing_repeats)
    out["timing"]["torch_threads"] = torch.get_num_threads()
    return out

"""The lattice expert's actions for the states the DQN visits (labels for the large-margin loss).

With ``DQNConfig.expert_margin_weight > 0`` every transition the collector stores carries
a bool row over the six thesis actions: True for the moves an optimal lattice planner
could take from the transition's first state, i.e. the legal moves (the episode's own
edge table, ``task.plus``) to a waypoint one move closer to the goal on the breadth-first
distance field that geodesic progress (:mod:`learning.dqn.shaping`) already computes per
episode. These are the very moves of :class:`learning.evaluation.planner_policies.LatticePlannerPolicy`
in its ``"optimal"`` mode (:func:`sim.uav.planning.optimal_thesis_actions`, which the per-env
collector calls; :func:`vector_expert_actions` is the same rule for all envs of the vector
env at once, ``tests/test_expert_labels.py`` checks the two agree).

Labelling the agent's *own* states, rather than replaying separate demonstrations as DQfD
does, puts the supervision where the greedy policy's remaining failures are: the states it
visits and loops in (RESULTS.md, "2-cycles"). The labels only shape training; the policy
acts on the observation alone.
"""

from __future__ import annotations

import numpy as np

from sim.core.lattice import THESIS_MOVES

#: edge-table column of each thesis action's axis (``sim.uav.planning.FORWARD_MOVES``: z, y, x)
_COLUMN = np.array([{2: 0, 1: 1, 0: 2}[int(np.flatnonzero(m)[0])] for m in THESIS_MOVES])
_POSITIVE = THESIS_MOVES.sum(axis=1) > 0  # the move's swept segment starts at ``here``


def vector_expert_actions(
    fields: np.ndarray, edge_tables: np.ndarray, here: np.ndarray
) -> np.ndarray:
    """The optimal thesis actions of N envs at once.

    Args:
        fields: ``(N, nx * ny * nz)`` int distance fields (fewest moves to each env's goal,
            -1 where unreachable; C order), e.g.
            :attr:`learning.dqn.shaping_vector.VectorGeodesicProgress.fields`.
        edge_tables: ``(N, nx, ny, nz, 3)`` bool forward edge tables (``task.plus``).
        here: ``(N, 3)`` int waypoint indices.

    Returns:
        ``(N, 6)`` bool: the legal moves one step closer; all False at the goal or where
        the goal is unreachable.
    """
    n = len(here)
    shape = np.array(edge_tables.shape[1:4])
    strides = np.array([shape[1] * shape[2], shape[2], 1])
    target = here[:, None, :] + THESIS_MOVES[None]  # (N, 6, 3)
    inside = ((target >= 0) & (target < shape)).all(axis=2)
    target = np.clip(target, 0, shape - 1)
    low = np.where(_POSITIVE[None, :, None], here[:, None, :], target)  # segment's low end
    rows = np.arange(n)[:, None]
    legal = edge_tables[rows, low[..., 0], low[..., 1], low[..., 2], _COLUMN[None]] & inside
    d_here = fields[np.arange(n), here @ strides][:, None]
    d_target = fields[rows, target @ strides]
    return legal & (d_here > 0) & (d_target == d_here - 1)

"""Learners and how they are judged: the DQN (dqn/), PQN (pqn/), imitation (imitation/), the
reliability harness (evaluation/), experiments as data (experiments/), env ids, seeding, and
the running episode statistics every collector keeps.
Imports sim and planners; never mjpath. Ray and TensorBoard are used here only.
"""

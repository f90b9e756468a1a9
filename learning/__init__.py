"""Learners and how they are judged: the DQN (dqn/), imitation (imitation/), the reliability
harness (evaluation/), experiments as data (experiments/), env ids and seeding.
Imports sim and planners; never mjpath. Ray and TensorBoard are used here only.
"""

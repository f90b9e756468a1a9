"""The reliability harness (one report schema for policies and planners), its batched form,
the planner and checkpoint policies, the arm and Cubli yardsticks.
Imports learning.dqn, learning.imitation, sim.
"""

"""DAgger on the sensing task ``mjpath/UavClutter-v0``: the privileged lattice expert
copied from rays, goal and velocity (``train``, ``expert``), optionally with a memory of
the learner's own: a local view of an occupancy map built from its rays (``map_view``).
Imports learning.imitation.fit, learning.dqn (the network and its checkpoint),
learning.evaluation, sim (through the env and the occupancy map only).
"""

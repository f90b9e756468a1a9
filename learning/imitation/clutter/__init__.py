"""DAgger on the sensing task ``mjpath/UavClutter-v0``: the privileged lattice expert
copied from rays, goal and velocity. Imports learning.imitation.fit, learning.dqn
(the network and its checkpoint), learning.evaluation, sim (through the env only).
"""

"""The 3-DOF arm: its world (kinematics, collision, IK), scenes among boxes, the joint lattice
and its searches, swept-motion certification, the reach task's rules, servo execution,
reliability and film. Imports sim.core, sim.render, planners.
"""

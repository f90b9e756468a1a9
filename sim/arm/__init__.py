"""The 3-DOF arm: world (kinematics, collision, IK), scenes among boxes, joint lattice and searches,
swept-motion certification, the reach task's rules, the servo law and its flight-loop vehicle,
reliability, film. Imports sim.core, sim.io, sim.flight, sim.uav, sim.render, planners.
"""

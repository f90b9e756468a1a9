"""The point-mass UAV: position control, planning on the World, the UavGrid task's rules,
observations, configuration and batch kernels, one lattice move flown by the quadrotor.
Imports sim.core, sim.quadrotor, planners.
"""

"""Range sensing, online occupancy maps, disturbances.
Imports sim.core, mujoco, numpy.
"""

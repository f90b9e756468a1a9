"""Range sensing on any MuJoCo model and what is built from it: ray fans read with mj_multiRay
(noise, dropout), online occupancy maps with voxel traversal, wind (steady + Ornstein-Uhlenbeck
gusts through linear drag) and actuation latency. Imports mujoco, numpy, numba, sim.core; no task rules.
"""

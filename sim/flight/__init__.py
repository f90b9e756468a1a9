"""The one flight loop (loop.fly: a small vehicle object along its reference in mj_step; contacts,
clearance, settle, divergence), the UAV's point-mass and quadrotor vehicles and their report,
reliability batches. Imports sim.core, sim.uav, sim.quadrotor; other robots' vehicles import it.
"""

"""The clutter task: fly the point mass or the quadrotor by setpoint moves through random
unseen clutter, seen through range rays: config, layouts, vehicles, the task, its batch.
Imports sim.core, sim.sensing, sim.uav.control, sim.quadrotor (never sim.envs).
"""

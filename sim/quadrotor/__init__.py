"""The Crazyflie-class quadrotor: model constants and mixer, the SE(3) geometric controller,
minimum-snap trajectories. Imports sim.core only.
"""

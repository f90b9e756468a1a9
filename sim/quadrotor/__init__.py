"""The Crazyflie-class quadrotor: model constants and mixer, its model twin beside a World's
obstacles, the SE(3) geometric controller, minimum-snap trajectories. Imports sim.core only.
"""

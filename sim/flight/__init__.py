"""Flying a waypoint path in MuJoCo dynamics (point mass, rotor-level quadrotor) and the
report of what really happened; reliability batches of many paths.
Imports sim.core, sim.uav, sim.quadrotor.
"""

"""Range sensing and disturbances on any MuJoCo model: ray fans read with mj_multiRay, their
noise and dropout, wind (steady + Ornstein-Uhlenbeck gusts) through a linear drag model,
actuation latency. Imports mujoco, numba and numpy only (no task rules, no sim.envs).
"""

"""The one-wheel Cubli beyond its env: the scripted controllers a learned policy is measured
against. Imports the Cubli env's physics (sim.envs.cubli).
"""

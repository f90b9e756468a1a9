"""The one-wheel Cubli beyond its env: its action ids, observation bounds and attitude
(physics), and the scripted controllers a learned policy is measured against.
Imports numpy and gymnasium only; the env adapter (sim.envs.cubli) imports this.
"""

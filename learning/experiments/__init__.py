"""Experiments as data: the registry, cells, sweeps, Ray Tune searches, results tables, the
HTML report, run folders and checkpoint files. Ray lives here only.
Imports learning.dqn, learning.evaluation, sim.
"""

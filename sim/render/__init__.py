"""Off-screen pictures: the GL backend, cameras, frames, overlays, captions, videos, plots.
Imports MuJoCo, sim.core.
"""

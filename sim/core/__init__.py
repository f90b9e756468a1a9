"""The geometry truth: scenes and their JSON, the World (Scene -> MuJoCo, every collision,
clearance and ray question), the waypoint lattice and its tables, random layouts, path files,
probes. Imports MuJoCo, numpy, planners and sim.io only.
"""

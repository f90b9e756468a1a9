"""The navigator seed's 2-D grids: random 10x10 maps and what a robot with a local view sees.
Imports numpy and planners only.
"""

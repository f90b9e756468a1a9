"""mjpath physics and tasks: scenes, the MuJoCo world, lattices, envs, replay, render."""

from sim import envs  # noqa: F401  (registers the mjpath/ gymnasium ids)

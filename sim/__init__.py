"""mjpath physics and tasks: scenes, the MuJoCo world, lattices, envs, replay, render."""

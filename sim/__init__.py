"""mjpath physics and tasks: scenes, the MuJoCo world, lattices, envs, replay, render."""

from sim.render.gl import gl_problem

if (_gl_problem := gl_problem()) is not None:
    # `import mujoco` (next line, through sim.envs) would die on this value with a
    # traceback from inside its renderer; every command gets one line and exit 1 instead
    raise SystemExit(f"error: {_gl_problem}")

from sim import envs  # noqa: F401  (registers the mjpath/ gymnasium ids)

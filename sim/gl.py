"""The ``MUJOCO_GL`` environment variable, checked before ``import mujoco`` reads it.

``import mujoco`` raises ``RuntimeError: invalid value for environment variable
MUJOCO_GL`` for a value it does not know, from deep inside its rendering module, so
every mjpath command died in a traceback on a typo (issue 12). :func:`gl_problem`
repeats MuJoCo's own check (``mujoco/rendering/classic/gl_context.py``, 3.x-4.0) so
the ``sim`` package can refuse the value first with one line that names it and
the valid values. This module must not import mujoco: it runs before it.

Off-screen rendering (:mod:`sim.render`) then makes its context with ``egl`` or
``osmesa`` and falls back to the other; a backend that is valid but unusable on this
machine is reported there, naming each backend tried.
"""

from __future__ import annotations

import os
import platform
from collections.abc import Mapping

#: Values MuJoCo accepts everywhere: unset/empty, the "on" spellings and glfw.
_COMMON = ("", "enable", "enabled", "on", "true", "1", "glfw")
#: Values that turn MuJoCo's GL import off (still valid).
_DISABLED = ("disable", "disabled", "off", "false", "0")
#: Platform backends, as in MuJoCo's gl_context.py.
_PLATFORM = {"Linux": ("egl", "osmesa", "glx"), "Windows": ("wgl",), "Darwin": ("cgl",)}
#: The backends :mod:`sim.render` can make an off-screen context with.
OFFSCREEN = ("egl", "osmesa")


def valid_values(system: str | None = None) -> tuple[str, ...]:
    """Every ``MUJOCO_GL`` value MuJoCo accepts on ``system`` (default: this one)."""
    system = platform.system() if system is None else system
    return (*_PLATFORM.get(system, ()), *_COMMON, *_DISABLED)


def gl_problem(environ: Mapping[str, str] | None = None, system: str | None = None) -> str | None:
    """The one-line complaint about ``MUJOCO_GL``, or None when MuJoCo accepts it."""
    environ = os.environ if environ is None else environ
    raw = environ.get("MUJOCO_GL")
    if raw is None or raw.lower().strip() in valid_values(system):
        return None
    backends = (*_PLATFORM.get(platform.system() if system is None else system, ()), "glfw")
    return (
        f"MUJOCO_GL={raw!r}: not a GL backend MuJoCo knows; valid values: {', '.join(backends)}, "
        f"or on/off ({'/'.join(v for v in (*_COMMON, *_DISABLED) if v and v != 'glfw')}); "
        f"off-screen rendering needs {' or '.join(OFFSCREEN)} (unset means egl)"
    )

"""The GL backend of off-screen rendering: ``MUJOCO_GL`` and the GL context.

**The variable, checked before ``import mujoco`` reads it.**

``import mujoco`` raises ``RuntimeError: invalid value for environment variable
MUJOCO_GL`` for a value it does not know, from deep inside its rendering module, so
every mjpath command died in a traceback on a typo. :func:`gl_problem`
repeats MuJoCo's own check (``mujoco/rendering/classic/gl_context.py``, 3.x-4.0) so
the ``sim`` package can refuse the value first with one line that names it and
the valid values. This module must not import mujoco at import time: it runs
before it (``sim/__init__.py``).

**The context.** :func:`gl_context` makes one with MuJoCo's own ``mujoco.egl`` or
``mujoco.osmesa`` ``GLContext``: ``MUJOCO_GL``'s backend first (``egl`` when unset),
then the other one, and one :class:`RenderError` names every backend tried and why
it failed. The backend that worked is kept for the rest of the process. This is
done here and not through ``mujoco.Renderer`` because that binds its backend at
``import mujoco`` time and so cannot fall back. Nothing here sets ``MUJOCO_GL``:
the backend module is imported by name, which works whatever ``import mujoco``
picked (checked with ``MUJOCO_GL`` unset and mujoco imported first: an egl context).
"""

from __future__ import annotations

import importlib
import os
import platform
from collections.abc import Mapping

#: Values MuJoCo accepts everywhere: unset/empty, the "on" spellings and glfw.
_COMMON = ("", "enable", "enabled", "on", "true", "1", "glfw")
#: Values that turn MuJoCo's GL import off (still valid).
_DISABLED = ("disable", "disabled", "off", "false", "0")
#: Platform backends, as in MuJoCo's gl_context.py.
_PLATFORM = {"Linux": ("egl", "osmesa", "glx"), "Windows": ("wgl",), "Darwin": ("cgl",)}
#: The backends :func:`gl_context` can make an off-screen context with, in fallback order.
OFFSCREEN = ("egl", "osmesa")

_working_backend: str | None = None


class RenderError(RuntimeError):
    """Off-screen rendering is impossible (no GL context) or was asked something impossible."""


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


def gl_context(width: int, height: int) -> object:
    """A current GL context (``mujoco.<backend>.GLContext``) of ``width`` x ``height`` pixels.

    Raises:
        RenderError: no backend in :data:`OFFSCREEN` works here (one line, each
            backend's reason).
    """
    global _working_backend
    wanted = os.environ.get("MUJOCO_GL", "egl").lower().strip()
    order = [wanted] if wanted in OFFSCREEN else []
    order += [b for b in OFFSCREEN if b not in order]
    if _working_backend is not None:
        order = [_working_backend]
    errors = []
    for backend in order:
        try:
            context = importlib.import_module(f"mujoco.{backend}").GLContext(width, height)
            context.make_current()
        except Exception as exc:  # every backend failure is reported together below
            reason = " ".join(f"{type(exc).__name__}: {exc}".split())  # one line
            errors.append(f"{backend}: {reason}")
            continue
        _working_backend = backend
        return context
    raise RenderError(
        f"MUJOCO_GL={os.environ.get('MUJOCO_GL', '')!r}: no OpenGL context for off-screen "
        f"rendering (tried {'; '.join(errors)}). Install Mesa EGL (libegl1) or OSMesa "
        "(libosmesa6) and set MUJOCO_GL=egl or osmesa before Python starts."
    )


def gl_available() -> tuple[bool, str]:
    """``(True, backend)`` if a GL context can be made here, else ``(False, reason)``."""
    try:
        context = gl_context(16, 16)
    except RenderError as exc:
        return False, str(exc)
    context.free()
    return True, str(_working_backend)

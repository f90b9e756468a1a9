"""MuJoCo's own ``mj_step``, callable from numba kernels, so a compiled loop steps physics.

A controller that must run at every physics substep (the quadrotor's SE(3) law) would
otherwise cost a Python round trip per 2 ms substep, about as much as the physics.
numba calls a C function given as a ``ctypes`` function object argument (cacheable, since
the address is not baked into the compiled code); the kernel then takes a model's and a
data's ``_address`` (the bindings' raw ``mjModel*`` and ``mjData*``) and NumPy views of
the data's arrays (``data.qpos``, ``data.ctrl``, ...), which are the same memory.

The library is the one the bindings loaded: ``libmujoco`` in the ``mujoco`` package's own
folder, whose name carries the version. :data:`MJ_STEP` is ``None`` where that file is not
found (another platform's name); callers then step from Python, with the same results.

A MuJoCo *error* raised inside such a kernel (not a warning: a corrupt model, an arena
overflow) cannot unwind through numba's frames as a Python exception; MuJoCo's warnings
(bad qacc, ...) are counters as ever, read after the kernel returns.
"""

from __future__ import annotations

import ctypes
from pathlib import Path

import mujoco

_NAMES = (
    f"libmujoco.so.{mujoco.__version__}",
    f"libmujoco.{mujoco.__version__}.dylib",
    "mujoco.dll",
)


def _load_mj_step():
    folder = Path(mujoco.__file__).parent
    for name in _NAMES:
        path = folder / name
        if path.is_file():
            step = ctypes.CDLL(str(path)).mj_step
            step.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
            step.restype = None
            return step
    return None


MJ_STEP = _load_mj_step()
"""``mj_step(const mjModel*, mjData*)`` as a ctypes function, or ``None`` (module docstring)."""

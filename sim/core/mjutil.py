"""Small MuJoCo helpers shared by every module that steps a model.

MuJoCo reports numerical trouble (NaN accelerations, full contact buffers, ...)
through ``data.warning`` counters and then keeps going, which is how NaNs end up
in a trajectory. :func:`raise_on_warnings` turns any such counter into an error.
"""

from __future__ import annotations

import mujoco


class MujocoWarning(RuntimeError):
    """MuJoCo raised a warning counter (bad qacc, contact buffer full, ...)."""


def warnings_of(data: mujoco.MjData) -> dict[str, int]:
    """Non-zero MuJoCo warning counters by name, e.g. ``{"mjWARN_BADQACC": 3}``."""
    found = {}
    for index in range(int(mujoco.mjtWarning.mjNWARNING)):
        count = int(data.warning[index].number)
        if count:
            found[mujoco.mjtWarning(index).name] = count
    return found


def raise_on_warnings(data: mujoco.MjData, context: str = "") -> None:
    """Raise :class:`MujocoWarning` if MuJoCo counted any warning on ``data``."""
    found = warnings_of(data)
    if found:
        where = f" ({context})" if context else ""
        raise MujocoWarning(f"MuJoCo warnings{where}: {found} at t={data.time:.4f} s")

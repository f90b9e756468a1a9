"""The machine a run was measured on, measured rather than written down.

:func:`machine_facts` reads ``/proc/cpuinfo``, ``/proc/meminfo`` and the load average
(Linux; elsewhere the fields it cannot read are None), the installed versions of the
packages the figures depend on, and the git commit of the checkout mjpath runs from. The
parsers take the files' text, so tests feed them known answers. ``reproduce.json`` and
every ``mjpath bench --json`` file carry the record under ``"machine"``
(:func:`with_end_load` adds the load at the end).
"""

from __future__ import annotations

import importlib.metadata
import os
import platform
import subprocess
from pathlib import Path
from typing import Any

#: the distributions whose versions move the published figures
PACKAGES = ("torch", "mujoco", "numpy", "numba", "gymnasium", "ompl")
#: the checkout mjpath runs from, when it runs from one (not an installed wheel)
REPO = Path(__file__).resolve().parents[1]


def cpu_model(cpuinfo: str) -> str | None:
    """The first ``model name`` of ``/proc/cpuinfo``, or None."""
    for line in cpuinfo.splitlines():
        key, _, value = line.partition(":")
        if key.strip() == "model name" and value.strip():
            return value.strip()
    return None


def simd_level(cpuinfo: str) -> str | None:
    """The widest vector extension in the first ``flags`` line: avx512, avx2, avx, sse4_2."""
    for line in cpuinfo.splitlines():
        key, _, value = line.partition(":")
        if key.strip() == "flags":
            flags = set(value.split())
            for level, flag in (("avx512", "avx512f"), ("avx2", "avx2"), ("avx", "avx"),
                                ("sse4_2", "sse4_2")):  # fmt: skip
                if flag in flags:
                    return level
            return "none"
    return None


def ram_gib(meminfo: str) -> float | None:
    """``MemTotal`` of ``/proc/meminfo`` in GiB, or None."""
    for line in meminfo.splitlines():
        if line.startswith("MemTotal:"):
            return round(int(line.split()[1]) / 2**20, 1)  # the file counts kB
    return None


def _read(path: str) -> str:
    try:
        return Path(path).read_text()
    except OSError:
        return ""


def package_versions() -> dict[str, str | None]:
    """Python's version and each of :data:`PACKAGES`' installed version (None: not installed)."""
    versions: dict[str, str | None] = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            versions[name] = None
    return versions


def git_commit(root: Path = REPO, git: str = "git") -> str | None:
    """The commit checked out at ``root`` (with ``-dirty`` when tracked files changed), or
    None: no git on the machine, ``root`` not the top of a checkout (an installed wheel,
    even one inside some other checkout's venv), or git failing."""
    try:
        head = subprocess.run([git, "-C", str(root), "rev-parse", "--show-toplevel", "HEAD"],
                              capture_output=True, text=True, timeout=10, check=True)  # fmt: skip
        status = subprocess.run([git, "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                                capture_output=True, text=True, timeout=10, check=True)  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return None
    lines = head.stdout.split()
    if len(lines) != 2 or Path(lines[0]).resolve() != Path(root).resolve():
        return None
    return f"{lines[1]}-dirty" if status.stdout.strip() else lines[1]


def machine_facts() -> dict[str, Any]:
    """CPU model, cores usable by this process and on the machine, SIMD level, RAM and
    the 1-minute load average, measured now; the package versions and the git commit."""
    cpuinfo = _read("/proc/cpuinfo")
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None
    return {
        "cpu_model": cpu_model(cpuinfo) or platform.processor() or None,
        "cores": os.cpu_count(),
        "cores_usable": usable,
        "simd": simd_level(cpuinfo),
        "ram_gib": ram_gib(_read("/proc/meminfo")),
        "load_average_1min": _load(),
        "versions": package_versions(),
        "git_commit": git_commit(),
    }


def _load() -> float | None:
    return round(os.getloadavg()[0], 2) if hasattr(os, "getloadavg") else None


def with_end_load(start: dict[str, Any]) -> dict[str, Any]:
    """``start`` (facts measured before a run) with the load average now, at its end."""
    return {**start, "load_average_1min_end": _load()}


def describe(facts: dict[str, Any]) -> str:
    """One line for a header: ``2 cores (AMD EPYC, avx512), load 1.3``."""
    return (f"{facts['cores_usable'] or facts['cores']} cores ({facts['cpu_model']}, "
            f"{facts['simd']}), load {facts['load_average_1min']}")  # fmt: skip

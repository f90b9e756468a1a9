"""The machine a run was measured on, measured rather than written down.

:func:`machine_facts` reads ``/proc/cpuinfo``, ``/proc/meminfo`` and the load average
(Linux; elsewhere the fields it cannot read are None). The parsers take the files' text,
so tests feed them known answers.
"""

from __future__ import annotations

import os
import platform
from pathlib import Path
from typing import Any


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


def machine_facts() -> dict[str, Any]:
    """CPU model, cores usable by this process and on the machine, SIMD level, RAM and
    the 1-minute load average, measured now."""
    cpuinfo = _read("/proc/cpuinfo")
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None
    return {
        "cpu_model": cpu_model(cpuinfo) or platform.processor() or None,
        "cores": os.cpu_count(),
        "cores_usable": usable,
        "simd": simd_level(cpuinfo),
        "ram_gib": ram_gib(_read("/proc/meminfo")),
        "load_average_1min": round(os.getloadavg()[0], 2) if hasattr(os, "getloadavg") else None,
    }


def describe(facts: dict[str, Any]) -> str:
    """One line for a header: ``2 cores (AMD EPYC, avx512), load 1.3``."""
    return (f"{facts['cores_usable'] or facts['cores']} cores ({facts['cpu_model']}, "
            f"{facts['simd']}), load {facts['load_average_1min']}")  # fmt: skip

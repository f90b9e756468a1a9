"""mjpath.machine: the machine facts are read from the system, not written down."""

from __future__ import annotations

import os

from mjpath.machine import cpu_model, describe, machine_facts, ram_gib, simd_level

CPUINFO = """processor\t: 0
vendor_id\t: AuthenticAMD
model name\t: AMD EPYC 9654 96-Core Processor
flags\t\t: fpu sse4_2 avx avx2 fma avx512f avx512bw
"""


def test_cpuinfo_gives_model_and_the_widest_simd():
    assert cpu_model(CPUINFO) == "AMD EPYC 9654 96-Core Processor"
    assert simd_level(CPUINFO) == "avx512"
    assert simd_level(CPUINFO.replace(" avx512f avx512bw", "")) == "avx2"
    assert simd_level("flags\t: fpu sse2\n") == "none"
    assert cpu_model("") is None and simd_level("") is None


def test_meminfo_total_in_gib():
    assert ram_gib("MemTotal:       24641536 kB\nMemFree: 1 kB\n") == 23.5
    assert ram_gib("") is None


def test_facts_of_this_machine_are_measured():
    facts = machine_facts()
    assert facts["cores"] == os.cpu_count() and 1 <= facts["cores_usable"] <= facts["cores"]
    assert facts["load_average_1min"] == round(facts["load_average_1min"], 2) >= 0
    if os.path.exists("/proc/cpuinfo"):
        assert facts["simd"] is not None and facts["ram_gib"] > 0
    line = describe(facts)
    assert line.startswith(f"{facts['cores_usable']} cores (") and "load" in line

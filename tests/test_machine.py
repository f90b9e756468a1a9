"""mjpath.machine: the machine facts are read from the system, not written down."""

from __future__ import annotations

import importlib.metadata
import os
import platform
import re
import shutil
import subprocess

import pytest

from mjpath.machine import (
    PACKAGES,
    REPO,
    cpu_model,
    describe,
    git_commit,
    machine_facts,
    package_versions,
    ram_gib,
    simd_level,
    with_end_load,
)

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


def test_versions_are_the_installed_ones():
    versions = package_versions()
    assert versions["python"] == platform.python_version()
    assert set(versions) == {"python", *PACKAGES}
    for name in PACKAGES:
        assert versions[name] == importlib.metadata.version(name)  # all installed by the lock
    assert machine_facts()["versions"] == versions


def test_a_missing_package_is_none(monkeypatch):
    def version(name):
        if name == "ompl":
            raise importlib.metadata.PackageNotFoundError(name)
        return "1.0"

    monkeypatch.setattr(importlib.metadata, "version", version)
    versions = package_versions()
    assert versions["ompl"] is None and versions["mujoco"] == "1.0"


@pytest.mark.skipif(shutil.which("git") is None or not (REPO / ".git").exists(),
                    reason="needs git and a checkout")  # fmt: skip
def test_the_git_commit_is_head_of_the_checkout():
    head = subprocess.run(["git", "-C", str(REPO), "rev-parse", "HEAD"], capture_output=True,
                          text=True, check=True).stdout.strip()  # fmt: skip
    commit = git_commit()
    assert commit.removesuffix("-dirty") == head and re.fullmatch(r"[0-9a-f]{40}(-dirty)?", commit)
    assert machine_facts()["git_commit"] == commit


def test_no_git_or_no_checkout_gives_none(tmp_path):
    assert git_commit(git=str(tmp_path / "no-such-git")) is None  # git not installed
    assert git_commit(root=tmp_path) is None  # a folder that is no checkout (an installed wheel)
    fails = tmp_path / "git"
    fails.write_text("#!/bin/sh\nexit 128\n")
    fails.chmod(0o755)
    assert git_commit(git=str(fails)) is None  # git that fails


@pytest.mark.skipif(shutil.which("git") is None, reason="needs git")
def test_a_folder_inside_another_checkout_is_not_that_checkout(tmp_path):
    """A wheel installed in a venv inside some checkout must not report that checkout."""
    env = {**os.environ, "GIT_AUTHOR_NAME": "t", "GIT_AUTHOR_EMAIL": "t@t", "GIT_COMMITTER_NAME": "t",
           "GIT_COMMITTER_EMAIL": "t@t"}  # fmt: skip
    for args in (["init", "-q"], ["commit", "-q", "--allow-empty", "-m", "x"]):
        subprocess.run(["git", "-C", str(tmp_path), *args], check=True, env=env)
    inside = tmp_path / "venv" / "site-packages"
    inside.mkdir(parents=True)
    assert re.fullmatch(r"[0-9a-f]{40}", git_commit(root=tmp_path))
    assert git_commit(root=inside) is None


def test_the_end_load_is_added_and_the_start_kept():
    start = machine_facts()
    record = with_end_load(start)
    assert record["load_average_1min_end"] >= 0
    assert {k: v for k, v in record.items() if k != "load_average_1min_end"} == start

"""requirements.lock agrees with pyproject.toml, and the running environment is the lock.

The lock is what `make setup` installs (`pip install --require-hashes`); pyproject's
ranges are what a user's resolver may pick. If they disagree, the figures were measured
on a stack that pyproject does not allow, or pyproject allows a stack nobody tested.
requirements-bench.lock (the ``bench`` extra: the benchmarks' peers, `make setup-bench`)
goes on top of it, so every package the two share must be locked at one version.
"""

from __future__ import annotations

import re
import tomllib
from importlib import metadata

import pytest
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name
from packaging.version import Version

from tests.conftest import REPO, load_script

PYPROJECT = tomllib.loads((REPO / "pyproject.toml").read_text())
LOCK_TEXT = (REPO / "requirements.lock").read_text()
# a pinned entry: "name==version \" at the start of a line, its hashes on the next lines
ENTRY = re.compile(
    r"^([A-Za-z0-9][A-Za-z0-9._-]*)==(\S+) \\\n((?:    --hash=sha256:[0-9a-f]{64}.*\n)+)", re.M
)


def parse_lock(text: str) -> dict[str, tuple[Version, int]]:
    """``{canonical name: (version, number of hashes)}`` of a pip-compile lock."""
    return {
        canonicalize_name(m[1]): (Version(m[2]), m[3].count("--hash="))
        for m in ENTRY.finditer(text)
    }


LOCK = parse_lock(LOCK_TEXT)
BENCH_TEXT = (REPO / "requirements-bench.lock").read_text()
BENCH = parse_lock(BENCH_TEXT)


def declared() -> list[Requirement]:
    """The default dependencies and the dev extra (which includes ray): what setup installs."""
    project = PYPROJECT["project"]
    return [
        Requirement(r) for r in project["dependencies"] + project["optional-dependencies"]["dev"]
    ]


def test_every_lock_entry_is_pinned_with_hashes():
    pinned_lines = re.findall(r"^[A-Za-z0-9][A-Za-z0-9._-]*==", LOCK_TEXT, re.M)
    assert len(LOCK) == len(pinned_lines) > 50  # no entry the pattern missed
    assert all(n >= 1 for _, n in LOCK.values())
    assert not re.search(r"^[A-Za-z0-9][A-Za-z0-9._-]*(>=|<|~=|@)", LOCK_TEXT, re.M)


@pytest.mark.parametrize("req", declared(), ids=str)
def test_each_declared_dependency_is_locked_inside_its_range(req):
    name = canonicalize_name(req.name)
    assert name in LOCK, f"{req} is in pyproject.toml but not in requirements.lock"
    version, _ = LOCK[name]
    assert req.specifier.contains(version, prereleases=True), f"lock has {version}, outside {req}"


def test_the_locked_comments_in_pyproject_name_the_locked_versions():
    # "# locked X" beside a dependency: stale after `make upgrade` unless updated with it
    text = (REPO / "pyproject.toml").read_text()
    found = re.findall(
        r'^\s*"([A-Za-z0-9._-]+)(?:\[[^]]*\])?[^"]*",.*# .*locked (\S+)$', text, re.M
    )
    found += re.findall(r"^# Ray: .*\n\w+ = \[\"(ray)\[.*locked (\S+)$", text, re.M)
    assert len(found) >= 10
    locks = {**BENCH, **LOCK}  # the bench extra's comments name requirements-bench.lock's
    for name, version in found:
        assert locks[canonicalize_name(name)][0] == Version(version), name


def test_mujoco_is_pinned_and_torch_is_the_cpu_build():
    reqs = {canonicalize_name(r.name): r for r in declared()}
    assert str(reqs["mujoco"].specifier).startswith("==")
    assert LOCK["torch"][0].local == "cpu"  # not the multi-GB CUDA build
    assert not any(name.startswith("nvidia-") for name in LOCK)


def _drift(lock) -> dict[str, tuple[str, str]]:
    """Packages whose installed version is not the locked one: name -> (locked, installed)."""
    wrong = {}
    for name, (version, _) in lock.items():
        try:
            have = Version(metadata.version(name))
        except metadata.PackageNotFoundError:
            have = None
        if have != version:
            wrong[name] = (str(version), str(have))
    return wrong


def test_the_running_environment_is_the_lock():
    """What `make setup` installed is exactly the lock (no drift from a later pip install)."""
    wrong = _drift(LOCK)
    assert not wrong, f"installed differs from requirements.lock (locked, installed): {wrong}"


def test_upgrade_check_names_each_package_and_number_that_moved():
    check = load_script("upgrade_check")
    old = {"numpy": "2.4.6", "mujoco": "4.2.0", "gone": "1.0"}
    new = {"numpy": "2.5.0", "mujoco": "4.2.0", "fresh": "0.1"}
    assert check.lock_diff(old, new) == [
        "  fresh: (absent) -> 0.1",
        "  gone: 1.0 -> (removed)",
        "  numpy: 2.4.6 -> 2.5.0",
    ]
    assert check.lock_diff(old, old) == []
    lines = check.compare({"a": 1.0, "b": 2.0}, {"a": 1.0, "b": 2.5})
    assert lines == ["  a: 1.0 -> 1.0", "* b: 2.0 -> 2.5"]
    assert check.read_lock(REPO / "requirements.lock")["mujoco"] == "4.2.0"


def test_pip_sources_become_uv_options_once_each():
    uv_options = load_script("pip_sources").uv_options
    listed = (
        ":env:.find-links='/opt/wheels'\n"
        "global.cert='/etc/ssl/certs/ca-certificates.crt'\n"
        "global.extra-index-url='file:///a/simple file:///b/simple'\n"
        "global.find-links='/opt/wheels'\n"
    )
    assert uv_options(listed) == [
        "--find-links", "/opt/wheels",
        "--extra-index-url", "file:///a/simple",
        "--extra-index-url", "file:///b/simple",
        "--index-strategy", "unsafe-best-match",
    ]  # fmt: skip
    assert uv_options("global.cert='/x'\n") == []  # nothing configured: uv's PyPI default


# --- requirements-bench.lock: the bench extra, on top of the main lock --------------------


def test_the_bench_lock_is_pinned_with_hashes_and_made_from_the_bench_extra():
    pinned_lines = re.findall(r"^[A-Za-z0-9][A-Za-z0-9._-]*==", BENCH_TEXT, re.M)
    assert len(BENCH) == len(pinned_lines) > 10
    assert all(n >= 1 for _, n in BENCH.values())
    assert not re.search(r"^[A-Za-z0-9][A-Za-z0-9._-]*(>=|<|~=|@)", BENCH_TEXT, re.M)
    # the Makefile's command: the bench extra, held to the main lock's versions
    assert "--extra=bench" in BENCH_TEXT and "--constraint=requirements.lock" in BENCH_TEXT


@pytest.mark.parametrize(
    "req", [Requirement(r) for r in PYPROJECT["project"]["optional-dependencies"]["bench"]], ids=str
)
def test_each_bench_dependency_is_locked_inside_its_range(req):
    name = canonicalize_name(req.name)
    assert name in BENCH, f"{req} is in the bench extra but not in requirements-bench.lock"
    assert req.specifier.contains(BENCH[name][0], prereleases=True), (
        f"{BENCH[name][0]} not in {req}"
    )


def disagreements(main: dict, bench: dict) -> dict[str, tuple[str, str]]:
    """``{name: (main version, bench version)}`` of the packages the locks pin apart."""
    shared = set(main) & set(bench)
    return {n: (str(main[n][0]), str(bench[n][0])) for n in shared if main[n][0] != bench[n][0]}


def test_the_two_locks_agree_on_every_package_they_share():
    assert {"torch", "numpy", "gymnasium"} <= set(LOCK) & set(BENCH)  # what SB3, SBX build on
    differ = disagreements(LOCK, BENCH)
    assert not differ, f"installing the bench lock would move (main, bench): {differ}"
    assert BENCH["torch"][0] == Version("2.13.0+cpu")
    assert not any(n.startswith(("nvidia-", "jax-cuda")) for n in BENCH)  # CPU wheels only


def test_the_agreement_check_catches_a_bench_lock_that_moves_a_package():
    moved = parse_lock(BENCH_TEXT.replace("torch==2.13.0+cpu", "torch==2.13.1+cpu"))
    assert disagreements(LOCK, moved) == {"torch": ("2.13.0+cpu", "2.13.1+cpu")}


def test_the_installed_bench_packages_are_the_bench_lock():
    """After `make setup-bench`: what it installed is exactly requirements-bench.lock."""
    try:
        metadata.version("stable-baselines3")
    except metadata.PackageNotFoundError:
        pytest.skip("the bench extra is not installed (make setup-bench)")
    wrong = _drift(BENCH)
    assert not wrong, f"installed differs from requirements-bench.lock (locked, installed): {wrong}"

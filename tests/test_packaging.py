"""models/ must resolve from a built wheel, not only from the source tree."""

from __future__ import annotations

import ast
import importlib.metadata
import os
import shutil
import subprocess
import sys
import tomllib
import venv
import zipfile

import pytest
from packaging.utils import canonicalize_name

from tests.conftest import REPO

_PROBE = """
import pathlib, sys, mujoco, sim, sim.core.paths
root = pathlib.Path(sys.argv[1]).resolve()
assert pathlib.Path(sim.__file__).resolve().is_relative_to(root), sim.__file__
models = sim.core.paths.models_dir()
assert models.is_relative_to(root), models
scenes = sorted(models.glob("*/scene.xml"))
for scene in scenes:
    mujoco.MjModel.from_xml_path(str(scene))
print(len(scenes), models)
"""


#: what the wheel is built from; copied, so that no stale build/ folder of the checkout can
#: add a file the configuration would not
_SOURCES = ("pyproject.toml", "README.md", "models", "sim", "learning", "planners", "mjpath")
_SOURCE_ROOTS = ("sim", "learning", "planners", "mjpath")


def _build_wheel(out_dir, source=REPO) -> str:
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            str(source),
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            str(out_dir),
        ],
        check=True,
        capture_output=True,
        timeout=300,
    )
    (wheel,) = out_dir.glob("mjpath-*.whl")
    return str(wheel)


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> str:
    """One wheel for the module's fast tests, built from a clean copy of the sources."""
    src = tmp_path_factory.mktemp("src")
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    for name in _SOURCES:
        if (REPO / name).is_dir():
            shutil.copytree(REPO / name, src / name, symlinks=True, ignore=ignore)
        else:
            shutil.copy2(REPO / name, src / name)
    return _build_wheel(tmp_path_factory.mktemp("dist"), src)


def test_wheel_holds_every_package_and_model(wheel):
    # packages are found, not listed: one missing from the wheel would import in the
    # checkout and fail only once installed
    names = set(zipfile.ZipFile(wheel).namelist())
    packages = sorted(
        init.parent.relative_to(REPO).as_posix()
        for root in _SOURCE_ROOTS
        for init in (REPO / root).rglob("__init__.py")
    )
    assert len(packages) > 20 and "learning/imitation/uav" in packages
    missing = [p for p in packages if f"{p}/__init__.py" not in names]
    assert not missing, f"packages left out of the wheel: {missing}"
    modules = sorted(
        p.relative_to(REPO).as_posix()
        for root in _SOURCE_ROOTS
        for p in (REPO / root).rglob("*.py")
    )
    left_out = [m for m in modules if m not in names]
    assert not left_out, f"modules left out of the wheel: {left_out}"
    models = sorted(
        p.relative_to(REPO / "models").as_posix() for p in (REPO / "models").rglob("*.xml")
    )
    assert len(models) >= 10
    missing = [m for m in models if f"sim/models/{m}" not in names]
    assert not missing, f"models left out of the wheel (as sim/models/...): {missing}"
    assert not [n for n in names if n.startswith(("tests/", "scripts/", "models/"))]


def test_wheel_ships_models_that_load(tmp_path, wheel):
    site = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(site)
    result = subprocess.run(
        [sys.executable, "-c", _PROBE, str(site)],
        cwd=tmp_path,  # nowhere near the source tree
        env={**os.environ, "PYTHONPATH": str(site)},
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stderr
    count = int(result.stdout.split()[0])
    assert count == len(list((REPO / "models").glob("*/scene.xml"))) >= 1


@pytest.mark.slow
def test_wheel_installs_into_a_fresh_venv(tmp_path):
    wheel = _build_wheel(tmp_path / "dist")
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True)
    python = env_dir / "bin" / "python"
    subprocess.run(
        [str(python), "-m", "pip", "install", "-q", "torch==2.13.0", wheel],
        check=True,
        timeout=1200,
    )
    site = subprocess.run(
        [str(python), "-c", "import sim, pathlib; print(pathlib.Path(sim.__file__).parents[1])"],
        capture_output=True,
        text=True,
        check=True,
        cwd=tmp_path,
    ).stdout.strip()
    result = subprocess.run(
        [str(python), "-c", _PROBE, site], capture_output=True, text=True, cwd=tmp_path
    )
    assert result.returncode == 0, result.stderr


def _declared() -> dict[str, list[str]]:
    """Normalised distribution name -> its requirement strings, runtime and extras."""
    from packaging.requirements import Requirement

    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    reqs = list(project["dependencies"])
    for extra in project.get("optional-dependencies", {}).values():
        reqs += extra
    out: dict[str, list[str]] = {}
    for text in reqs:
        out.setdefault(canonicalize_name(Requirement(text).name), []).append(text)
    return out


def _imported_top_level(roots: list[str]) -> set[str]:
    names = set()
    for root in roots:
        for path in (REPO / root).rglob("*.py"):
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, ast.Import):
                    names |= {a.name.split(".")[0] for a in node.names}
                elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                    names.add(node.module.split(".")[0])
    local = {"sim", "learning", "planners", "mjpath", "tests", "benchmarks"}
    local |= {p.stem for p in (REPO / "scripts").glob("*.py")}  # scripts import each other
    return names - local - set(sys.stdlib_module_names)


#: import names unlike their distribution's, for when that distribution is not installed
#: (the bench extra, without `make setup-bench`); installed ones are looked up
_NOT_INSTALLED = {"sbx": "sbx-rl"}


def test_every_imported_distribution_is_declared():
    # a past bug: sim/render/frames.py imported PIL while pyproject.toml did not declare Pillow
    declared = _declared()
    owners = importlib.metadata.packages_distributions()
    missing = {}
    for module in sorted(_imported_top_level(["sim", "learning", "planners", "mjpath", "scripts"])):
        dists = {
            canonicalize_name(d) for d in owners.get(module, [_NOT_INSTALLED.get(module, module)])
        }
        if not dists & declared.keys():
            missing[module] = sorted(dists)
    assert not missing, f"imported but not declared in pyproject.toml: {missing}"
    assert "pillow" in declared


def test_installed_versions_are_inside_the_declared_ranges():
    # the torch range is the tested one (learning/dqn/td_step.py's private kernels)
    from packaging.requirements import Requirement

    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    for text in project["dependencies"]:
        req = Requirement(text)
        version = importlib.metadata.version(req.name)
        assert req.specifier.contains(version, prereleases=True), f"{req.name} {version} vs {text}"
    torch_req = next(Requirement(t) for t in project["dependencies"] if t.startswith("torch"))
    assert not torch_req.specifier.contains("2.14.0"), "state the tested torch range"

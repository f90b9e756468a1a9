"""models/ must resolve from a built wheel, not only from the source tree."""

from __future__ import annotations

import os
import subprocess
import sys
import venv
import zipfile

import pytest

from tests.conftest import REPO

_PROBE = """
import pathlib, sys, mujoco, sim, sim.paths
root = pathlib.Path(sys.argv[1]).resolve()
assert pathlib.Path(sim.__file__).resolve().is_relative_to(root), sim.__file__
models = sim.paths.models_dir()
assert models.is_relative_to(root), models
scenes = sorted(models.glob("*/scene.xml"))
for scene in scenes:
    mujoco.MjModel.from_xml_path(str(scene))
print(len(scenes), models)
"""


def _build_wheel(out_dir) -> str:
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            str(REPO),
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


def test_wheel_ships_models_that_load(tmp_path):
    wheel = _build_wheel(tmp_path / "dist")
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

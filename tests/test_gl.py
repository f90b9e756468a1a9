"""MUJOCO_GL: an unknown value or an unusable GL is one line, exit 1, no traceback."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from sim.render import gl
from sim.render.gl import RenderError


def test_gl_problem_matches_mujocos_own_check():
    for value in ("egl", "OSMesa ", "", "glfw", "disable", "1"):
        assert gl.gl_problem({"MUJOCO_GL": value}, "Linux") is None
    assert gl.gl_problem({}, "Linux") is None
    assert gl.gl_problem({"MUJOCO_GL": "wgl"}, "Windows") is None
    message = gl.gl_problem({"MUJOCO_GL": "bogus"}, "Linux")
    assert message.startswith("MUJOCO_GL='bogus': not a GL backend")
    assert "egl, osmesa, glx, glfw" in message and "\n" not in message
    assert gl.gl_problem({"MUJOCO_GL": "wgl"}, "Linux") is not None


def test_every_value_mujoco_rejects_is_caught_first():
    # a value gl_problem lets through must import mujoco; one it rejects must not
    for value, accepted in (("osmesa", True), ("bogus", False), ("eg l", False)):
        env = {**os.environ, "MUJOCO_GL": value}
        probe = subprocess.run(
            [sys.executable, "-c", "import mujoco"],
            env=env,
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert (probe.returncode == 0) == accepted, probe.stderr[-300:]
        assert (gl.gl_problem(env) is None) == accepted


@pytest.mark.parametrize(
    "argv",
    [
        ["render", "--scene", "s.json", "--path", "p.json", "--out", "v.mp4"],
        ["scene", "validate", "s.json"],
        ["plan", "--scene", "s.json", "--planner", "astar", "--out", "p.json"],
    ],
)
def test_issue_repro_unknown_mujoco_gl_is_one_line_exit_1(argv, tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "mjpath", *argv],
        env={**os.environ, "MUJOCO_GL": "bogus"},
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 1
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("error: MUJOCO_GL='bogus': not a GL backend")
    assert "egl, osmesa" in lines[0]
    assert not list(tmp_path.iterdir())  # no output file


def test_unusable_gl_names_each_backend_tried_on_one_line(monkeypatch):
    class Broken:
        def __init__(self, name):
            self.name = name

        def GLContext(self, width, height):
            raise OSError(f"cannot load lib{self.name}\nsecond line")

    monkeypatch.setattr(gl, "_working_backend", None)
    monkeypatch.setattr(gl.importlib, "import_module", lambda name: Broken(name.split(".")[-1]))
    monkeypatch.setenv("MUJOCO_GL", "osmesa")
    with pytest.raises(RenderError) as err:
        gl.gl_context(16, 16)
    message = str(err.value)
    assert "\n" not in message
    assert message.startswith("MUJOCO_GL='osmesa': no OpenGL context")
    assert "osmesa: OSError: cannot load libosmesa second line; egl: OSError" in message

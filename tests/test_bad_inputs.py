"""Every CLI on bad input: exit non-zero, one line on stderr naming the field or file,
no traceback, no output file, an answer within seconds.

Each case runs ``mjpath <verb> ...`` in process (``mjpath.cli.main``) with a fresh
output path; a few run as subprocesses where the environment itself is the bad
input. The malicious checkpoints carry a pickle payload that would create a
marker file: the marker must never appear.
"""

from __future__ import annotations

import dataclasses
import json
import os
import pickle
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch

from mjpath.cli import main as mjpath

SECONDS = 10.0  #: an answer within this, on a loaded 2-core machine


class _Payload:
    """Unpickling it runs ``touch MARKER``: what a hostile checkpoint would do."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, Path]:
    """Good inputs to spoil: a D4 scene, its A* path, a D1 DQN checkpoint and run."""
    from learning.dqn.presets import get_preset
    from learning.dqn.train import train

    d = tmp_path_factory.mktemp("good")
    assert (
        mjpath(["scene", "random", "--layout", "d4", "--seed", "0", "--out", str(d / "s.json")])
        == 0
    )
    assert (
        mjpath(["scene", "random", "--layout", "d4", "--seed", "1", "--out", str(d / "s1.json")])
        == 0
    )
    assert (
        mjpath(
            ["plan", "--scene", str(d / "s.json"), "--planner", "astar", "--out", str(d / "p.json")]
        )
        == 0
    )
    cfg = dataclasses.replace(get_preset("best-d1").config, total_steps=300, learning_starts=100,
                              checkpoint_interval=300, hidden=(8,), buffer_size=1000, batch_size=8)  # fmt: skip
    train(cfg, d / "run")
    return {"scene": d / "s.json", "other_scene": d / "s1.json", "path": d / "p.json",
            "ckpt": d / "run" / "checkpoint.safetensors", "run": d / "run",
            **_arm_files(d)}  # fmt: skip


def _arm_files(d: Path) -> dict[str, Path]:
    """An arm scene (the golden's hand case) and a joint path file on it."""
    from planners.base import PlanResult
    from sim.arm.scene import save_arm_scene
    from sim.core.pathfile import path_file
    from sim.io.atomic import write_json_atomic
    from tests.golden_cases import arm_hand_case

    scene, q_path = arm_hand_case()
    save_arm_scene(scene, d / "arm.json")
    result = PlanResult(q_path, True, 1.0, 0, 0.0, "hand")
    write_json_atomic(d / "arm_p.json", path_file(scene, result))
    return {"arm_scene": d / "arm.json", "arm_path": d / "arm_p.json"}


def _write(tmp: Path, name: str, content: bytes | str | object) -> Path:
    path = tmp / name
    if isinstance(content, bytes):
        path.write_bytes(content)
    elif isinstance(content, str):
        path.write_text(content)
    else:
        path.write_text(json.dumps(content))
    return path


def _scene(files, **changes) -> dict:
    raw = json.loads(files["scene"].read_text())
    raw.update(changes)
    return raw


def _path(files, **changes) -> dict:
    raw = json.loads(files["path"].read_text())
    raw.update(changes)
    return raw


def _truncated(path: Path) -> bytes:
    data = path.read_bytes()
    return data[: len(data) // 2]


def _pickle_checkpoint(tmp: Path, marker: Path) -> bytes:
    target = tmp / "evil.bin"
    torch.save({"format": "mjpath-dqn-v2", "x": _Payload(marker)}, target)
    return target.read_bytes()


# (id, argv template, {name: content}, the word the one line must contain)
# In argv, "{name}" is a file made from the content, "{out}" the output path,
# "{scene}", "{path}", "{ckpt}", "{other_scene}", "{run}" the good inputs.
CASES = [
    ("scene-empty", ["scene", "validate", "{bad}"], {"bad": b""}, "bad"),
    ("scene-truncated", ["scene", "validate", "{bad}"], {"bad": "trunc:scene"}, "bad"),
    ("scene-random-bytes", ["scene", "validate", "{bad}"], {"bad": os.urandom(256)}, "bad"),
    (
        "scene-nan",
        ["scene", "validate", "{bad}"],
        {"bad": "scene:workspace=[NaN, 3, 3]"},
        "workspace",
    ),
    (
        "scene-huge",
        ["scene", "validate", "{bad}"],
        {"bad": "scene:workspace=[1e6, 1e6, 1e6]"},
        "workspace",
    ),
    (
        "scene-wrong-type",
        ["scene", "validate", "{bad}"],
        {"bad": 'scene:workspace="abc"'},
        "workspace",
    ),
    (
        "scene-obstacles-type",
        ["scene", "info", "{bad}"],
        {"bad": 'scene:obstacles={"a": 1}'},
        "obstacles",
    ),
    ("scene-missing", ["scene", "validate", "{missing}"], {}, "missing"),
    (
        "scene-random-unwritable",
        ["scene", "random", "--layout", "d4", "--seed", "0", "--out", "{nodir}/s.json"],
        {},
        "afile",
    ),
    (
        "scene-bad-layout",
        ["scene", "random", "--layout", "bogus", "--seed", "0", "--out", "{out}"],
        {},
        "layout",
    ),
    (
        "plan-truncated-scene",
        ["plan", "--scene", "{bad}", "--planner", "astar", "--out", "{out}"],
        {"bad": "trunc:scene"},
        "bad",
    ),
    (
        "plan-bad-planner",
        ["plan", "--scene", "{scene}", "--planner", "bogus", "--out", "{out}"],
        {},
        "planner",
    ),
    (
        "plan-start-in-box",
        ["plan", "--scene", "{bad}", "--planner", "astar", "--out", "{out}"],
        {"bad": 'scene:start="in_obstacle"'},
        "start",
    ),
    (
        "plan-unwritable",
        ["plan", "--scene", "{scene}", "--planner", "astar", "--out", "{nodir}/p.json"],
        {},
        "afile",
    ),
    (
        "replay-truncated-path",
        ["replay", "--scene", "{scene}", "--path", "{bad}", "--json", "{out}"],
        {"bad": "trunc:path"},
        "bad",
    ),
    (
        "replay-other-scene",
        ["replay", "--scene", "{other_scene}", "--path", "{path}", "--json", "{out}"],
        {},
        "scene",
    ),
    (
        "replay-nan-waypoint",
        ["replay", "--scene", "{scene}", "--path", "{bad}", "--json", "{out}"],
        {"bad": "path:nan"},
        "waypoints",
    ),
    (
        "replay-waypoints-type",
        ["replay", "--scene", "{scene}", "--path", "{bad}", "--json", "{out}"],
        {"bad": 'path:waypoints="x"'},
        "waypoints",
    ),
    (
        "replay-path-is-a-scene",
        ["replay", "--scene", "{scene}", "--path", "{scene}", "--json", "{out}"],
        {},
        "s.json",
    ),
    (
        "render-random-ckpt",
        ["render", "--checkpoint", "{bad}", "--out", "{out}"],
        {"bad": os.urandom(512)},
        "bad",
    ),
    (
        "render-malicious-ckpt",
        ["render", "--checkpoint", "{bad}", "--out", "{out}"],
        {"bad": "evil"},
        "bad",
    ),
    (
        "render-huge-width",
        ["render", "--scene", "{scene}", "--path", "{path}", "--width", "100000", "--out", "{out}"],
        {},
        "width",
    ),
    (
        "render-unwritable",
        ["render", "--scene", "{scene}", "--path", "{path}", "--out", "{nodir}/v.mp4"],
        {},
        "afile",
    ),
    ("train-bad-preset", ["train", "--preset", "bogus", "--out", "{out}"], {}, "preset"),
    (
        "train-bad-set",
        ["train", "--preset", "best-d1", "--set", "learning_rate=abc", "--out", "{out}"],
        {},
        "learning_rate",
    ),
    (
        "train-negative-expert-weight",
        ["train", "--preset", "best-d4", "--set", "expert_margin_weight=-1", "--out", "{out}"],
        {},
        "expert_margin_weight",
    ),
    (
        "train-negative-steps",
        ["train", "--preset", "best-d1", "--steps", "-5", "--out", "{out}"],
        {},
        "steps",
    ),
    (
        "train-resume-nothing",
        ["train", "--preset", "best-d1", "--resume", "--out", "{out}"],
        {},
        "resume",
    ),
    (
        "train-resume-malicious",
        ["train", "--preset", "best-d1", "--resume", "--out", "{evilrun}"],
        {},
        "resume",
    ),
    (
        "evaluate-truncated-ckpt",
        ["evaluate", "--checkpoint", "{bad}", "--trials", "2", "--json", "{out}"],
        {"bad": "trunc:ckpt"},
        "bad",
    ),
    (
        "evaluate-other-env",
        [
            "evaluate",
            "--checkpoint",
            "{ckpt}",
            "--env",
            "mjpath/UavGrid-D4-v0",
            "--trials",
            "2",
            "--json",
            "{out}",
        ],
        {},
        "obs_dim",
    ),
    (
        "evaluate-huge-trials",
        ["evaluate", "--checkpoint", "{ckpt}", "--trials", "1000000000", "--json", "{out}"],
        {},
        "trials",
    ),
    (
        "evaluate-malicious-ckpt",
        ["evaluate", "--checkpoint", "{bad}", "--trials", "2", "--json", "{out}"],
        {"bad": "evil"},
        "bad",
    ),
    (
        "evaluate-pickle-ckpt",
        ["evaluate", "--checkpoint", "{bad}", "--trials", "2", "--json", "{out}"],
        {"bad": "evilpickle"},
        "bad",
    ),
    (
        "evaluate-unwritable-json",
        ["evaluate", "--checkpoint", "{ckpt}", "--trials", "2", "--json", "{nodir}/e.json"],
        {},
        "afile",
    ),
    (
        "movingai-missing-map",
        ["movingai", "--map", "{missing}", "--scen", "{missing}", "--json", "{out}"],
        {},
        "missing",
    ),
    (
        "movingai-garbage-map",
        ["movingai", "--map", "{bad}", "--scen", "{bad}", "--json", "{out}"],
        {"bad": os.urandom(300)},
        "bad",
    ),
    (
        "movingai-huge-map",
        ["movingai", "--map", "{bad}", "--scen", "{bad}", "--json", "{out}"],
        {"bad": "type octile\nheight 100000\nwidth 100000\nmap\n"},
        "100000",
    ),
    (
        "imitate-random-ckpt",
        [
            "train",
            "--env",
            "mjpath/GridNav-v0",
            "--algo",
            "bc",
            "--checkpoint",
            "{bad}",
            "--eval-maps",
            "2",
            "--out",
            "{out}",
        ],
        {"bad": os.urandom(64)},
        "bad",
    ),
    (
        "imitate-uav-dqn-ckpt",
        [
            "train",
            "--env",
            "mjpath/UavSensor-v0",
            "--algo",
            "bc",
            "--checkpoint",
            "{ckpt}",
            "--eval-trials",
            "2",
            "--out",
            "{out}",
        ],
        {},
        "checkpoint",
    ),
    ("reproduce-bad-experiment", ["reproduce", "--only", "ZZ", "--runs", "{out}"], {}, "only"),
    (
        "reproduce-huge-trials",
        ["reproduce", "--trials", "1000000000", "--runs", "{out}"],
        {},
        "trials",
    ),
    ("convert-without-trust", ["convert", "{bad}", "{out}"], {"bad": "evil"}, "trust"),
    # sweeps and searches: refused before Ray starts or any cell trains
    (
        "sweep-unknown-preset",
        ["sweep", "--grid", "{bad}", "--runs", "{out}"],
        {"bad": '{"presets": ["best-zz"]}'},
        "best-zz",
    ),
    (
        "sweep-unknown-field",
        ["sweep", "--grid", "{bad}", "--runs", "{out}"],
        {"bad": '{"presets": ["best-d1"], "variants": [{"learning_rat": 0.1}]}'},
        "learning_rat",
    ),
    (
        "sweep-unknown-env",
        ["sweep", "--grid", "{bad}", "--runs", "{out}"],
        {"bad": '{"presets": ["best-d1"], "variants": [{"env_id": "mjpath/Nope-v0"}]}'},
        "Nope",
    ),
    (
        "sweep-random-bytes",
        ["sweep", "--grid", "{bad}", "--runs", "{out}"],
        {"bad": os.urandom(64)},
        "bad",
    ),
    (
        "train-pqn-impossible-gamma",
        ["train", "--algo", "pqn", "--preset", "pqn-d1", "--set", "gamma=2", "--out", "{out}"],
        {},
        "gamma",
    ),
    (
        "train-pqn-resume-of-a-dqn-run",
        ["train", "--algo", "pqn", "--resume", "--out", "{run}"],
        {},
        "not a PQN run",
    ),
    (
        "train-pqn-module-env",
        ["train", "--algo", "pqn", "--env", "this:Zen-v0", "--out", "{out}"],
        {},
        "--env",
    ),
    (
        "sweep-module-env-id",
        ["sweep", "--grid", "{bad}", "--runs", "{out}"],
        {"bad": '{"presets": ["best-d1"], "variants": [{"env_id": "this:Zen-v0"}]}'},
        "env_id",
    ),
    (
        "sweep-too-many-seeds",
        ["sweep", "--grid", "{bad}", "--runs", "{out}"],
        {"bad": json.dumps({"presets": ["best-d1"], "seeds": list(range(5000))})},
        "seeds",
    ),
    (
        "sweep-too-many-cells",
        ["sweep", "--grid", "{bad}", "--runs", "{out}"],
        {"bad": json.dumps({"presets": ["best-d1", "best-d2"], "seeds": list(range(600))})},
        "cells",
    ),
    (
        "sweep-trials-over-limit",
        ["sweep", "--grid", "{bad}", "--runs", "{out}"],
        {"bad": '{"presets": ["best-d1"], "trials": 10000000}'},
        "trials",
    ),
    (
        "sweep-grid-file-too-large",
        ["sweep", "--grid", "{bad}", "--runs", "{out}"],
        {"bad": json.dumps({"presets": ["best-d1"], "seeds": list(range(10**6))})},
        "grid file",
    ),
    (
        "tune-too-many-choices",
        ["tune", "--preset", "best-d1", "--space", "{bad}", "--out", "{out}"],
        {"bad": json.dumps({"batch_size": {"choice": list(range(1, 5000))}})},
        "batch_size",
    ),
    (
        "tune-module-env-id",
        ["tune", "--preset", "best-d1", "--space", "{bad}", "--out", "{out}"],
        {"bad": '{"env_id": {"choice": ["this:Zen-v0"]}}'},
        "env_id",
    ),
    (
        "tune-too-many-samples",
        [
            "tune",
            "--preset",
            "best-d1",
            "--space",
            "{bad}",
            "--samples",
            "100000",
            "--out",
            "{out}",
        ],
        {"bad": '{"gamma": {"uniform": [0.9, 0.99]}}'},
        "samples",
    ),
    (
        "train-preset-file-module-env-id",
        ["train", "--preset-file", "{bad}", "--out", "{out}"],
        {"bad": '{"format": "mjpath-preset-v1", "config": {"env_id": "this:Zen-v0"}}'},
        "env_id",
    ),
    (
        "evaluate-module-env-flag",
        ["evaluate", "--planner", "astar", "--env", "this:Zen-v0", "--json", "{out}"],
        {},
        "--env",
    ),
    (
        "tune-unknown-kind",
        ["tune", "--preset", "best-d1", "--space", "{bad}", "--out", "{out}"],
        {"bad": '{"gamma": {"normal": [0, 1]}}'},
        "gamma",
    ),
    (
        "tune-impossible-value",
        ["tune", "--preset", "best-d1", "--space", "{bad}", "--out", "{out}"],
        {"bad": '{"tau": {"uniform": [0.5, 2.0]}}'},
        "tau",
    ),
    (
        "train-bad-preset-file",
        ["train", "--preset-file", "{bad}", "--out", "{out}"],
        {"bad": '{"format": "mjpath-preset-v1", "config": {"gamma": "high"}}'},
        "gamma",
    ),
    ("unknown-verb", ["fly"], {}, "fly"),
    ("report-not-a-folder", ["report", "{missing}"], {}, "not a folder"),
    (
        "results-arm-bad-planner",
        ["results", "arm", "--planners", "astar", "--json", "{out}"],
        {},
        "--planners",
    ),
    (
        "results-arm-zero-scenes",
        ["results", "arm", "--scenes", "0", "--json", "{out}"],
        {},
        "scenes",
    ),
    (
        "results-quadrotor-no-checkpoint",
        ["results", "quadrotor", "--out", "{out}"],
        {},
        "--checkpoint",
    ),
    (
        "results-cubli-dqn-of-d1",
        ["results", "cubli", "--checkpoint", "{ckpt}", "--json", "{out}"],
        {},
        "not mjpath/Cubli-v0",
    ),
    ("report-bad-page-name", ["report", "{run}", "--name", "page.txt"], {}, "name"),
]

# -- the arm among boxes: "{arm_scene}", "{arm_path}"; "armscene:k=v" / "armpath:k=v" edit them
ARM_CASES = [
    (
        "arm-uav-path-on-arm-scene",
        ["replay", "--scene", "{arm_scene}", "--path", "{path}", "--json", "{out}"],
        {},
        "robot",
    ),
    (
        "arm-arm-path-on-uav-scene",
        ["replay", "--scene", "{scene}", "--path", "{arm_path}", "--json", "{out}"],
        {},
        "robot",
    ),
    (
        "arm-path-joint-outside-limit",
        ["replay", "--scene", "{arm_scene}", "--path", "{bad}", "--json", "{out}"],
        {"bad": "armpath:waypoints=[[0.0, 0.6, 1.2], [0.0, 3.0, 0.0]]"},
        "shoulder limit",
    ),
    (
        "arm-start-outside-limit",
        ["scene", "validate", "{bad}"],
        {"bad": "armscene:start_q=[0.0, 0.6, 2.7]"},
        "start_q[2]",
    ),
    (
        "arm-target-out-of-reach",
        ["plan", "--scene", "{bad}", "--planner", "lattice", "--out", "{out}"],
        {"bad": "armscene:target=[1.5, 0.0, 0.4]"},
        "target",
    ),
    (
        "arm-target-unreachable-ik",
        ["plan", "--scene", "{bad}", "--planner", "rrt_connect", "--out", "{out}"],
        {"bad": "armscene:target=[0.0, 0.0, -0.2]"},
        "target",
    ),
    (
        "arm-uav-planner",
        ["plan", "--scene", "{arm_scene}", "--planner", "astar", "--out", "{out}"],
        {},
        "planner",
    ),
    (
        "arm-cylinder",
        ["scene", "info", "{bad}"],
        {
            "bad": 'armscene:obstacles=[{"type": "cylinder", "center": [0.3, 0, 0.3], "radius": 0.1, "height": 0.2}]'
        },
        "obstacles[0].type",
    ),
    (
        "arm-compare-uav-checkpoint",
        ["render", "--scene", "{arm_scene}", "--compare", "dqn:{ckpt}", "--out", "{out}"],
        {},
        "not an arm env",
    ),
    (
        "arm-random-negative-boxes",
        [
            "scene",
            "random",
            "--layout",
            "arm-boxes",
            "--seed",
            "0",
            "--boxes",
            "-1",
            "--out",
            "{out}",
        ],
        {},
        "boxes",
    ),
]
CASES += ARM_CASES


def _materialise(tmp: Path, files: dict[str, Path], spec: str | bytes, marker: Path) -> bytes | str:
    """The bad file's bytes from its short description in CASES."""
    if isinstance(spec, bytes):
        return spec
    if spec == "evil":
        return pickle.dumps(_Payload(marker), protocol=2)
    if spec == "evilpickle":
        return _pickle_checkpoint(tmp, marker)
    if spec.startswith("trunc:"):
        return _truncated(files[spec[6:]])
    if spec.startswith("scene:"):
        key, value = spec[6:].split("=", 1)
        raw = _scene(files)
        if value == '"in_obstacle"':  # a box around the start
            _, y, z = raw["start"]
            box = {"type": "box", "center": [0.2, y, z], "size": [0.4, 0.4, 0.4]}
            return json.dumps({**raw, "obstacles": [*raw["obstacles"], box]})
        text = json.dumps(raw)
        return text.replace(json.dumps({key: raw[key]})[1:-1], f'"{key}": {value}')
    if spec == "path:nan":
        raw = _path(files)
        raw["waypoints"][1][0] = float("nan")
        return json.dumps(raw)
    if spec.startswith(("armscene:", "armpath:")):
        kind, rest = spec.split(":", 1)
        key, value = rest.split("=", 1)
        raw = json.loads(files["arm_scene" if kind == "armscene" else "arm_path"].read_text())
        return json.dumps({**raw, key: json.loads(value)})
    if spec.startswith("path:"):
        key, value = spec[5:].split("=", 1)
        return json.dumps({**_path(files), key: json.loads(value)})
    return spec


@pytest.mark.parametrize(
    ("argv", "contents", "word"), [c[1:] for c in CASES], ids=[c[0] for c in CASES]
)
def test_bad_input_is_one_line_nonzero_no_traceback_no_output(
    argv, contents, word, files, tmp_path, capsys
):
    marker = tmp_path / "MARKER"
    out = tmp_path / "out"
    names = {k: str(v) for k, v in files.items()}
    afile = (
        tmp_path / "afile"
    )  # "{nodir}/x" is a path under a regular file: unwritable, even for root
    afile.write_text("")
    names.update(out=str(out), missing=str(tmp_path / "missing"), nodir=str(afile))
    evilrun = tmp_path / "evilrun"
    evilrun.mkdir()
    (evilrun / "resume.safetensors").write_bytes(pickle.dumps(_Payload(marker), protocol=2))
    names["evilrun"] = str(evilrun)
    for name, spec in contents.items():
        data = _materialise(tmp_path, files, spec, marker)
        path = tmp_path / name
        path.write_bytes(data if isinstance(data, bytes) else data.encode())
        names[name] = str(path)
    args = [a.format(**names) for a in argv]
    before = {p for p in tmp_path.rglob("*")}
    t0 = time.perf_counter()
    try:
        code = mjpath(args)
    except SystemExit as exc:  # argparse
        code = exc.code
    seconds = time.perf_counter() - t0
    err = capsys.readouterr().err
    lines = [x for x in err.splitlines() if x.strip()]
    assert code not in (0, None), f"exit {code} for {args}"
    assert len(lines) == 1, f"stderr should be one line, got {lines}"
    assert "Traceback" not in err
    assert word in lines[0], f"{word!r} not named in {lines[0]!r}"
    assert not marker.exists(), "a checkpoint ran code"
    assert {p for p in tmp_path.rglob("*")} <= before, "an output file was written"
    assert not out.exists() and afile.read_text() == ""
    assert seconds < SECONDS, f"took {seconds:.1f} s"


@pytest.mark.parametrize(
    ("env", "argv", "word"),
    [
        (
            {"MUJOCO_GL": "bogus"},
            ["render", "--scene", "{scene}", "--path", "{path}", "--out", "{out}"],
            "MUJOCO_GL",
        ),
        (
            {"MJPATH_MAX_TORCH_THREADS": "many"},
            ["train", "--preset", "best-d1", "--steps", "200", "--out", "{out}"],
            "MJPATH_MAX_TORCH_THREADS",
        ),
        (
            {"MJPATH_MAX_TORCH_THREADS": "0"},
            ["train", "--preset", "best-d1", "--steps", "200", "--out", "{out}"],
            "MJPATH_MAX_TORCH_THREADS",
        ),
    ],
    ids=["mujoco-gl-bogus", "torch-threads-word", "torch-threads-zero"],
)
def test_bad_environment_variables(env, argv, word, files, tmp_path):
    out = tmp_path / "out"
    args = [a.format(**{k: str(v) for k, v in files.items()}, out=str(out)) for a in argv]
    proc = subprocess.run([sys.executable, "-m", "mjpath", *args], env={**os.environ, **env}, cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)  # fmt: skip
    lines = [x for x in proc.stderr.splitlines() if x.strip()]
    assert proc.returncode == 1 and len(lines) == 1 and word in lines[0], proc.stderr
    assert not out.exists()


def test_the_cases_cover_every_cli():
    verbs = {c[1][0] for c in CASES}
    assert {"scene", "plan", "replay", "render", "train", "evaluate", "movingai",
            "reproduce", "convert", "sweep", "tune", "report", "results"} <= verbs  # fmt: skip
    assert len(CASES) >= 30

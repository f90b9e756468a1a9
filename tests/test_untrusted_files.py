"""A file never names code: env ids read from files are checked before anything is imported.

gymnasium reads ``module:Env-v0`` as "import ``module``, then look ``Env-v0`` up", so an
env id in a checkpoint header, a preset file, a grid, a search space or a run's
config.json could run a ``module.py`` that sits on ``sys.path`` (the working directory,
for ``python -m mjpath``). Each case puts such a module there, one that would create a
marker file, and asserts the marker never appears and ``sys.modules`` never saw it.
Also here: ``--resume`` refuses another run's folder, and a header fuzz test.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import resource
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from safetensors.numpy import save as save_arrays

from learning.experiments.checkpoint_file import (
    HEADER_KEY,
    CheckpointError,
    load_checkpoint,
    save_checkpoint,
)
from mjpath.cli import main as mjpath

EVIL = "evilmod_untrusted"  #: the module a hostile file names
REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> Path:
    """A real (tiny) D1 DQN run folder: config.json, checkpoint and resume state."""
    from learning.dqn.presets import get_preset
    from learning.dqn.train import train

    d = tmp_path_factory.mktemp("good") / "run"
    cfg = dataclasses.replace(get_preset("best-d1").config, total_steps=300, learning_starts=100,
                              checkpoint_interval=300, hidden=(8,), buffer_size=1000, batch_size=8)  # fmt: skip
    train(cfg, d)
    return d


@pytest.fixture
def evil_dir(tmp_path, monkeypatch) -> Path:
    """A folder on ``sys.path`` holding ``evilmod_untrusted.py``, which writes MARKER."""
    (tmp_path / f"{EVIL}.py").write_text(
        f"open({str(tmp_path / 'MARKER')!r}, 'w').write('code ran')\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.chdir(tmp_path)
    yield tmp_path
    sys.modules.pop(EVIL, None)


def _with_env_id(src: Path, dst: Path, env_id: str) -> Path:
    tree = load_checkpoint(src)
    save_checkpoint(dst, {**tree, "env_id": env_id})
    return dst


def _files(d: Path, run: Path, env_id: str) -> dict[str, Path]:
    """Every kind of settings file, each naming ``env_id``."""
    from learning.dqn.preset_file import write_preset_file
    from learning.dqn.presets import get_preset

    ckpt = _with_env_id(run / "checkpoint.safetensors", d / "evil.safetensors", env_id)
    write_preset_file(d / "preset.json", get_preset("best-d1"))
    raw = json.loads((d / "preset.json").read_text())
    raw["config"]["env_id"] = env_id
    (d / "preset.json").write_text(json.dumps(raw))
    grid = {"presets": ["best-d1"], "variants": [{"env_id": env_id}], "quick": True}
    (d / "grid.json").write_text(json.dumps(grid))
    (d / "space.json").write_text(json.dumps({"env_id": {"choice": [env_id]}}))
    resumed = d / "resumed"
    resumed.mkdir()
    config = json.loads((run / "config.json").read_text())
    (resumed / "config.json").write_text(json.dumps({**config, "env_id": env_id}))
    return {"ckpt": ckpt, "preset": d / "preset.json", "grid": d / "grid.json",
            "space": d / "space.json", "resumed": resumed}  # fmt: skip


VERBS = {
    "evaluate": ["evaluate", "--checkpoint", "{ckpt}", "--trials", "2", "--repeats", "1"],
    "render": ["render", "--checkpoint", "{ckpt}", "--out", "{d}/x.mp4"],
    "train-preset-file": ["train", "--preset-file", "{preset}", "--out", "{d}/t", "--no-progress"],
    "train-resume": ["train", "--resume", "--out", "{resumed}", "--no-progress"],
    "sweep": ["sweep", "--grid", "{grid}", "--runs", "{d}/s"],
    "tune": ["tune", "--preset", "best-d1", "--space", "{space}", "--out", "{d}/u"],
    "evaluate-env-flag": ["evaluate", "--planner", "astar", "--env", f"{EVIL}:Evil-v0"],
}


@pytest.mark.parametrize("verb", list(VERBS))
@pytest.mark.parametrize("module", [EVIL, "this"])
def test_an_env_id_from_a_file_imports_nothing(verb, module, run, evil_dir, capsys):
    names = {k: str(v) for k, v in _files(evil_dir, run, f"{module}:Evil-v0").items()}
    argv = [a.format(d=evil_dir, **names).replace(EVIL, module) for a in VERBS[verb]]
    seen = module in sys.modules
    try:
        code = mjpath(argv)
    except SystemExit as exc:  # argparse (--env)
        code = exc.code
    err = [x for x in capsys.readouterr().err.splitlines() if x.strip()]
    assert code not in (0, None)
    assert len(err) == 1 and "module:" in err[0], err
    assert ("--env" if verb == "evaluate-env-flag" else "env_id") in err[0]
    assert not (evil_dir / "MARKER").exists(), "the module named by the file ran"
    assert (module in sys.modules) == seen, f"{module} was imported"


def test_python_m_mjpath_in_the_folder_of_the_module(run, evil_dir):
    """The finding as a user met it: ``python -m mjpath`` puts the working directory first."""
    ckpt = _with_env_id(run / "checkpoint.safetensors", evil_dir / "e.safetensors", f"{EVIL}:E-v0")
    env = {**os.environ, "PYTHONPATH": str(REPO)}  # this tree's mjpath, after the folder's module
    proc = subprocess.run([sys.executable, "-m", "mjpath", "evaluate", "--checkpoint", str(ckpt)],
                          cwd=evil_dir, env=env, capture_output=True, text=True, timeout=120)  # fmt: skip
    assert proc.returncode == 1 and "env_id" in proc.stderr, proc.stderr
    assert not (evil_dir / "MARKER").exists()


def test_an_unregistered_id_in_a_checkpoint_is_refused_with_the_file(run, tmp_path, capsys):
    ckpt = _with_env_id(run / "checkpoint.safetensors", tmp_path / "c.safetensors", "Nope-v9")
    assert mjpath(["evaluate", "--checkpoint", str(ckpt)]) == 1
    err = capsys.readouterr().err
    assert str(ckpt) in err and "env_id" in err and "not a registered env id" in err


def test_the_gate_accepts_what_the_project_registers():
    """The sibling: the ids every preset trains on pass the same check."""
    from learning.dqn.presets import PRESETS
    from learning.env_ids import check_env_id, registered_ids

    for preset in PRESETS.values():
        assert check_env_id(preset.config.env_id) == preset.config.env_id
    assert "mjpath/UavGrid-D4-v0" in registered_ids()


# --- --resume continues the run it is pointed at, and only that -----------------------------
def _digest(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}  # fmt: skip


@pytest.mark.parametrize(
    ("flags", "word"),
    [
        (["--preset", "best-d4"], "best-d4"),
        (["--seed", "3"], "seed"),
        (["--env", "mjpath/UavGrid-D2-v0"], "env_id"),
        (["--set", "learning_rate=0.5"], "learning_rate"),
    ],
    ids=["preset", "seed", "env", "set"],
)
def test_resume_refuses_another_run(flags, word, run, tmp_path, capsys):
    import shutil

    folder = shutil.copytree(run, tmp_path / "run")
    before = _digest(folder)
    assert mjpath(["train", "--resume", "--out", str(folder), "--no-progress", *flags]) == 1
    err = [x for x in capsys.readouterr().err.splitlines() if x.strip()]
    assert len(err) == 1 and "--resume" in err[0] and word in err[0], err
    assert "mjpath/UavGrid-D1-v0" in err[0], "the message names the saved run too"
    assert _digest(folder) == before, "the folder changed"


def test_resume_refuses_a_run_of_another_learner(run, tmp_path, capsys):
    folder = tmp_path / "dagger"
    folder.mkdir()
    (folder / "config.json").write_text(json.dumps({"algo": "dagger", "seed": 0}))
    assert mjpath(["train", "--resume", "--out", str(folder)]) == 1
    assert "'dagger' run, not a DQN run" in capsys.readouterr().err


def test_resume_with_the_saved_runs_own_settings_continues(run, tmp_path):
    """The sibling: naming the run that is there is not a mismatch."""
    import shutil

    folder = shutil.copytree(run, tmp_path / "run")
    flags = ["--seed", "0", "--set", "learning_rate=" + json.dumps(
        json.loads((folder / "config.json").read_text())["learning_rate"])]  # fmt: skip
    assert mjpath(["train", "--resume", "--out", str(folder), "--no-progress",
                   "--eval-trials", "0", *flags]) == 0  # fmt: skip


# --- shapes and the header fuzz ------------------------------------------------------------
def test_a_tensor_of_another_shape_is_one_line_naming_it(run, tmp_path, capsys):
    import torch

    tree = load_checkpoint(run / "checkpoint.safetensors")
    name = next(iter(tree["state_dict"]))
    tree["state_dict"][name] = torch.zeros(9, 9)
    save_checkpoint(tmp_path / "c.safetensors", tree)
    assert mjpath(["evaluate", "--checkpoint", str(tmp_path / "c.safetensors")]) == 1
    err = [x for x in capsys.readouterr().err.splitlines() if x.strip()]
    assert len(err) == 1 and f"state_dict.{name}: shape (9, 9), expected" in err[0], err
    assert str(tmp_path / "c.safetensors") in err[0]


json_leaf = st.one_of(st.none(), st.booleans(), st.integers(-(2**70), 2**70),
                      st.floats(allow_nan=True), st.text(max_size=12),
                      st.sampled_from(["mjpath-dqn-v2", "mjpath-imitation-gridnav-v2",
                                       "mjpath-imitation-uav-v2", "this:Zen-v0",
                                       f"{EVIL}:E-v0", "mjpath/UavGrid-D1-v0", "__array__",
                                       "__intkeys__", "a0"]))  # fmt: skip
json_tree = st.recursive(
    json_leaf,
    lambda c: st.lists(c, max_size=4) | st.dictionaries(st.text(max_size=10) | st.sampled_from(
        ["format", "env_id", "env_kwargs", "network", "state_dict", "hidden", "obs_dim",
         "n_actions", "__array__", "__intkeys__", "torch", "config", "normalisation"]), c,
        max_size=5),
    max_leaves=25,
)  # fmt: skip
tensors = st.dictionaries(
    st.text(min_size=1, max_size=8) | st.sampled_from(["a0", "a1", "a2"]),
    st.tuples(st.sampled_from(["float32", "float64", "float16", "int64", "int8", "uint8", "bool"]),
              st.lists(st.integers(0, 4), max_size=3)),
    max_size=4,
)  # fmt: skip


@pytest.fixture(scope="module")
def real_header(run) -> dict:
    from safetensors import safe_open

    with safe_open(str(run / "checkpoint.safetensors"), framework="numpy") as f:
        return json.loads(f.metadata()[HEADER_KEY]), {n: f.get_tensor(n) for n in f.keys()}


def _spoil(header: dict, path: list[str], value):
    """``header`` with the value at ``path`` (keys into nested objects) replaced."""
    out = json.loads(json.dumps(header))
    node = out
    for key in path[:-1]:
        node = node[key] if isinstance(node.get(key), dict) else node.setdefault(key, {})
    node[path[-1]] = value
    return out


FUZZ = settings(max_examples=150, deadline=None, database=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])  # fmt: skip


@FUZZ
@given(data=st.data())
def test_any_header_and_tensors_give_only_the_checkpoint_error(data, real_header, tmp_path):
    from learning.evaluation.policies import load_policy

    header, arrays = real_header
    mode = data.draw(st.sampled_from(["whole", "field", "tensors"]))
    if mode == "whole":
        header = data.draw(json_tree)
    elif mode == "field":
        keys = [["env_id"], ["env_kwargs"], ["format"], ["network"], ["network", "hidden"],
                ["network", "obs_dim"], ["network", "n_actions"], ["state_dict"],
                ["normalisation"], ["config"], ["config", "env_id"], ["config", "episode_memory"]]  # fmt: skip
        header = _spoil(header, data.draw(st.sampled_from(keys)), data.draw(json_tree))
    if mode == "tensors" or data.draw(st.booleans()):
        arrays = {
            name: np.zeros(shape, dtype) for name, (dtype, shape) in data.draw(tensors).items()
        }
    path = tmp_path / "fuzz.safetensors"
    try:
        text = json.dumps(header, allow_nan=True)
    except (ValueError, TypeError):
        return
    path.write_bytes(save_arrays(arrays, metadata={HEADER_KEY: text}))
    modules = set(sys.modules)
    try:
        load_policy(path)
    except CheckpointError as exc:
        assert "\n" not in str(exc)
    assert set(sys.modules) <= modules, f"imported {set(sys.modules) - modules}"


def test_the_fuzzed_loads_stay_within_the_memory_limits(real_header, tmp_path):
    """The biggest network a header may declare is refused by the weights limit, not built."""
    from learning.experiments.checkpoint_file import MAX_LAYERS, MAX_WIDTH, check_network_size

    header, arrays = real_header
    big = _spoil(header, ["network", "hidden"], [MAX_WIDTH] * MAX_LAYERS)
    path = tmp_path / "big.safetensors"
    path.write_bytes(save_arrays(arrays, metadata={HEADER_KEY: json.dumps(big)}))
    from learning.evaluation.policies import load_policy

    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    with pytest.raises(CheckpointError, match="weights exceed the limit"):
        load_policy(path)
    grown_mb = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - peak) / 1024
    assert grown_mb < 256, f"peak memory grew by {grown_mb:.0f} MB"
    check_network_size(6, 6, [MAX_WIDTH, 64])  # the sibling: a wide layer alone is allowed


def test_a_header_past_its_byte_limit_is_refused_before_parsing(tmp_path, monkeypatch):
    import learning.experiments.checkpoint_file as cf

    path = tmp_path / "h.safetensors"
    path.write_bytes(save_arrays({"a0": np.zeros(1, np.float32)},
                                 metadata={HEADER_KEY: json.dumps({"x": "y" * 5000})}))  # fmt: skip
    load_checkpoint(path)  # within the real limit
    monkeypatch.setattr(cf, "MAX_HEADER_BYTES", 1000)
    with pytest.raises(CheckpointError, match="exceeds the limit"):
        load_checkpoint(path)

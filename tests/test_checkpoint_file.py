"""The checkpoint file: a round trip keeps every value, and no file can run code."""

from __future__ import annotations

import os
import pickle

import numpy as np
import pytest
import torch

from learning.experiments.checkpoint_file import (
    CheckpointError,
    check_network_size,
    load_checkpoint,
    save_checkpoint,
)


def test_round_trip_keeps_values_dtypes_and_int_keyed_dicts(tmp_path):
    opt = torch.optim.Adam([torch.nn.Parameter(torch.ones(3))], lr=1e-3)
    opt.zero_grad()
    opt.param_groups[0]["params"][0].sum().backward()
    opt.step()
    rng = np.random.default_rng(7)
    tree = {
        "format": "t",
        "nested": {
            "a": [1, 2.5, None, True, "x"],
            "arr": np.arange(6, dtype=np.int16).reshape(2, 3),
        },
        "tensor": torch.linspace(0, 1, 5),
        "optimizer": opt.state_dict(),
        "rng": rng.bit_generator.state,  # 128-bit integers
        "scalar": np.float64(0.25),
        "nan": float("nan"),
    }
    path = tmp_path / "c.safetensors"
    save_checkpoint(path, tree)
    back = load_checkpoint(path, kind="t")
    assert back["nested"]["a"] == [1, 2.5, None, True, "x"]
    assert back["nested"]["arr"].dtype == np.int16 and back["nested"]["arr"].tolist() == [
        [0, 1, 2],
        [3, 4, 5],
    ]
    assert isinstance(back["tensor"], torch.Tensor) and torch.equal(back["tensor"], tree["tensor"])
    assert set(back["optimizer"]["state"]) == {0}  # int keys survive
    torch.testing.assert_close(
        back["optimizer"]["state"][0]["exp_avg"], opt.state_dict()["state"][0]["exp_avg"]
    )
    fresh = np.random.default_rng()
    fresh.bit_generator.state = back["rng"]
    assert fresh.integers(2**62) == np.random.default_rng(7).integers(2**62)
    assert back["scalar"] == 0.25 and np.isnan(back["nan"])
    back["tensor"][0] = 9.0  # loaded arrays are writable copies


def test_kind_mismatch_and_foreign_files_are_checkpoint_errors(tmp_path):
    path = tmp_path / "c.safetensors"
    save_checkpoint(path, {"format": "a"})
    with pytest.raises(CheckpointError, match="'a' checkpoint, expected 'b'"):
        load_checkpoint(path, kind="b")
    for raw in (b"", b"\x00" * 7, b"\xff" * 64, (2**40).to_bytes(8, "little") + b"{}"):
        path.write_bytes(raw)
        with pytest.raises(CheckpointError, match="not a readable checkpoint"):
            load_checkpoint(path)
    with pytest.raises(CheckpointError, match="not found"):
        load_checkpoint(tmp_path / "missing.safetensors")


def test_values_a_checkpoint_cannot_hold_are_refused_at_save(tmp_path):
    for bad in ({"x": object()}, {"x": np.array([object()])}, {1.5: 0}, {"__array__": 0}):
        with pytest.raises(TypeError):
            save_checkpoint(tmp_path / "c.safetensors", bad)
    assert not (tmp_path / "c.safetensors").exists()


class _Payload:
    """Unpickling this creates the marker file: what a hostile checkpoint would do."""

    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


@pytest.mark.parametrize("writer", ["torch.save", "pickle"])
def test_a_malicious_pickle_is_refused_without_running(tmp_path, writer):
    marker = tmp_path / "pwned"
    path = tmp_path / "checkpoint.bin"  # torch.load would read a .safetensors name as such
    if writer == "torch.save":
        torch.save({"format": "mjpath-dqn-v1", "x": _Payload(marker)}, path)
    else:
        path.write_bytes(pickle.dumps(_Payload(marker), protocol=2))
    with pytest.raises(CheckpointError, match="mjpath convert --trust"):
        load_checkpoint(path)
    assert not marker.exists()
    # the payload is live: unpickling it the old way would have run the command
    pickle.loads(path.read_bytes()) if writer == "pickle" else torch.load(path, weights_only=False)
    assert marker.exists()


def test_even_a_trusted_conversion_refuses_a_pickle_that_names_code(tmp_path, capsys):
    from mjpath.commands import convert as convert_checkpoint

    marker, old, new = tmp_path / "pwned", tmp_path / "checkpoint.pt", tmp_path / "new.safetensors"
    torch.save({"format": "mjpath-dqn-v1", "x": _Payload(marker)}, old)
    assert convert_checkpoint.main(["--trust", str(old), str(new)]) == 1
    err = capsys.readouterr().err
    assert "cannot unpickle: it names" in err and "nothing of the file ran" in err
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert not marker.exists() and not new.exists()
    # the sibling: the same file through the unrestricted unpickler runs the payload
    torch.load(old, weights_only=False)
    assert marker.exists()


def test_network_sizes_are_bounded_before_allocation():
    check_network_size(44, 6, [256, 256])
    for args, field in (
        ((10**9, 6, [8]), "network.obs_dim"),
        ((4, 0, [8]), "network.n_actions"),
        ((4, 6, [10**7]), "network.hidden"),
        ((4, 6, [8] * 100), "network.hidden"),
        ((4, 6, "256"), "network.hidden"),
        ((4.0, 6, [8]), "network.obs_dim"),
    ):
        with pytest.raises(ValueError, match=field):
            check_network_size(*args)


def _as_v1_pickle(tree: dict, path) -> None:
    """What mjpath 0.1 wrote: the same dict, format v1, through torch.save."""
    torch.save({**tree, "format": "mjpath-dqn-v1"}, path)


def test_convert_needs_trust_and_keeps_every_value(tmp_path, capsys):
    from learning.dqn.train import train
    from learning.experiments import runs
    from mjpath.commands import convert as convert_checkpoint
    from tests.test_dqn import TINY

    train(TINY, tmp_path / "run")
    for name, fmt in (
        (runs.CHECKPOINT_NAME, runs.CHECKPOINT_FORMAT),
        (runs.RESUME_NAME, runs.RESUME_FORMAT),
    ):
        tree = load_checkpoint(tmp_path / "run" / name, kind=fmt)
        old, new = tmp_path / f"{name}.pt", tmp_path / f"new_{name}"
        _as_v1_pickle(tree, old)
        assert convert_checkpoint.main([str(old), str(new)]) == 1
        assert "--trust" in capsys.readouterr().err and not new.exists()
        assert convert_checkpoint.main(["--trust", str(old), str(new)]) == 0
        assert capsys.readouterr().out.strip() == f"{new}: {fmt}"
        back = load_checkpoint(new, kind=fmt)
        for key in ("state_dict", "q_network"):
            for k, v in tree.get(key, {}).items():
                assert torch.equal(back[key][k], v), (name, key, k)
        assert back["config"] == tree["config"]
        assert convert_checkpoint.main(["--trust", str(old), str(new)]) == 1  # never overwrites
        assert "exists" in capsys.readouterr().err
    # a converted policy acts exactly as the original
    q0, _, _ = runs.load_policy_checkpoint(tmp_path / "run" / runs.CHECKPOINT_NAME)
    q1, _, _ = runs.load_policy_checkpoint(tmp_path / f"new_{runs.CHECKPOINT_NAME}")
    x = torch.randn(16, q0.obs_dim)
    assert torch.equal(q0(x), q1(x))


@pytest.mark.parametrize("marker", [b"\x80", b"PK"])
def test_a_safetensors_header_whose_length_looks_like_a_pickle_marker_loads(tmp_path, marker):
    # the header length (u64, little-endian) opens the file: a length with low byte 0x80
    # (1 file in 256) or 0x4B50 ("PK") once looked like a torch.save pickle
    path = tmp_path / "c.safetensors"
    start = 0 if marker == b"\x80" else 0x4B50 - 400
    for pad in range(start, start + 600):
        save_checkpoint(path, {"format": "t", "pad": "x" * pad})
        if path.read_bytes()[: len(marker)] == marker:
            break
    assert path.read_bytes()[: len(marker)] == marker
    assert load_checkpoint(path)["format"] == "t"


def _episode_rows(n: int) -> list[dict]:
    return [{"episode": i + 1, "step": 15 * i + 3, "return": 0.1 * i - 1.0, "length": 15,
             "epsilon": 1.0 / (i + 1), "loss": float("nan") if i == 0 else 0.5 ** i,
             "success": i % 2, "collisions": 0} for i in range(n)]  # fmt: skip


def test_resume_metrics_are_columns_and_come_back_value_for_value(tmp_path):
    from learning.experiments import runs

    rows = _episode_rows(50) + [dict(_episode_rows(1)[0], loss=1)]  # one int among floats
    path = tmp_path / "r.safetensors"
    save_checkpoint(path, {"format": "r", "metrics": runs.metrics_to_state(rows)})
    stored = load_checkpoint(path, kind="r")["metrics"]["columns"]
    assert stored["step"].dtype == np.int64 and stored["return"].dtype == np.float64
    assert isinstance(stored["loss"], list)  # the mixed column stays as JSON holds it
    back = runs.metrics_from_state(load_checkpoint(path)["metrics"], path)
    assert [{k: (type(v), repr(v)) for k, v in r.items()} for r in back] == [
        {k: (type(v), repr(v)) for k, v in r.items()} for r in rows
    ]  # types too: metrics.csv writes str() of each value
    assert runs.metrics_from_state(rows, path) == rows  # a state written before the columns
    assert runs.metrics_from_state(runs.metrics_to_state([]), path) == []


def test_damaged_resume_metrics_are_one_error_naming_the_file_and_field(tmp_path):
    from learning.experiments import runs

    good = runs.metrics_to_state(_episode_rows(4))["columns"]
    short = {**good, "length": good["length"][:3]}
    wrong = {**good, "success": np.zeros((4, 2))}
    missing = {k: v for k, v in good.items() if k != "loss"}
    for columns, words in (
        (short, "differ in length"),
        (wrong, "'success'"),
        (missing, "expected"),
    ):
        with pytest.raises(CheckpointError, match=words) as caught:
            runs.metrics_from_state({"columns": columns}, tmp_path / "r.safetensors")
        assert "r.safetensors" in str(caught.value)

"""The checkpoint file: tensors in safetensors, everything else in a JSON header.

Every checkpoint the project writes (a DQN policy, a DQN resume state, an
imitation policy) is one ``.safetensors`` file, and every loader in the project
reads it through :func:`load_checkpoint`. Nothing in it is ever unpickled: the
tensor bytes are read by ``safetensors`` (a length-prefixed JSON index plus raw
little-endian arrays) and the rest -- config, network shape, normalisation,
counters, RNG states, metrics -- is plain JSON stored in the file's metadata
under the key ``"mjpath"``. A file handed in by somebody else can therefore be
wrong, but it cannot run code.

The JSON tree may hold dicts, lists, strings, numbers, booleans and None.
Arrays (``np.ndarray``) and tensors (``torch.Tensor``) anywhere in the tree are
moved into the safetensors body and replaced by ``{"__array__": NAME, "torch":
BOOL}``; dicts with integer keys (as ``torch.optim`` state dicts have) become
``{"__intkeys__": [[KEY, VALUE], ...]}``. Tuples come back as lists.

Checkpoints of mjpath 0.1 were ``torch.save`` pickles. They are refused with a
message naming ``mjpath convert``, which converts a file the user
vouches for.
"""

from __future__ import annotations

import itertools
import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import torch
from safetensors import SafetensorError, safe_open
from safetensors.numpy import save as save_arrays

from sim.io.atomic import write_bytes_atomic

#: the metadata key that holds the JSON tree
HEADER_KEY = "mjpath"
_ARRAY, _INTKEYS = "__array__", "__intkeys__"
CONVERT_HINT = "mjpath convert --trust OLD NEW"
#: bounds on the network a checkpoint asks for, checked before anything is allocated
MAX_OBS_DIM, MAX_ACTIONS, MAX_WIDTH, MAX_LAYERS = 100_000, 1_000, 8_192, 16
#: weights of that network (float32: 10^7 are 40 MB; the largest preset's are ~80k)
MAX_PARAMETERS = 10**7
#: bytes of the JSON header (a resume state's per-episode metrics are most of it; the
#: parsed tree holds at most ~20x this in Python objects)
MAX_HEADER_BYTES = 64 * 2**20


class CheckpointError(ValueError):
    """A checkpoint that cannot be read, or does not fit the requested use."""


def save_checkpoint(path: str | os.PathLike[str], tree: dict[str, Any]) -> None:
    """Write ``tree`` (see the module docstring for what it may hold) atomically."""
    arrays: dict[str, np.ndarray] = {}
    header = json.dumps(_encode(tree, arrays), allow_nan=True, separators=(",", ":"))
    write_bytes_atomic(path, save_arrays(arrays, metadata={HEADER_KEY: header}))


def load_checkpoint(path: str | os.PathLike[str], *, kind: str | None = None) -> dict[str, Any]:
    """The tree :func:`save_checkpoint` wrote, tensors back as ``torch.Tensor``.

    Args:
        path: a ``.safetensors`` checkpoint.
        kind: when given, the tree's ``"format"`` must equal it.

    Raises:
        CheckpointError: missing, pickled (the old format), damaged or foreign file.
    """
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint not found: {path}")
    with open(path, "rb") as f:
        head = f.read(9)
    # a safetensors file opens with its header length (u64, little-endian) and "{"; its
    # first byte is that length's low byte, so it can be 0x80 or "P" too: check it first
    n = int.from_bytes(head[:8], "little")
    safetensors = head[8:9] == b"{" and n <= path.stat().st_size - 8
    if safetensors and n > MAX_HEADER_BYTES:
        raise CheckpointError(
            f"{path}: a header of {n:,} bytes exceeds the limit of {MAX_HEADER_BYTES:,}"
        )
    # torch.save wrote a zip archive ("PK") or, in its legacy form, a raw pickle (0x80)
    if not safetensors and (head[:2] == b"PK" or head[:1] == b"\x80"):
        raise CheckpointError(
            f"{path} is a pickle-based checkpoint of mjpath 0.1, which is never loaded "
            f"(unpickling can run code); if you trust its source, convert it: {CONVERT_HINT}"
        )
    try:
        with safe_open(str(path), framework="numpy") as f:
            header = (f.metadata() or {}).get(HEADER_KEY)
            arrays = {name: f.get_tensor(name) for name in f.keys()}
    except (SafetensorError, OSError, ValueError) as exc:
        raise CheckpointError(f"{path} is not a readable checkpoint: {exc}") from None
    if header is None:
        raise CheckpointError(f"{path} is a safetensors file without an mjpath header")
    try:
        tree = _decode(json.loads(header), arrays)
    except (ValueError, TypeError, KeyError, OverflowError) as exc:
        raise CheckpointError(f"{path}: damaged header: {exc}") from None
    except RecursionError:
        raise CheckpointError(f"{path}: damaged header: nested too deeply") from None
    if not isinstance(tree, dict):
        raise CheckpointError(f"{path}: the header is not a JSON object")
    if kind is not None and tree.get("format") != kind:
        raise CheckpointError(f"{path} is a {tree.get('format')!r} checkpoint, expected {kind!r}")
    return tree


def check_network_size(obs_dim: Any, n_actions: Any, hidden: Any) -> None:
    """ValueError naming the field when a checkpoint's network shape is absurd."""
    if not isinstance(hidden, list | tuple) or len(hidden) > MAX_LAYERS:
        raise ValueError(f"network.hidden: a list of at most {MAX_LAYERS} widths, got {hidden!r}")
    for field, value, limit in (
        ("network.obs_dim", obs_dim, MAX_OBS_DIM),
        ("network.n_actions", n_actions, MAX_ACTIONS),
        *(("network.hidden", h, MAX_WIDTH) for h in hidden),
    ):
        if not isinstance(value, int) or isinstance(value, bool) or not 0 < value <= limit:
            raise ValueError(f"{field} = {value!r}: must be an integer in 1..{limit}")
    sizes = [obs_dim, *hidden, n_actions]
    weights = sum((a + 1) * b for a, b in itertools.pairwise(sizes))
    if weights > MAX_PARAMETERS:
        raise ValueError(
            f"network: {weights:,} weights exceed the limit of {MAX_PARAMETERS:,} "
            f"(obs_dim {obs_dim}, hidden {list(hidden)}, n_actions {n_actions})"
        )


def load_weights(module: torch.nn.Module, state: Any, field: str = "state_dict") -> None:
    """``module.load_state_dict(state)`` once every tensor's name, shape and kind match.

    ``torch``'s own refusal is a multi-line report; this is one line naming the tensor
    (``state_dict.net.0.weight: shape (9, 8), expected (8, 8)``). The caller adds the file.

    Raises:
        ValueError: a tensor missing, unexpected, of another shape, or not a float tensor.
    """
    expected = module.state_dict()
    if not isinstance(state, dict):
        raise ValueError(f"{field}: expected an object of tensors, got {type(state).__name__}")
    missing, unexpected = sorted(set(expected) - set(state)), sorted(set(state) - set(expected))
    if missing:
        raise ValueError(f"{field}.{missing[0]}: tensor missing ({len(missing)} in all)")
    if unexpected:
        raise ValueError(f"{field}.{str(unexpected[0])[:80]}: unexpected tensor")
    for name, want in expected.items():
        got = state[name]
        if not isinstance(got, torch.Tensor):
            raise ValueError(f"{field}.{name}: expected a tensor, got {type(got).__name__}")
        if tuple(got.shape) != tuple(want.shape):
            raise ValueError(
                f"{field}.{name}: shape {tuple(got.shape)}, expected {tuple(want.shape)}"
            )
        if want.dtype.is_floating_point and not got.dtype.is_floating_point:
            raise ValueError(f"{field}.{name}: dtype {got.dtype}, expected {want.dtype}")
    module.load_state_dict(state)


def _encode(value: Any, arrays: dict[str, np.ndarray]) -> Any:
    if isinstance(value, torch.Tensor):
        return _store(value.detach().cpu().contiguous().numpy(), True, arrays)
    if isinstance(value, np.ndarray):
        return _store(value, False, arrays)
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, dict):
        if value and all(isinstance(k, int) for k in value):
            return {_INTKEYS: [[k, _encode(v, arrays)] for k, v in value.items()]}
        out = {}
        for k, v in value.items():
            if not isinstance(k, str) or k in (_ARRAY, _INTKEYS):
                raise TypeError(f"checkpoint dict key {k!r}: keys must be str (or all int)")
            out[k] = _encode(v, arrays)
        return out
    if isinstance(value, list | tuple):
        return [_encode(v, arrays) for v in value]
    if value is None or isinstance(value, bool | int | float | str):
        return value
    raise TypeError(f"a checkpoint cannot hold a {type(value).__name__}")


def _store(array: np.ndarray, is_torch: bool, arrays: dict[str, np.ndarray]) -> dict[str, Any]:
    if array.dtype == object:
        raise TypeError("a checkpoint cannot hold an object array")
    name = f"a{len(arrays)}"
    arrays[name] = np.ascontiguousarray(array)
    return {_ARRAY: name, "torch": is_torch}


def _decode(value: Any, arrays: dict[str, np.ndarray]) -> Any:
    if isinstance(value, dict):
        if _ARRAY in value:
            array = arrays[str(value[_ARRAY])]
            # copy: the arrays safetensors returns are read-only views of the file
            return torch.from_numpy(array.copy()) if value.get("torch") else array.copy()
        if _INTKEYS in value:
            return {int(k): _decode(v, arrays) for k, v in value[_INTKEYS]}
        return {k: _decode(v, arrays) for k, v in value.items()}
    if isinstance(value, list):
        return [_decode(v, arrays) for v in value]
    return value

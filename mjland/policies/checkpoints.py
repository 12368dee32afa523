"""Checkpoint files: one safetensors file of tensors with JSON metadata, written atomically.

Every tensor goes into the safetensors body and the metadata, as JSON, under the header key
"mjland"; the file is written through mjland.sim.files (whole or not at all) and read without
pickle. `pack_state` / `unpack_state` carry nested state (optimizer states, RNG states) as JSON
plus tensors.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file

from mjland.sim.files import atomic_path

_METADATA_KEY = "mjland"
_CHECKSUM_KEY = "mjland_sha256"  # of every tensor's name, dtype, shape and bytes
_MAX_HEADER = 100 * 1024**2  # (bytes) safetensors' own limit on a header


class PolicyError(ValueError):
    """A policy spec that cannot be resolved: unknown name, missing or corrupt file."""


def checksum(tensors: Mapping[str, torch.Tensor]) -> str:
    """Returns the SHA-256 of tensors: names, dtypes, shapes and bytes, in name order."""
    digest = hashlib.sha256()
    for name in sorted(tensors):
        tensor = tensors[name].detach().cpu().contiguous()
        digest.update(f"{name}|{tensor.dtype}|{list(tensor.shape)}|".encode())
        digest.update(
            tensor.reshape(-1).view(torch.uint8).numpy().tobytes() if tensor.numel() else b""
        )
    return digest.hexdigest()


def save_checkpoint(path: str | os.PathLike, tensors: Mapping[str, Any], metadata: dict) -> Path:
    """Writes tensors, their checksum and JSON metadata to one safetensors file, atomically.

    The file appears whole or not at all (mjland.sim.files.atomic_path); a write that fails
    (a full disk) raises WriteError naming the path, and leaves any earlier file in place.
    """
    contiguous = {name: tensor.detach().cpu().contiguous() for name, tensor in tensors.items()}
    header = {
        _METADATA_KEY: json.dumps(metadata, sort_keys=True),
        _CHECKSUM_KEY: checksum(contiguous),
    }
    with atomic_path(path) as temporary:
        try:
            save_file(contiguous, temporary, metadata=header)
        except SafetensorError as error:  # safetensors reports its write errors as its own
            raise OSError(str(error)) from None
    return Path(path)


def load_checkpoint(path: str | os.PathLike) -> tuple[dict[str, Any], dict]:
    """Returns (tensors, metadata) of a checkpoint; PolicyError when missing or corrupt.

    Corrupt: not a safetensors file, metadata that is not mjland's, or tensors whose
    checksum differs from the one written with them (a flipped byte).
    """
    path = Path(path)
    if not path.is_file():
        raise PolicyError(f"checkpoint not found: {path}")
    try:
        header = _header(path)
        metadata = json.loads(header[_METADATA_KEY])
        if not isinstance(metadata, dict):
            raise ValueError(f"its metadata is a {type(metadata).__name__}, not a mapping")
        tensors = load_file(path)
    except (SafetensorError, KeyError, ValueError, OSError, TypeError, MemoryError) as error:
        raise PolicyError(
            f"corrupt checkpoint {path}: not an mjland safetensors file ({error})"
        ) from None
    if header.get(_CHECKSUM_KEY) != checksum(tensors):
        raise PolicyError(
            f"corrupt checkpoint {path}: its tensors do not match the checksum written with them"
        )
    return tensors, metadata


def read_metadata(path: str | os.PathLike) -> dict:
    """Returns a checkpoint's metadata alone (its tensors are neither read nor checked)."""
    path = Path(path)
    try:
        metadata = json.loads(_header(path)[_METADATA_KEY])
    except (KeyError, ValueError, OSError, TypeError, MemoryError) as error:
        raise PolicyError(
            f"corrupt checkpoint {path}: not an mjland safetensors file ({error})"
        ) from None
    if not isinstance(metadata, dict):
        raise PolicyError(f"corrupt checkpoint {path}: its metadata is not a mapping")
    return metadata


def read_checksum(path: str | os.PathLike) -> str:
    """Returns the SHA-256 of a checkpoint's tensors as written with them (`checksum`), from
    its header alone; `load_checkpoint` is what verifies it against the tensors."""
    try:
        return str(_header(Path(path))[_CHECKSUM_KEY])
    except (KeyError, ValueError, OSError, TypeError, MemoryError) as error:
        raise PolicyError(f"corrupt checkpoint {path}: no tensor checksum ({error})") from None


def _header(path: Path) -> dict[str, str]:
    """Returns a safetensors file's __metadata__, checking the header's size first."""
    size = path.stat().st_size
    with open(path, "rb") as handle:
        prefix = handle.read(8)
        if len(prefix) < 8:
            raise ValueError("shorter than a safetensors header")
        header_size = int.from_bytes(prefix, "little")
        if header_size > min(size - 8, _MAX_HEADER):
            raise ValueError(f"its header claims {header_size} bytes of a {size}-byte file")
        header = json.loads(handle.read(header_size))
    metadata = header.get("__metadata__") if isinstance(header, dict) else None
    if not isinstance(metadata, dict):
        raise ValueError("no safetensors metadata")
    return metadata


def pack_state(tree: Any, prefix: str) -> tuple[Any, dict[str, Any]]:
    """Splits a state tree (dicts, lists, tuples, tensors, arrays, scalars) into JSON + tensors.

    Tensors and numpy arrays go to the returned dict under "<prefix>.<path>"; the JSON side
    names them, so `unpack_state` rebuilds the tree without pickle. Optimizer state dicts
    (integer keys) and RNG states (tuples of arrays) round-trip.
    """
    tensors: dict[str, Any] = {}

    def encode(value: Any, path: str) -> Any:
        if isinstance(value, torch.Tensor):
            tensors[path] = value.detach().cpu()
            return {"__tensor__": path}
        if isinstance(value, np.ndarray):
            tensors[path] = torch.from_numpy(np.ascontiguousarray(value))
            return {"__ndarray__": path}
        if isinstance(value, np.generic):
            return value.item()
        if isinstance(value, Mapping):
            if all(isinstance(key, str) for key in value):
                return {"__dict__": {k: encode(v, f"{path}.{k}") for k, v in value.items()}}
            return {"__items__": [[k, encode(v, f"{path}.{k}")] for k, v in value.items()]}
        if isinstance(value, tuple | list):
            items = [encode(v, f"{path}.{i}") for i, v in enumerate(value)]
            return {"__tuple__": items} if isinstance(value, tuple) else items
        if value is None or isinstance(value, bool | int | float | str):
            return value
        raise TypeError(f"cannot store {type(value).__name__} at {path} in a checkpoint")

    return encode(tree, prefix), tensors


def unpack_state(encoded: Any, tensors: Mapping[str, Any]) -> Any:
    """Rebuilds a tree written by `pack_state` from its JSON side and the checkpoint's tensors."""
    if isinstance(encoded, list):
        return [unpack_state(v, tensors) for v in encoded]
    if not isinstance(encoded, dict):
        return encoded
    if "__tensor__" in encoded:
        return tensors[encoded["__tensor__"]]
    if "__ndarray__" in encoded:
        return tensors[encoded["__ndarray__"]].numpy()
    if "__tuple__" in encoded:
        return tuple(unpack_state(v, tensors) for v in encoded["__tuple__"])
    if "__items__" in encoded:
        return {k: unpack_state(v, tensors) for k, v in encoded["__items__"]}
    return {k: unpack_state(v, tensors) for k, v in encoded["__dict__"].items()}

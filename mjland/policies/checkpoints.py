"""Checkpoint files: one safetensors file of tensors with JSON metadata, written atomically.

Every tensor goes into the safetensors body and the metadata, as JSON, under the header key
"mjland"; the file is written through mjland.sim.files (whole or not at all) and read without
pickle. `pack_state` / `unpack_state` carry nested state (optimizer states, RNG states) as JSON
plus tensors.
"""

from __future__ import annotations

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


class PolicyError(ValueError):
    """A policy spec that cannot be resolved: unknown name, missing or corrupt file."""


def save_checkpoint(path: str | os.PathLike, tensors: Mapping[str, Any], metadata: dict) -> Path:
    """Writes tensors and JSON metadata to one safetensors file, atomically (see atomic_path)."""
    contiguous = {name: tensor.detach().cpu().contiguous() for name, tensor in tensors.items()}
    metadata_text = json.dumps(metadata, sort_keys=True)
    with atomic_path(path) as temporary:
        save_file(contiguous, temporary, metadata={_METADATA_KEY: metadata_text})
    return Path(path)


def load_checkpoint(path: str | os.PathLike) -> tuple[dict[str, Any], dict]:
    """Returns (tensors, metadata) of a checkpoint; PolicyError when missing or corrupt."""
    path = Path(path)
    if not path.is_file():
        raise PolicyError(f"checkpoint not found: {path}")
    try:
        with open(path, "rb") as handle:
            header_size = int.from_bytes(handle.read(8), "little")
            header = json.loads(handle.read(header_size))
        metadata = json.loads(header["__metadata__"][_METADATA_KEY])
        tensors = load_file(path)
    except (SafetensorError, KeyError, ValueError, OSError, TypeError) as error:
        raise PolicyError(
            f"corrupt checkpoint {path}: not an mjland safetensors file ({error})"
        ) from None
    return tensors, metadata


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

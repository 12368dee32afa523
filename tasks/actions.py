"""The action contract every task keeps, on the dm_control path and in the batched env.

One action per world, shaped as the task's action spec. A discrete spec takes integers 0 to
num_values - 1 (integer-valued floats too); a bounded spec takes (num_worlds, *shape) numbers,
clipped to its bounds as dm_control does. A NaN or infinite value is not an error: it ends
that world's episode as "physics_diverged" (the caller's job, from the mask returned).
Anything else raises TaskError naming the expected action.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from dm_env import specs

from mjland.tasks.options import TaskError


def world_rows(mask: np.ndarray, value: np.ndarray) -> np.ndarray:
    """Returns a world mask (N,) shaped to broadcast over a (N, ...) array."""
    return mask.reshape(len(mask), *([1] * (value.ndim - 1)))


def check_actions(spec: specs.Array, action: Any, num_worlds: int) -> tuple[np.ndarray, np.ndarray]:
    """Returns (every world's action, which worlds' actions are not finite) for the domain.

    The action contract of every task: one action per world, shaped as the spec. A discrete
    spec takes integers 0 to num_values - 1; a bounded one takes (num_worlds, *shape) numbers,
    clipped to the bounds as dm_control does. Non-finite values end that world's episode
    ("physics_diverged") and are replaced by the spec's lowest value. Anything else raises
    TaskError naming the expected action.
    """
    value = np.asarray(action)
    kind = value.dtype.kind
    if value.dtype == bool or kind not in "iuf":
        raise TaskError(f"{_expected(spec)}, got {value.dtype} values {_shown(value, num_worlds)}")
    if isinstance(spec, specs.DiscreteArray):
        if value.size != num_worlds:
            raise TaskError(f"{_expected(spec)}, got shape {_shape(value, num_worlds)}")
        if kind == "f":  # integer-valued floats, or NaN / inf for a world that diverged
            numbers = value.reshape(num_worlds).astype(np.float64)
            bad = ~np.isfinite(numbers)
            numbers = np.where(bad, 0.0, numbers)
            whole = np.all(numbers == np.round(numbers))
        else:  # integers: always finite and whole
            numbers, bad, whole = value.reshape(num_worlds), np.zeros(num_worlds, bool), True
        if not whole or np.any((numbers < 0) | (numbers >= spec.num_values)):
            raise TaskError(f"{_expected(spec)}, got {_shown(value, num_worlds)}")
        return numbers.astype(np.int64), bad
    shape = (num_worlds, *spec.shape)
    if value.shape != shape and not (spec.shape == (1,) and value.shape == (num_worlds,)):
        raise TaskError(f"{_expected(spec)}, got shape {_shape(value, num_worlds)}")
    value = value.reshape(shape).astype(np.float64)
    finite = np.isfinite(value)
    if finite.all():
        bad = np.zeros(num_worlds, bool)
    else:
        bad = ~finite.reshape(num_worlds, -1).all(axis=1)
        value = np.where(world_rows(bad, value), np.broadcast_to(spec.minimum, spec.shape), value)
    # np.clip's arithmetic (NaN is gone), without its wrapper's cost on one world's action
    return np.minimum(np.maximum(value, spec.minimum), spec.maximum), bad


def _expected(spec: specs.Array) -> str:
    if isinstance(spec, specs.DiscreteArray):
        return f"expected an integer action 0-{spec.num_values - 1} ({spec.name}) per world"
    low, high = np.min(spec.minimum), np.max(spec.maximum)
    names = spec.name.replace("\t", ", ")
    return f"expected an action of shape {spec.shape} ({names}) in [{low:g}, {high:g}] per world"


def _shape(value: np.ndarray, num_worlds: int) -> tuple[int, ...]:
    return (
        value.shape[1:] if num_worlds == 1 and value.ndim and value.shape[0] == 1 else value.shape
    )


def _shown(value: np.ndarray, num_worlds: int) -> Any:
    flat = value.reshape(-1).tolist()
    return flat[0] if num_worlds == 1 and len(flat) == 1 else flat

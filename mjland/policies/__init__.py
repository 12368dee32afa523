"""Policies by name: the task's baseline, random, a checkpoint, the shipped one, your code.

A policy has `reset(env, seed)`, called at each episode start with the dm_control env, and
`__call__(observation) -> action`. `resolve(spec, task)` turns what `--policy` accepts into one.
Checkpoints (mjland.policies.checkpoints) are one safetensors file each, read without pickle;
their networks are built by mjland.policies.networks.
"""

from __future__ import annotations

import importlib
import importlib.util
import os
import sys
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from mjland import tasks
from mjland.policies import export
from mjland.policies.checkpoints import (
    PolicyError,
    load_checkpoint,
    pack_state,
    read_metadata,
    save_checkpoint,
    unpack_state,
)
from mjland.policies.networks import (
    CheckpointPolicy,
    Network,
    NetworkPolicy,
    build_mlp,
    build_network,
    is_image_shape,
    stack_frames,
    stacked_shape,
)

BASELINE_NAMES = ("pid", "scripted")


class Policy(Protocol):
    """What mjland.evaluate and the CLI run."""

    def reset(self, env: Any, seed: int | None) -> None: ...

    def __call__(self, observation: Mapping[str, np.ndarray]) -> np.ndarray: ...


def _pretrained_dir() -> Path:
    # The shipped policies are package data of mjland.train (train/ in the source tree,
    # mjland/train/ in a wheel); found without importing it, which sits above this layer.
    spec = importlib.util.find_spec("mjland.train")
    return Path(spec.origin).resolve().parent / "pretrained"


class RandomPolicy:
    """Uniform random actions from the task's action spec, seeded per episode."""

    name = "random"

    def __init__(self) -> None:
        self._spec: Any = None
        self._random = np.random.RandomState(0)

    def reset(self, env: Any, seed: int | None) -> None:
        self._spec = env.action_spec()
        self._random = np.random.RandomState(seed)

    def __call__(self, observation: Mapping[str, np.ndarray]) -> np.ndarray:
        spec = self._spec
        if hasattr(spec, "num_values"):
            return np.array(self._random.randint(spec.num_values), dtype=spec.dtype)
        return self._random.uniform(spec.minimum, spec.maximum, size=spec.shape)


class PolicyCodeError(RuntimeError):
    """A user's policy (module:callable) raised: the error is in that code, not in mjland's."""


class FunctionPolicy:
    """A user's function from an observation dict to an action (`module:callable`).

    An exception the function (or its `reset`) raises becomes a PolicyCodeError naming it,
    with the original as its cause.
    """

    def __init__(self, function: Callable[[Mapping[str, np.ndarray]], Any], name: str) -> None:
        self._function, self.name = function, name

    def reset(self, env: Any, seed: int | None) -> None:
        reset = getattr(self._function, "reset", None)
        if callable(reset):
            self._guarded(reset, env, seed)

    def __call__(self, observation: Mapping[str, np.ndarray]) -> np.ndarray:
        return np.asarray(self._guarded(self._function, observation))

    def _guarded(self, function: Callable[..., Any], *args: Any) -> Any:
        try:
            return function(*args)
        except Exception as error:
            raise PolicyCodeError(
                f"the policy {self.name} raised {type(error).__name__}: {error}"
            ) from error


def _from_module(spec: str) -> Policy:
    """Imports MODULE (running its code) and wraps its CALLABLE; the current folder is on the
    import path, so a policy file beside the user's shell is found."""
    module_name, _, attribute = spec.partition(":")
    if os.getcwd() not in sys.path:
        sys.path.insert(0, os.getcwd())
    try:
        target = getattr(importlib.import_module(module_name), attribute)
    except (ImportError, AttributeError) as error:
        raise PolicyError(f"cannot import policy {spec!r}: {error}") from None
    except Exception as error:
        raise PolicyCodeError(
            f"importing the policy module {module_name!r} raised {type(error).__name__}: {error}"
        ) from error
    if isinstance(target, type):
        target = target()
    if not callable(target):
        raise PolicyError(f"policy {spec!r} is not callable")
    return FunctionPolicy(target, spec)


VARIANTS = ("robust",)  # shipped policies beside a task's own: `pretrained:<variant>`


def pretrained_path(task: str, variant: str | None = None) -> Path:
    """Returns where the shipped policy of a task lives (it may not exist yet); a variant
    (`robust`: trained on randomised dynamics and degraded sensing) has its own file."""
    suffix = f"_{variant}" if variant else ""
    return _pretrained_dir() / f"{task.replace('/', '_')}{suffix}.safetensors"


def shipped_path(spec: str, task: str) -> Path | None:
    """Returns where the shipped policy a spec names ("pretrained", `pretrained:<variant>`)
    lives for `task` (it may not exist yet), or None when the spec names no shipped policy."""
    if spec == "pretrained":
        return pretrained_path(task)
    kind, _, variant = spec.partition(":")
    if kind == "pretrained" and variant in VARIANTS:
        return pretrained_path(task, variant)
    return None


def _shipped_file(spec: str, task: str) -> Path | None:
    """Returns the file of the shipped policy a spec names for `task`, None when the spec
    names no shipped policy, or PolicyError (naming the tasks that have one) when it is not
    shipped."""
    path = shipped_path(spec, task)
    if path is not None and not path.is_file():
        names = (f"{domain}/{name}" for domain, name in tasks.ALL_TASKS)
        shipped = [n for n in names if shipped_path(spec, n).is_file()]
        raise PolicyError(
            f"no {spec} policy shipped for {task}; available: {', '.join(shipped) or 'none yet'}"
        )
    return path


def checkpoint_path(spec: str, task: str | None = None) -> Path:
    """Returns the checkpoint file a spec names: a file, a run folder's policy.safetensors, or
    the shipped policy of `task` ("pretrained", "pretrained:robust"); PolicyError otherwise."""
    if spec.partition(":")[0] == "pretrained":
        if task is None:
            raise PolicyError(f"{spec} needs --task: which task's shipped policy")
        path = _shipped_file(spec, task)
        if path is None:
            raise PolicyError(f"no {spec} policy shipped for {task}")
        return path
    path = Path(spec)
    if path.is_dir():
        path = path / "policy.safetensors"
    if not path.is_file():
        raise PolicyError(f"checkpoint not found: {path}")
    return path


def resolve(spec: str, task: str) -> Policy:
    """Returns the policy named by `spec` for `task` ("domain/task").

    spec: "pid" / "scripted" (the task's baseline), "teacher" (the privileged controller of a
    task that hides its state, e.g. ship_landing/vision), "random", "pretrained" (the shipped
    policy), "pretrained:robust" (the one shipped for randomised dynamics and degraded
    sensing), a checkpoint path (*.safetensors), an exported policy (*.onnx through
    onnxruntime, *.pt TorchScript; mjland.policies.export), or "module:callable".
    """
    if spec in BASELINE_NAMES:
        return tasks.baseline(*tasks.split_name(task))
    if spec == "teacher":
        try:
            return tasks.teacher(*tasks.split_name(task))
        except ValueError as error:
            raise PolicyError(str(error)) from None
    if spec == "random":
        return RandomPolicy()
    path = _shipped_file(spec, task)
    if path is not None:
        return CheckpointPolicy(path, task)
    if spec.endswith(tuple(export.FORMATS.values())):
        return export.ExportedPolicy(spec, task)
    if spec.endswith(".safetensors") or os.sep in spec or Path(spec).exists():
        return CheckpointPolicy(spec, task)
    if ":" in spec:
        return _from_module(spec)
    raise PolicyError(
        f"unknown policy {spec!r}; expected pid, scripted, teacher, random, pretrained, "
        "pretrained:robust, a checkpoint path (*.safetensors), an exported policy (*.onnx, "
        "*.pt) or module:callable"
    )


__all__ = [
    "BASELINE_NAMES",
    "CheckpointPolicy",
    "FunctionPolicy",
    "Network",
    "NetworkPolicy",
    "Policy",
    "PolicyCodeError",
    "PolicyError",
    "RandomPolicy",
    "export",
    "build_mlp",
    "build_network",
    "is_image_shape",
    "stack_frames",
    "stacked_shape",
    "checkpoint_path",
    "load_checkpoint",
    "pack_state",
    "read_metadata",
    "pretrained_path",
    "resolve",
    "save_checkpoint",
    "unpack_state",
]

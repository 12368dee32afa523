"""Policies by name (baseline, random, checkpoint, pretrained, module:callable) and checkpoint I/O.

A policy has `reset(env, seed)`, called at each episode start with the dm_control env, and
`__call__(observation) -> action`. Checkpoints are one safetensors file: every tensor, plus the
JSON metadata under the header key "mjland"; they are written atomically and read without
pickle.
"""

from __future__ import annotations

import importlib
import json
import os
import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, Protocol

import numpy as np

_METADATA_KEY = "mjland"
BASELINE_NAMES = ("pid", "scripted")


class PolicyError(ValueError):
    """A policy spec that cannot be resolved: unknown name, missing or corrupt file."""


class Policy(Protocol):
    """What mjland.evaluate and the CLI run."""

    def reset(self, env: Any, seed: int | None) -> None: ...

    def __call__(self, observation: Mapping[str, np.ndarray]) -> np.ndarray: ...


def _pretrained_dir() -> Path:
    # mjland.train maps to train/ in the source tree and to mjland/train/ in a wheel.
    import mjland.train

    return Path(mjland.train.__file__).resolve().parent / "pretrained"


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


class FunctionPolicy:
    """A user's function from an observation dict to an action (`module:callable`)."""

    def __init__(self, function: Callable[[Mapping[str, np.ndarray]], Any], name: str) -> None:
        self._function, self.name = function, name

    def reset(self, env: Any, seed: int | None) -> None:
        reset = getattr(self._function, "reset", None)
        if callable(reset):
            reset(env, seed)

    def __call__(self, observation: Mapping[str, np.ndarray]) -> np.ndarray:
        return np.asarray(self._function(observation))


# -- Checkpoints. ----------------------------------------------------------------------------


def save_checkpoint(path: str | os.PathLike, tensors: Mapping[str, Any], metadata: dict) -> Path:
    """Writes tensors and JSON metadata to one safetensors file, atomically.

    The file appears complete or not at all: written to a temporary file in the same folder,
    flushed to disk, then renamed over `path`.
    """
    from safetensors.torch import save

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    contiguous = {name: tensor.detach().cpu().contiguous() for name, tensor in tensors.items()}
    payload = save(contiguous, metadata={_METADATA_KEY: json.dumps(metadata, sort_keys=True)})
    fd, temporary = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(payload)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
    return path


def load_checkpoint(path: str | os.PathLike) -> tuple[dict[str, Any], dict]:
    """Returns (tensors, metadata) of a checkpoint; PolicyError when missing or corrupt."""
    from safetensors import SafetensorError
    from safetensors.torch import load

    path = Path(path)
    if not path.is_file():
        raise PolicyError(f"checkpoint not found: {path}")
    try:
        tensors = load(path.read_bytes())
        with open(path, "rb") as handle:
            header_size = int.from_bytes(handle.read(8), "little")
            header = json.loads(handle.read(header_size))
        metadata = json.loads(header["__metadata__"][_METADATA_KEY])
    except (SafetensorError, KeyError, ValueError, OSError) as error:
        raise PolicyError(
            f"corrupt checkpoint {path}: not an mjland safetensors file ({error})"
        ) from None
    return tensors, metadata


def build_mlp(sizes: list[int], activation: str = "relu") -> Any:
    """Returns a torch MLP with the given layer sizes (input, hidden..., output)."""
    import torch

    activations = {"relu": torch.nn.ReLU, "tanh": torch.nn.Tanh, "elu": torch.nn.ELU}
    if activation not in activations:
        raise PolicyError(f"unknown activation {activation!r}; known: {', '.join(activations)}")
    layers: list[Any] = []
    for i, (fan_in, fan_out) in enumerate(zip(sizes[:-1], sizes[1:], strict=True)):
        layers.append(torch.nn.Linear(fan_in, fan_out))
        if i < len(sizes) - 2:
            layers.append(activations[activation]())
    return torch.nn.Sequential(*layers)


class CheckpointPolicy:
    """The greedy policy stored in a checkpoint.

    metadata["policy"] = {"observation_keys": [...], "network": {"sizes": [...],
    "activation": "relu"}, "action": {"kind": "continuous", "low": [...], "high": [...]} or
    {"kind": "discrete"}}; tensors "policy.<parameter>" hold the network's weights. A
    continuous network's output is squashed by tanh into [low, high]; a discrete one's argmax
    is the action.
    """

    def __init__(self, path: str | os.PathLike, task: str | None = None) -> None:
        import torch

        tensors, metadata = load_checkpoint(path)
        self.name = str(path)
        self.metadata = metadata
        if task is not None and metadata.get("task") not in (None, task):
            raise PolicyError(f"checkpoint {path} is for task {metadata['task']!r}, not {task!r}")
        try:
            spec = metadata["policy"]
            self._keys = list(spec["observation_keys"])
            self._action = spec["action"]
            self._network = build_mlp(list(spec["network"]["sizes"]), spec["network"]["activation"])
            weights = {
                name.removeprefix("policy."): tensor
                for name, tensor in tensors.items()
                if name.startswith("policy.")
            }
            self._network.load_state_dict(weights)
        except (KeyError, TypeError, RuntimeError) as error:
            raise PolicyError(f"corrupt checkpoint {path}: bad policy section ({error})") from None
        self._network.eval()
        self._torch = torch

    def reset(self, env: Any, seed: int | None) -> None:
        return None

    def __call__(self, observation: Mapping[str, np.ndarray]) -> np.ndarray:
        flat = np.concatenate([np.ravel(observation[key]) for key in self._keys])
        with self._torch.no_grad():
            output = self._network(self._torch.as_tensor(flat, dtype=self._torch.float32))
        values = output.numpy().astype(np.float64)
        if self._action["kind"] == "discrete":
            return np.array(int(np.argmax(values)))
        low, high = np.asarray(self._action["low"]), np.asarray(self._action["high"])
        return low + (np.tanh(values) + 1.0) * (high - low) / 2.0


# -- Resolution. -----------------------------------------------------------------------------


def _baseline(task: str) -> Policy:
    from mjland import controllers

    domain, _, name = task.partition("/")
    baseline = controllers.BASELINES.get((domain, name))
    if baseline is None:
        raise PolicyError(f"no baseline controller for {task}")
    return baseline()


def _from_module(spec: str) -> Policy:
    module_name, _, attribute = spec.partition(":")
    try:
        target = getattr(importlib.import_module(module_name), attribute)
    except (ImportError, AttributeError) as error:
        raise PolicyError(f"cannot import policy {spec!r}: {error}") from None
    if isinstance(target, type):
        target = target()
    if not callable(target):
        raise PolicyError(f"policy {spec!r} is not callable")
    return FunctionPolicy(target, spec)


def pretrained_path(task: str) -> Path:
    """Returns where the shipped policy of a task lives (it may not exist yet)."""
    return _pretrained_dir() / f"{task.replace('/', '_')}.safetensors"


def resolve(spec: str, task: str) -> Policy:
    """Returns the policy named by `spec` for `task` ("domain/task").

    spec: "pid" / "scripted" (the task's baseline), "random", "pretrained" (the shipped
    policy), a checkpoint path (*.safetensors), or "module:callable".
    """
    if spec in BASELINE_NAMES:
        return _baseline(task)
    if spec == "random":
        return RandomPolicy()
    if spec == "pretrained":
        path = pretrained_path(task)
        if not path.is_file():
            from mjland.tasks import ALL_TASKS

            names = (f"{domain}/{name}" for domain, name in ALL_TASKS)
            available = ", ".join(n for n in names if pretrained_path(n).is_file()) or "none yet"
            raise PolicyError(f"no pretrained policy shipped for {task}; available: {available}")
        return CheckpointPolicy(path, task)
    if spec.endswith(".safetensors") or os.sep in spec or Path(spec).exists():
        return CheckpointPolicy(spec, task)
    if ":" in spec:
        return _from_module(spec)
    raise PolicyError(
        f"unknown policy {spec!r}; expected pid, scripted, random, pretrained, "
        "a checkpoint path (*.safetensors) or module:callable"
    )

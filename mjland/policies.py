"""Policies by name (baseline, random, checkpoint, pretrained, module:callable) and checkpoint I/O.

A policy has `reset(env, seed)`, called at each episode start with the dm_control env, and
`__call__(observation) -> action`. Checkpoints are one safetensors file: every tensor, plus the
JSON metadata under the header key "mjland"; they are written atomically and read without
pickle.
"""

from __future__ import annotations

import functools
import importlib
import json
import os
import tempfile
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, Protocol

import numpy as np

_METADATA_KEY = "mjland"
_FILE_MODE = 0o644  # what open() would give: mkstemp's files are private (0o600)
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
    from safetensors.torch import save_file

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    contiguous = {name: tensor.detach().cpu().contiguous() for name, tensor in tensors.items()}
    fd, temporary = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        os.close(fd)
        metadata_text = json.dumps(metadata, sort_keys=True)
        save_file(contiguous, temporary, metadata={_METADATA_KEY: metadata_text})
        with open(temporary, "rb+") as handle:
            os.fsync(handle.fileno())
        os.chmod(temporary, _FILE_MODE)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
    return path


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Writes a text file atomically (temporary file in the same folder, fsync, rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, temporary = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(temporary, _FILE_MODE)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
    return path


def load_checkpoint(path: str | os.PathLike) -> tuple[dict[str, Any], dict]:
    """Returns (tensors, metadata) of a checkpoint; PolicyError when missing or corrupt."""
    from safetensors import SafetensorError
    from safetensors.torch import load_file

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
    import torch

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


# -- Networks. -------------------------------------------------------------------------------
#
# One definition of each architecture, shared by training (mjland.train) and CheckpointPolicy:
# a checkpoint's metadata["policy"]["network"] rebuilds the module its weights belong to.

_ACTIVATIONS = ("relu", "tanh", "elu")


def _activation(name: str) -> Any:
    import torch

    layers = {"relu": torch.nn.ReLU, "tanh": torch.nn.Tanh, "elu": torch.nn.ELU}
    if name not in layers:
        raise PolicyError(f"unknown activation {name!r}; known: {', '.join(_ACTIVATIONS)}")
    return layers[name]()


def build_mlp(sizes: list[int], activation: str = "relu", activate_last: bool = False) -> Any:
    """Returns a torch MLP with the given layer sizes (input, hidden..., output).

    The activation follows every layer but the last (and the last too with activate_last).
    """
    import torch

    _activation(activation)
    layers: list[Any] = []
    for i, (fan_in, fan_out) in enumerate(zip(sizes[:-1], sizes[1:], strict=True)):
        layers.append(torch.nn.Linear(fan_in, fan_out))
        if activate_last or i < len(sizes) - 2:
            layers.append(_activation(activation))
    return torch.nn.Sequential(*layers)


def _conv_torso(shape: list[int], cnn: Mapping[str, Any], activation: str) -> tuple[Any, int]:
    """Returns a convolutional torso for an image (H, W) or (H, W, C) and its output width."""
    import torch

    channels = 1 if len(shape) == 2 else int(shape[2])
    layers: list[Any] = []
    for out, kernel, stride in zip(cnn["channels"], cnn["kernels"], cnn["strides"], strict=True):
        layers += [torch.nn.Conv2d(channels, out, kernel, stride), _activation(activation)]
        channels = out
    layers.append(torch.nn.Flatten())
    torso = torch.nn.Sequential(*layers)
    with torch.no_grad():
        width = torso(torch.zeros(1, 1 if len(shape) == 2 else shape[2], shape[0], shape[1]))
    return torso, int(width.shape[-1])


def _input_scale(scale: Any, shape: Sequence[int]) -> float | tuple[float, ...]:
    """Returns an input's scale: one number, or one per element of a vector input."""
    if isinstance(scale, int | float):
        return float(scale)
    values = tuple(float(v) for v in scale)
    if len(shape) != 1 or len(values) != shape[0]:
        raise PolicyError(f"an input of shape {list(shape)} cannot take {len(values)} scales")
    return values


@functools.cache
def network_class() -> type:
    """Returns the Network module class (defined on first use: importing policies stays light)."""
    import torch

    class Network(torch.nn.Module):
        """Inputs in spec order -> CNN torsos (images) + flattened scalars -> MLP -> head.

        spec = {"inputs": [[key, shape, scale], ...], "cnn": {"channels", "kernels",
        "strides"} or None, "hidden": [...], "activation": "relu", "head": "linear" |
        "dueling", "outputs": int}. Inputs of two or more dimensions are images (H, W) or
        (H, W, C), multiplied by `scale` (e.g. 1 / far clip) and fed to their own CNN; the
        others are flattened, scaled (a number, or one per element of a vector input) and
        concatenated beside the CNN features. The dueling
        head is Q = V + A - mean(A) (the counter-drone paper's 'avg'). Any leading batch
        dimensions are kept; float64 inputs are cast to float32.
        """

        def __init__(self, spec: Mapping[str, Any]) -> None:
            super().__init__()
            self.spec = dict(spec)
            self.inputs = [
                (str(k), [int(d) for d in shape], _input_scale(s, shape))
                for k, shape, s in spec["inputs"]
            ]
            activation = spec.get("activation", "relu")
            self.cnns = torch.nn.ModuleList()
            width = 0
            for _, shape, _ in self.inputs:
                if len(shape) >= 2:
                    if not spec.get("cnn"):
                        raise PolicyError("an image input needs a 'cnn' section in the network")
                    torso, features = _conv_torso(shape, spec["cnn"], activation)
                    self.cnns.append(torso)
                    width += features
                else:
                    width += int(np.prod(shape))
            hidden = [int(h) for h in spec.get("hidden", [])]
            self.mlp = build_mlp([width, *hidden], activation, activate_last=True)
            features = hidden[-1] if hidden else width
            outputs = int(spec["outputs"])
            self.dueling = spec.get("head", "linear") == "dueling"
            if spec.get("head", "linear") not in ("linear", "dueling"):
                raise PolicyError(f"unknown head {spec['head']!r}; known: linear, dueling")
            if self.dueling:
                self.value = torch.nn.Linear(features, 1)
                self.advantage = torch.nn.Linear(features, outputs)
            else:
                self.head = torch.nn.Linear(features, outputs)

        def forward(self, *tensors: Any) -> Any:
            parts, cnns, lead = [], iter(self.cnns), None
            for tensor, (_, shape, scale) in zip(tensors, self.inputs, strict=True):
                lead = tensor.shape[: tensor.dim() - len(shape)]
                x = tensor.reshape(-1, *shape).float()
                x = x * (scale if isinstance(scale, float) else x.new_tensor(scale))
                if len(shape) >= 2:
                    x = x.unsqueeze(1) if len(shape) == 2 else x.permute(0, 3, 1, 2)
                    parts.append(next(cnns)(x))
                else:
                    parts.append(x.reshape(x.shape[0], -1))
            features = self.mlp(torch.cat(parts, dim=-1))
            if self.dueling:
                advantage = self.advantage(features)
                out = self.value(features) + advantage - advantage.mean(dim=-1, keepdim=True)
            else:
                out = self.head(features)
            return out.reshape(*lead, out.shape[-1])

    return Network


def build_network(spec: Mapping[str, Any]) -> Any:
    """Returns the torch module a network spec describes (see Network for the spec)."""
    return network_class()(spec)


class NetworkPolicy:
    """The greedy policy of a network over observation dicts.

    action = {"kind": "discrete"} (argmax) or {"kind": "continuous", "low", "high"} (the
    network's output squashed by tanh into [low, high]). A network built from a spec with
    "inputs" takes them one tensor each; a legacy {"sizes": [...]} MLP takes `keys`
    concatenated.
    """

    def __init__(
        self,
        network: Any,
        keys: list[str],
        action: Mapping[str, Any],
        name: str = "network",
        control_timestep: float | None = None,
    ) -> None:
        import torch

        self._network, self._keys, self._action, self.name = network, list(keys), action, name
        self._separate = hasattr(network, "inputs")
        self._torch = torch
        self.control_timestep = control_timestep
        self._hold, self._calls, self._last = 1, 0, None

    def reset(self, env: Any, seed: int | None) -> None:
        """Starts an episode; a policy trained at a longer control step holds each action.

        A network trained with `control_timestep` k times the env's acts on every k-th step and
        repeats its action in between: the same physics as the training env, which ran k times
        the physics steps per action (k must be a whole number).
        """
        self._calls, self._last = 0, None
        self._hold = 1
        if self.control_timestep is None:
            return
        source = env if hasattr(env, "control_timestep") else env.unwrapped.dm_env  # Gymnasium
        env_timestep = float(source.control_timestep())
        ratio = self.control_timestep / env_timestep
        if ratio < 1.0 - 1e-6 or abs(ratio - round(ratio)) > 1e-6:
            raise PolicyError(
                f"{self.name} acts every {self.control_timestep:g} s, which is not a whole "
                f"multiple of this env's {env_timestep:g} s control step"
            )
        self._hold = round(ratio)

    def values(self, observation: Mapping[str, np.ndarray]) -> np.ndarray:
        """Returns the network's raw output for one observation."""
        torch = self._torch
        with torch.no_grad():
            if self._separate:
                inputs = [torch.as_tensor(np.asarray(observation[k])) for k in self._keys]
                output = self._network(*inputs)
            else:
                flat = np.concatenate([np.ravel(observation[key]) for key in self._keys])
                output = self._network(torch.as_tensor(flat, dtype=torch.float32))
        return output.cpu().numpy().astype(np.float64)

    def __call__(self, observation: Mapping[str, np.ndarray]) -> np.ndarray:
        if self._last is not None and self._calls % self._hold:
            self._calls += 1
            return self._last
        self._calls += 1
        self._last = self.act(observation)
        return self._last

    def act(self, observation: Mapping[str, np.ndarray]) -> np.ndarray:
        """Returns the greedy action for one observation (no holding)."""
        values = self.values(observation)
        if self._action["kind"] == "discrete":
            return np.array(int(np.argmax(values)))
        low, high = np.asarray(self._action["low"]), np.asarray(self._action["high"])
        return low + (np.tanh(values) + 1.0) * (high - low) / 2.0


class CheckpointPolicy(NetworkPolicy):
    """The greedy policy stored in a checkpoint.

    metadata["policy"] = {"observation_keys": [...], "network": <spec>, "action":
    {"kind": "continuous", "low": [...], "high": [...]} or {"kind": "discrete"}}; tensors
    "policy.<parameter>" hold the network's weights. The spec is either a Network spec
    (build_network: MLP, dueling head, CNN torsos fused with scalars) or the legacy
    {"sizes": [...], "activation": "relu"} MLP over the concatenated observation keys. A
    continuous network's output is squashed by tanh into [low, high]; a discrete one's argmax
    is the action. An optional "control_timestep" (s) is the step the network was trained at:
    on an env with a shorter control step it holds each action (NetworkPolicy.reset).
    """

    def __init__(self, path: str | os.PathLike, task: str | None = None) -> None:
        tensors, metadata = load_checkpoint(path)
        self.metadata = metadata
        if task is not None and metadata.get("task") not in (None, task):
            raise PolicyError(f"checkpoint {path} is for task {metadata['task']!r}, not {task!r}")
        try:
            spec = metadata["policy"]
            keys = list(spec["observation_keys"])
            network_spec = spec["network"]
            if "sizes" in network_spec:
                network = build_mlp(list(network_spec["sizes"]), network_spec["activation"])
            else:
                network = build_network(network_spec)
            weights = {
                name.removeprefix("policy."): tensor
                for name, tensor in tensors.items()
                if name.startswith("policy.")
            }
            network.load_state_dict(weights)
        except (KeyError, TypeError, ValueError, RuntimeError) as error:
            raise PolicyError(f"corrupt checkpoint {path}: bad policy section ({error})") from None
        network.eval()
        super().__init__(network, keys, spec["action"], str(path), spec.get("control_timestep"))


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

"""Policy networks: one definition of each architecture, for training and for loading.

A checkpoint's metadata["policy"]["network"] is a Network spec that rebuilds the module its
weights belong to (MLP, dueling head, CNN torsos fused with scalars), so mjland.train and
`--policy PATH` run the same network.
"""

from __future__ import annotations

import collections
import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import torch

from mjland.policies.checkpoints import PolicyError, load_checkpoint

_ACTIVATIONS = ("relu", "tanh", "elu")


def _activation(name: str) -> torch.nn.Module:
    layers = {"relu": torch.nn.ReLU, "tanh": torch.nn.Tanh, "elu": torch.nn.ELU}
    if name not in layers:
        raise PolicyError(f"unknown activation {name!r}; known: {', '.join(_ACTIVATIONS)}")
    return layers[name]()


def build_mlp(
    sizes: list[int], activation: str = "relu", activate_last: bool = False
) -> torch.nn.Sequential:
    """Returns a torch MLP with the given layer sizes (input, hidden..., output).

    The activation follows every layer but the last (and the last too with activate_last).
    """
    _activation(activation)
    layers: list[Any] = []
    for i, (fan_in, fan_out) in enumerate(zip(sizes[:-1], sizes[1:], strict=True)):
        layers.append(torch.nn.Linear(fan_in, fan_out))
        if activate_last or i < len(sizes) - 2:
            layers.append(_activation(activation))
    return torch.nn.Sequential(*layers)


def _conv_torso(shape: list[int], cnn: Mapping[str, Any], activation: str) -> tuple[Any, int]:
    """Returns a convolutional torso for an image (H, W) or (H, W, C) and its output width."""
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


def is_image_shape(shape: Sequence[int]) -> bool:
    """Returns whether an input of this (per-world) shape is an image: two or more axes, which
    a CNN torso reads; vectors feed the MLP flattened."""
    return len(shape) >= 2


def stacked_shape(shape: Sequence[int], frames: int) -> list[int]:
    """Returns the shape a network reads of an observation of `shape` on a frame stack of
    `frames`: a vector's d elements k times side by side (k * d), an image's channels k times
    along its last axis (H, W, k * C; a one-channel (H, W) image becomes (H, W, k)); with one
    frame, the observation's own shape."""
    shape = [int(d) for d in shape]
    if frames == 1:
        return shape
    if not is_image_shape(shape):
        return [int(np.prod(shape)) * frames]
    channels = shape[2] if len(shape) > 2 else 1
    return [shape[0], shape[1], channels * frames]


def stack_frames(frames: Sequence[np.ndarray]) -> np.ndarray:
    """Returns observations of one key, oldest first, side by side as `stacked_shape` lays them
    out: vectors concatenated, images along their channels."""
    if frames[0].ndim == 2:  # a one-channel image: its channel axis made
        return np.stack(frames, axis=-1)
    return np.concatenate(frames, axis=-1)


def _input_scale(scale: Any, shape: Sequence[int]) -> float | tuple[float, ...]:
    """Returns an input's scale: one number, or one per element of a vector input."""
    if isinstance(scale, int | float):
        return float(scale)
    values = tuple(float(v) for v in scale)
    if len(shape) != 1 or len(values) != shape[0]:
        raise PolicyError(f"an input of shape {list(shape)} cannot take {len(values)} scales")
    return values


class Network(torch.nn.Module):
    """Inputs in spec order -> CNN torsos (images) + flattened scalars -> MLP -> head.

    spec = {"inputs": [[key, shape, scale(, offset)], ...], "cnn": {"channels", "kernels",
    "strides"} or None, "hidden": [...], "activation": "relu", "head": "linear" |
    "dueling" | "gaussian", "outputs": int}. Inputs of two or more dimensions are images (H, W) or
    (H, W, C), multiplied by `scale` (e.g. 1 / far clip) and fed to their own CNN; the
    others are flattened, shifted by `offset` when given, scaled (a number, or one per element
    of a vector input) and concatenated beside the CNN features. The dueling
    head is Q = V + A - mean(A) (the counter-drone paper's 'avg'). The gaussian head (SAC,
    PPO) holds a location and a raw scale per output: `forward` gives the location, the
    greedy action's pre-tanh value, and `loc_scale` both (TorchRL's NormalParamExtractor
    turns the raw scale into a positive one). Any leading batch
    dimensions are kept; float64 inputs are cast to float32.
    """

    def __init__(self, spec: Mapping[str, Any]) -> None:
        super().__init__()
        self.spec = dict(spec)
        self.inputs = [
            (str(entry[0]), [int(d) for d in entry[1]], _input_scale(entry[2], entry[1]))
            for entry in spec["inputs"]
        ]
        # An optional fourth entry per input is the offset subtracted before scaling.
        self.offsets = [
            _input_scale(entry[3], entry[1]) if len(entry) > 3 else 0.0 for entry in spec["inputs"]
        ]
        self._widths = [int(np.prod(shape)) for _, shape, _ in self.inputs]
        self._flat_cache: tuple[torch.Tensor, torch.Tensor] | None = None
        activation = spec.get("activation", "relu")
        self.cnns = torch.nn.ModuleList()
        width = 0
        for _, shape, _ in self.inputs:
            if is_image_shape(shape):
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
        head = spec.get("head", "linear")
        if head not in ("linear", "dueling", "gaussian"):
            raise PolicyError(f"unknown head {head!r}; known: linear, dueling, gaussian")
        self.dueling, self.gaussian = head == "dueling", head == "gaussian"
        if self.dueling:
            self.value = torch.nn.Linear(features, 1)
            self.advantage = torch.nn.Linear(features, outputs)
        else:
            self.head = torch.nn.Linear(features, 2 * outputs if self.gaussian else outputs)

    def forward(self, *tensors: Any) -> Any:
        out = self.loc_scale(*tensors)
        return out[..., : out.shape[-1] // 2] if self.gaussian else out

    def loc_scale(self, *tensors: Any) -> Any:
        """Returns the head's whole output: with the gaussian head, locations then raw scales."""
        if not self.cnns:  # vectors alone: one shift and one scale over all of them
            lead = tensors[0].shape[: tensors[0].dim() - len(self.inputs[0][1])]
            flat = [t.reshape(-1, width) for t, width in zip(tensors, self._widths, strict=True)]
            x = torch.cat(flat, dim=-1).float()
            offset, scale = self._flat(x)
            features = self.mlp((x - offset) * scale)
            return self._head(features, lead)
        parts, cnns, lead = [], iter(self.cnns), None
        for tensor, (_, shape, scale), offset in zip(
            tensors, self.inputs, self.offsets, strict=True
        ):
            lead = tensor.shape[: tensor.dim() - len(shape)]
            x = tensor.reshape(-1, *shape).float()
            if offset != 0.0:
                x = x - (offset if isinstance(offset, float) else x.new_tensor(offset))
            x = x * (scale if isinstance(scale, float) else x.new_tensor(scale))
            if is_image_shape(shape):
                x = x.unsqueeze(1) if len(shape) == 2 else x.permute(0, 3, 1, 2)
                parts.append(next(cnns)(x))
            else:
                parts.append(x.reshape(x.shape[0], -1))
        return self._head(self.mlp(torch.cat(parts, dim=-1)), lead)

    def _head(self, features: torch.Tensor, lead: Any) -> torch.Tensor:
        if self.dueling:
            advantage = self.advantage(features)
            out = self.value(features) + advantage - advantage.mean(dim=-1, keepdim=True)
        else:
            out = self.head(features)
        return out.reshape(*lead, out.shape[-1])

    def _flat(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Returns the (offset, scale) vectors of all vector inputs side by side, made once
        per device (plain attributes, not buffers: the state dict stays the weights alone)."""
        if self._flat_cache is None or self._flat_cache[0].device != x.device:
            offsets, scales = [], []
            for (_, _, scale), offset, width in zip(
                self.inputs, self.offsets, self._widths, strict=True
            ):
                for values, out in ((offset, offsets), (scale, scales)):
                    out.extend([values] * width if isinstance(values, float) else values)
            self._flat_cache = (x.new_tensor(offsets), x.new_tensor(scales))
        return self._flat_cache


def build_network(spec: Mapping[str, Any]) -> Network:
    """Returns the torch module a network spec describes (see Network for the spec)."""
    return Network(spec)


class NetworkPolicy:
    """The greedy policy of a network over observation dicts.

    The network takes the observation's `keys` one tensor each, in its spec's order. action =
    {"kind": "discrete"} (argmax) or {"kind": "continuous", "low", "high"} (the network's
    output squashed by tanh into [low, high]). A network trained on a frame stack of k
    (`frame_stack`: TorchRL's CatFrames in the training env) reads each input as its last k
    observations side by side, oldest first (images along their channels); the policy keeps
    them (`stack`).
    """

    def __init__(
        self,
        network: Network,
        keys: list[str],
        action: Mapping[str, Any],
        name: str = "network",
        control_timestep: float | None = None,
        frame_stack: int = 1,
    ) -> None:
        self._network, self._keys, self._action, self.name = network, list(keys), action, name
        self.control_timestep = control_timestep
        self.frame_stack = int(frame_stack)
        if self.frame_stack < 1:
            raise PolicyError(f"{name}: frame_stack must be >= 1, got {frame_stack}")
        self._hold, self._calls, self._last = 1, 0, None
        self._frames: dict[str, collections.deque] | None = None

    def reset(self, env: Any, seed: int | None) -> None:
        """Starts an episode; a policy trained at a longer control step holds each action.

        A network trained with `control_timestep` k times the env's acts on every k-th step and
        repeats its action in between: the same physics as the training env, which ran k times
        the physics steps per action (k must be a whole number).
        """
        self._calls, self._last, self._frames = 0, None, None
        self._hold = 1
        source = env if hasattr(env, "control_timestep") else env.unwrapped.dm_env  # Gymnasium
        self._check_specs(source)
        if self.control_timestep is None:
            return
        env_timestep = float(source.control_timestep())
        ratio = self.control_timestep / env_timestep
        if ratio < 1.0 - 1e-6 or abs(ratio - round(ratio)) > 1e-6:
            raise PolicyError(
                f"{self.name} acts every {self.control_timestep:g} s, which is not a whole "
                f"multiple of this env's {env_timestep:g} s control step"
            )
        self._hold = round(ratio)

    @property
    def network(self) -> Any:
        """The torch module the policy runs."""
        return self._network

    @property
    def keys(self) -> list[str]:
        """The observation keys the network reads, in its inputs' order."""
        return list(self._keys)

    @property
    def action(self) -> Mapping[str, Any]:
        """The action section: {"kind": "discrete"} or {"kind": "continuous", "low", "high"}."""
        return self._action

    def _declared(self) -> tuple[list[tuple[str, list[int]]], int] | None:
        """Returns the (key, shape) inputs and the action size the policy declares, or None."""
        if not isinstance(self._network, Network):
            return None
        inputs = [(key, shape) for key, shape, _ in self._network.inputs]
        return inputs, int(self._network.spec["outputs"])

    def _check_specs(self, env: Any) -> None:
        """Raises PolicyError unless the network reads the env's observations and acts in its
        action space (a checkpoint of another task, or of another version of it). Shapes and
        action sizes are checked for a policy that declares them (`_declared`)."""
        observed = env.observation_spec()
        for key in self._keys:
            if key not in observed:
                raise PolicyError(f"{self.name} reads {key!r}, which this task does not observe")
        declared = self._declared()
        if declared is None:
            return
        inputs, outputs = declared
        for key, shape in inputs:
            seen = stacked_shape(observed[key].shape, self.frame_stack)
            if seen != list(shape):
                raise PolicyError(
                    f"{self.name} reads {key!r} of shape {list(shape)}, this task observes "
                    f"{list(observed[key].shape)}"
                    + (f" ({self.frame_stack} of them stacked)" if self.frame_stack > 1 else "")
                )
        spec = env.action_spec()
        discrete = self._action["kind"] == "discrete"
        if discrete != hasattr(spec, "num_values"):
            kind = "discrete" if discrete else "continuous"
            raise PolicyError(f"{self.name} gives {kind} actions, which this task does not take")
        expected = spec.num_values if discrete else int(np.prod(spec.shape))
        if outputs != expected:
            raise PolicyError(
                f"{self.name} gives {outputs} action values, this task takes {expected}"
            )

    def values(self, observation: Mapping[str, np.ndarray]) -> np.ndarray:
        """Returns the network's raw output for one observation."""
        with torch.no_grad():
            inputs = [torch.as_tensor(np.asarray(observation[k])) for k in self._keys]
            output = self._network(*inputs)
        return output.cpu().numpy().astype(np.float64)

    def __call__(self, observation: Mapping[str, np.ndarray]) -> np.ndarray:
        if self._last is not None and self._calls % self._hold:
            self._calls += 1
            return self._last
        self._calls += 1
        self._last = self.act(self.stack(observation))
        return self._last

    def stack(self, observation: Mapping[str, np.ndarray]) -> Mapping[str, np.ndarray]:
        """Returns the observation the network reads at this decision: with a frame stack of
        k, each input's last k observations side by side, oldest first (`stack_frames`: images
        along their channels), the episode's first standing in for those before it
        (CatFrames' padding="same"). Each call is one decision of the episode `reset`
        started."""
        k = self.frame_stack
        if k == 1:
            return observation
        if self._frames is None:
            declared = self._declared()
            if declared is None:
                raise PolicyError(
                    f"{self.name}: a frame stack needs a network that declares its inputs"
                )
            first = {key: np.array(observation[key]) for key, _ in declared[0]}
            self._frames = {key: collections.deque([v] * k, maxlen=k) for key, v in first.items()}
        else:
            for key, frames in self._frames.items():
                frames.append(np.array(observation[key]))
        out = dict(observation)
        out.update({key: stack_frames(frames) for key, frames in self._frames.items()})
        return out

    def act(self, observation: Mapping[str, np.ndarray]) -> np.ndarray:
        """Returns the greedy action for one observation as the network reads it (no holding,
        no frame stack: `stack` makes that observation)."""
        values = self.values(observation)
        if self._action["kind"] == "discrete":
            return np.array(int(np.argmax(values)))
        low, high = np.asarray(self._action["low"]), np.asarray(self._action["high"])
        return low + (np.tanh(values) + 1.0) * (high - low) / 2.0


class CheckpointPolicy(NetworkPolicy):
    """The greedy policy stored in a checkpoint.

    metadata["policy"] = {"observation_keys": [...], "network": <Network spec>, "action":
    {"kind": "continuous", "low": [...], "high": [...]} or {"kind": "discrete"}}; tensors
    "policy.<parameter>" hold the network's weights. An optional "control_timestep" (s) is the
    step the network was trained at: on an env with a shorter control step it holds each
    action (NetworkPolicy.reset); an optional "frame_stack" (k > 1) the observations each
    input holds (NetworkPolicy.stack).
    """

    def __init__(self, path: str | os.PathLike, task: str | None = None) -> None:
        tensors, metadata = load_checkpoint(path)
        self.metadata = metadata
        if task is not None and metadata.get("task") not in (None, task):
            raise PolicyError(f"checkpoint {path} is for task {metadata['task']!r}, not {task!r}")
        try:
            spec = metadata["policy"]
            keys = list(spec["observation_keys"])
            network = build_network(spec["network"])
            _check_action(spec["action"], int(spec["network"]["outputs"]))
            weights = {
                name.removeprefix("policy."): tensor
                for name, tensor in tensors.items()
                if name.startswith("policy.")
            }
            network.load_state_dict(weights)
        except (KeyError, TypeError, ValueError, RuntimeError, AttributeError, IndexError) as error:
            raise PolicyError(f"corrupt checkpoint {path}: bad policy section ({error})") from None
        network.eval()
        super().__init__(
            network,
            keys,
            spec["action"],
            str(path),
            spec.get("control_timestep"),
            spec.get("frame_stack", 1),
        )


def _check_action(action: Any, outputs: int) -> None:
    """Raises ValueError unless an action section is {"kind": "discrete"} or a continuous one
    with `outputs` lower and upper bounds."""
    kind = action.get("kind") if isinstance(action, Mapping) else None
    if kind == "discrete":
        return
    if kind != "continuous":
        raise ValueError(f"action kind {kind!r} is neither discrete nor continuous")
    for bound in ("low", "high"):
        values = action.get(bound)
        if not isinstance(values, list) or len(values) != outputs:
            raise ValueError(f"a continuous action needs {outputs} {bound} bounds, got {values!r}")

"""Recipes: every training setting declared once, with its default and a line of doc.

A recipe is a flat YAML file in configs/ with top-level `algorithm`, `seed`, `device` and one
section per component. It states only what differs from the defaults declared here (and in
each algorithm's module): a Double-DQN recipe is a task and `loss: {double: true}`. Loading
checks every key and value against the declarations and says which field is wrong and what
it expects; `section.key=value` overrides (values parsed as YAML) are checked the same way.

    name, recipe = load_recipe("rocket_discrete_dqn", ["loss.double=true"])
    recipe.loss.gamma, recipe.env.task
"""

from __future__ import annotations

import dataclasses
import math
import re
import time
import types
import typing
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Literal

import torch
import yaml

CONFIG_DIR = Path(__file__).resolve().parent / "configs"
TRAINING_SEED_MIN = 2**30  # (-) evaluation uses seeds from 0 up: training never meets them
# (-) world, worker and demonstration seeds add up to 2**29 + a few thousand to it, and
# numpy's seeds end at 2**32 - 1
TRAINING_SEED_MAX = 3 * 2**30
# The rocket paper's networks (hidden layers): V1 2x128, V2 2x256, V3 and V4 512-256-128.
NETWORK_PRESETS = {
    "V1": [128, 128],
    "V2": [256, 256],
    "V3": [512, 256, 128],
    "V4": [512, 256, 128],
}
_NUMBER = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")  # YAML 1.1 reads 1e-4 as text


class RecipeError(ValueError):
    """A recipe or an override that cannot be used: unknown name or key, wrong type."""


class TrainingError(RuntimeError):
    """Training cannot go on (a collector worker died, a run folder is not resumable)."""


@dataclasses.dataclass(frozen=True)
class Range:
    """The numbers a field takes: low <= x <= high, and x > above (None: no bound)."""

    low: float | None = None
    high: float | None = None
    above: float | None = None

    def holds(self, value: Any) -> bool:
        """Whether a number (or every number of a list) lies in the range."""
        if isinstance(value, list):
            return all(self.holds(v) for v in value)
        if not isinstance(value, int | float) or isinstance(value, bool):
            return True  # a preset name or null: its type was checked
        return (
            math.isfinite(value)
            and (self.low is None or value >= self.low)
            and (self.high is None or value <= self.high)
            and (self.above is None or value > self.above)
        )

    def __str__(self) -> str:
        def number(x: float) -> str:
            return str(int(x)) if float(x).is_integer() else f"{x:g}"

        bounds = [f">= {number(self.low)}"] if self.low is not None else []
        bounds += [f"> {number(self.above)}"] if self.above is not None else []
        bounds += [f"<= {number(self.high)}"] if self.high is not None else []
        return " and ".join(bounds) or "finite"


_ANY = Range()


def doc(
    default: Any,
    text: str,
    low: float | None = None,
    high: float | None = None,
    above: float | None = None,
) -> Any:
    """Declares a recipe field: its default (copied for lists and dicts), one line of doc and
    the range its numbers take (every element of a list): low <= x <= high, x > above."""
    metadata = {"doc": text, "range": Range(low, high, above)}
    if isinstance(default, list | dict):
        return dataclasses.field(default_factory=lambda: type(default)(default), metadata=metadata)
    return dataclasses.field(default=default, metadata=metadata)


def section(factory: Any, text: str) -> Any:
    """Declares a recipe section: its dataclass (with the algorithm's defaults) and its doc."""
    return dataclasses.field(default_factory=factory, metadata={"doc": text})


# -- Sections every algorithm has. ------------------------------------------------------------


@dataclasses.dataclass
class Env:
    """The task trained on and how many worlds collect it."""

    task: str = doc("", "DOMAIN/TASK")
    num_envs: int = doc(16, "worlds per collector (one batched env)", low=1)
    task_kwargs: dict = doc({}, "task keyword arguments (reward, sea_state, ...)")
    environment_kwargs: dict = doc(
        {}, "dm_control Environment arguments (time_limit, control_timestep)"
    )
    reward_scale: float = doc(
        1.0, "factor on the rewards learned from (logs keep the task's)", above=0
    )
    frame_stack: int = doc(
        1,
        "observations each input holds, oldest first, images along their channels (TorchRL's "
        "CatFrames); 1: the last",
        low=1,
    )


@dataclasses.dataclass
class Collector:
    """TorchRL's Collector (local) or RayCollector (ray) and the frame budget."""

    backend: Literal["local", "ray"] = doc(
        "local", "local: one process; ray: TorchRL's RayCollector"
    )
    num_workers: int = doc(1, "ray: collector actors, each owning a batched env", low=1)
    ray_address: str | None = doc(None, "ray: cluster address (auto, HOST:6379); null: local")
    frames_per_batch: int = doc(256, "frames per collected batch (all worlds together)", low=1)
    total_frames: int = doc(512000, "frames to train for", low=1)
    init_random_frames: int = doc(5120, "uniform random actions before the policy acts", low=0)
    timeout_s: float = doc(300.0, "ray: fail when no batch arrives for this long (s)", above=0)


@dataclasses.dataclass
class ReplayBuffer:
    """TorchRL's TensorDictReplayBuffer on a LazyTensorStorage."""

    size: int = doc(200000, "transitions kept (demonstrations included)", low=1)
    batch_size: int = doc(128, "transitions per update", low=1)
    prioritized: bool = doc(False, "prioritized replay (Schaul et al. 2016)")
    alpha: float = doc(0.6, "prioritized: priority exponent", low=0, high=1)
    beta: float = doc(0.4, "prioritized: importance-sampling exponent", low=0, high=1)
    beta_end: float | None = doc(
        None,
        "prioritized: beta annealed linearly to this by total_frames (null: fixed)",
        low=0,
        high=1,
    )
    priority_eps: float = doc(1e-6, "prioritized: added to |TD error|", above=0)
    checkpoint: bool = doc(True, "save the buffer with each checkpoint (else resume refills)")
    image_dtype: Literal["float32", "float16"] = doc(
        "float32",
        "how float images (depth) are stored: float16 halves their bytes, cast back to float32 "
        "when sampled (11 significant bits: 1 cm at 20 m)",
    )


@dataclasses.dataclass
class Logger:
    """The run folder, its logs and how often it checkpoints."""

    dir: str | None = doc(None, "run folder (default runs/<recipe>-<timestamp>)")
    tensorboard: bool = doc(True, "also log to TensorBoard when it is installed")
    checkpoint_interval: int = doc(50000, "frames between checkpoints", low=1)


@dataclasses.dataclass
class Eval:
    """Evaluations during training (mjland.evaluate), on seeds no card reports."""

    interval: int = doc(50000, "frames between evaluations (0: only at the end)", low=0)
    episodes: int = doc(20, "episodes per evaluation", low=1)
    seed: int = doc(0, "evaluation seed: episode i uses random = seed + i", low=0)
    task_kwargs: dict = doc({}, "task keyword arguments for evaluation")


@dataclasses.dataclass
class Recipe:
    """What every recipe holds; an algorithm's module subclasses it with its own sections."""

    algorithm: str = doc("", "which algorithm trains (ddpg, dqn, sac, ppo)")
    seed: int = doc(
        TRAINING_SEED_MIN,
        f"training seed, within [2**30, 3 * 2**30] ({TRAINING_SEED_MIN}, {TRAINING_SEED_MAX})",
        low=TRAINING_SEED_MIN,
        high=TRAINING_SEED_MAX,
    )
    device: Literal["cpu", "cuda", "auto"] = doc("auto", "where networks train")
    compile: bool = doc(False, "torch.compile the losses: faster updates after a minute or so")
    threads: int = doc(1, "torch threads for the networks (0: torch's default, one a core)", low=0)
    init_from: str | None = doc(
        None,
        "start the networks from a run folder, a checkpoint or policy file, or 'pretrained' "
        "(the task's shipped policy); optimiser, exploration and buffer start fresh",
    )
    env: Env = section(Env, "the task and its worlds")
    collector: Collector = section(Collector, "collection")
    replay_buffer: ReplayBuffer = section(ReplayBuffer, "replay")
    logger: Logger = section(Logger, "logs and checkpoints")
    eval: Eval = section(Eval, "evaluations during training")


@dataclasses.dataclass
class ConvTorso:
    """The convolutions every image input goes through (networks with image observations)."""

    cnn_channels: list[int] = doc([32, 64, 64], "images: channels of each convolution", low=1)
    cnn_kernels: list[int] = doc([8, 4, 3], "images: kernel size of each convolution", low=1)
    cnn_strides: list[int] = doc([4, 2, 1], "images: stride of each convolution", low=1)

    def cnn(self) -> dict[str, list[int]]:
        """Returns the `cnn` section of a network spec (mjland.policies.build_network)."""
        return {
            "channels": list(self.cnn_channels),
            "kernels": list(self.cnn_kernels),
            "strides": list(self.cnn_strides),
        }


def hidden_sizes(value: list[int] | str) -> list[int]:
    """Returns hidden layer sizes from a list or a preset name (V1-V4)."""
    return list(NETWORK_PRESETS[value]) if isinstance(value, str) else list(value)


# -- Checking values against their declared types. ----------------------------------------------


def _describe(hint: Any) -> str:
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin is Literal:
        return "one of " + ", ".join(map(str, args))
    if origin in (typing.Union, types.UnionType):
        return " or ".join("null" if a is type(None) else _describe(a) for a in args)
    if origin is list:
        return "a list of integers like [64, 64]"
    return {int: "an integer", float: "a number", bool: "true or false", dict: "a mapping"}.get(
        hint, "a string"
    )


def _coerce(hint: Any, value: Any) -> tuple[bool, Any]:
    """Returns (fits, value as stored) of a value against a type hint."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin is Literal:
        return value in args, value
    if origin in (typing.Union, types.UnionType):
        for arg in args:
            fits, coerced = (value is None, None) if arg is type(None) else _coerce(arg, value)
            if fits:
                return True, coerced
        return False, value
    if origin is list:
        return isinstance(value, list) and all(type(v) is int for v in value), value
    if hint is float:
        if isinstance(value, str) and _NUMBER.match(value.strip()):
            value = float(value)
        fits = isinstance(value, int | float) and not isinstance(value, bool)
        return fits, float(value) if fits else value
    if hint is int:
        return isinstance(value, int) and not isinstance(value, bool), value
    return isinstance(value, hint), value


def check_value(name: str, hint: Any, value: Any, bounds: Range = _ANY) -> Any:
    """Returns the value as stored (ints to floats where a float is declared), or RecipeError
    when its type or range is not the field's."""
    fits, coerced = _coerce(hint, value)
    if not fits:
        raise RecipeError(f"{name} must be {_describe(hint)}, got {value!r}")
    if not bounds.holds(coerced):
        each = " (each element)" if isinstance(coerced, list) else ""
        raise RecipeError(f"{name} must be {bounds}{each}, got {value!r}")
    return coerced


def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _fields(cls: type) -> dict[str, dataclasses.Field]:
    return {field.name: field for field in dataclasses.fields(cls)}


def from_mapping(cls: type, data: Mapping[str, Any]) -> Any:
    """Returns a recipe dataclass from a mapping, its defaults for what the mapping leaves out.

    Unknown keys and values of the wrong type raise RecipeError naming the field.
    """
    return _merged(cls(), data, "")


def _merged(default: Any, data: Mapping[str, Any], prefix: str) -> Any:
    """Returns a copy of a recipe (or section) dataclass with a mapping's values set on it."""
    if not isinstance(data, Mapping):
        raise RecipeError(f"section {prefix.rstrip('.')} must be a mapping of fields")
    cls = type(default)
    fields, hints = _fields(cls), _hints(cls)
    unknown = sorted(set(data) - set(fields))
    if unknown:
        where = f" in {prefix.rstrip('.')}" if prefix else ""
        raise RecipeError(
            f"unknown recipe key {prefix}{unknown[0]}; known{where}: {', '.join(fields)}"
        )
    values = {}
    for name, value in data.items():
        if dataclasses.is_dataclass(hints[name]):
            values[name] = _merged(getattr(default, name), value, f"{prefix}{name}.")
        else:
            bounds = fields[name].metadata.get("range", _ANY)
            values[name] = check_value(f"{prefix}{name}", hints[name], value, bounds)
    return dataclasses.replace(default, **values)


def to_mapping(recipe: Any) -> dict[str, Any]:
    """Returns a recipe as nested dicts (what checkpoints and run folders record)."""
    return dataclasses.asdict(recipe)


def field_docs(cls: type, prefix: str = "") -> dict[str, str]:
    """Returns {"section.key": doc} of every field of a recipe class."""
    docs = {}
    hints = _hints(cls)
    for name, field in _fields(cls).items():
        if dataclasses.is_dataclass(hints[name]):
            docs.update(field_docs(hints[name], f"{prefix}{name}."))
        else:
            docs[f"{prefix}{name}"] = field.metadata.get("doc", "")
    return docs


def apply_overrides(recipe: Any, overrides: Sequence[str]) -> Any:
    """Returns a copy of the recipe with `section.key=value` overrides applied.

    A key below a mapping field sets one entry of it and keeps the others
    (`env.task_kwargs.step_cost=0.001`).
    """
    data = to_mapping(recipe)
    known = field_docs(type(recipe))
    for pair in overrides:
        name, sep, text = pair.partition("=")
        if not sep or not name:
            raise RecipeError(
                f"overrides are KEY=VALUE (e.g. collector.total_frames=1000), got {pair!r}"
            )
        field, entry = _mapping_entry(data, known, name)
        if entry:
            _mapping_of(data, field)[entry] = _parse(name, text)
            continue
        if name not in known:
            section_name = name.rpartition(".")[0]
            siblings = [k for k in known if k.rpartition(".")[0] == section_name]
            if not (section_name and siblings):
                section_name, siblings = "", sorted({k.partition(".")[0] for k in known})
            where = f" in {section_name}" if section_name else ""
            keys = siblings
            raise RecipeError(f"unknown recipe key {name}; known{where}: {', '.join(keys)}")
        *sections, key = name.split(".")
        _mapping_of(data, ".".join(sections))[key] = _parse(name, text)
    return from_mapping(type(recipe), data)


def _parse(name: str, text: str) -> Any:
    """Returns an override's value read as YAML; RecipeError naming the key if it is not."""
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError:
        raise RecipeError(f"{name}: cannot parse value {text!r}") from None


def _mapping_of(data: dict, path: str) -> dict:
    """Returns the nested mapping of `data` at a dotted path ("" is `data` itself)."""
    for part in filter(None, path.split(".")):
        data = data[part]
    return data


def _mapping_entry(data: dict, known: Mapping[str, str], name: str) -> tuple[str, str]:
    """Splits `name` into a mapping field of the recipe and one entry of it
    ("env.task_kwargs", "step_cost"); ("", "") when `name` is not below a mapping field."""
    for field in known:
        if name.startswith(f"{field}.") and isinstance(_mapping_of(data, field), dict):
            entry = name.removeprefix(f"{field}.")
            if "." not in entry:
                return field, entry
    return "", ""


@dataclasses.dataclass
class Run:
    """A recipe being trained: its name, folder, device and, when resumed, the saved state."""

    name: str
    cfg: Any  # the algorithm's Recipe
    dir: Path
    device: torch.device
    resumed: dict[str, Any] | None = None  # {"tensors", "metadata"} of checkpoint.safetensors
    initial: dict[str, Any] | None = None  # {"tensors", "metadata", "path"} of init_from
    started: float = dataclasses.field(default_factory=time.perf_counter)

    @property
    def task(self) -> str:
        """Returns the task trained on ("domain/task")."""
        return self.cfg.env.task

    @property
    def frames(self) -> int:
        """Returns the frames already trained (0 for a new run)."""
        return int(self.resumed["metadata"]["frames"]) if self.resumed else 0

    @property
    def wall_s(self) -> float:
        """Returns the wall-clock seconds trained so far, earlier sessions of a resume included."""
        before = float(self.resumed["metadata"].get("wall_s", 0.0)) if self.resumed else 0.0
        return before + time.perf_counter() - self.started

    def training_timestep(self) -> float | None:
        """Returns the control step the recipe trains at when it overrides the task's."""
        timestep = self.cfg.env.environment_kwargs.get("control_timestep")
        return None if timestep is None else float(timestep)

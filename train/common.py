"""What DDPG and the DQN family share: recipes, envs, collectors, replay, logs, checkpoints.

A recipe is one flat YAML in configs/ with top-level `algorithm`, `seed`, `device` and one
section per component (env, collector, replay_buffer, network, exploration, loss, optim,
logger, eval, and dqfd for the DQN family). Every field is declared in a schema (`COMMON`
here, `SCHEMA` in ddpg.py / dqn.py) with its type and meaning; `load_recipe` refuses unknown
keys, missing keys and wrong types with one line naming the field.

A run folder holds:

| file | what |
|---|---|
| recipe.yaml | the resolved recipe (overrides applied) |
| checkpoint.safetensors | networks, targets, optimizer, exploration, RNG states, frame count |
| buffer.safetensors | the replay buffer (transitions, priorities, cursor), when saved |
| policy.safetensors | the greedy policy alone: `mjland eval TASK --policy RUN/policy.safetensors` |
| logs/scalars/*.csv | TorchRL's CSVLogger: one `step,value` file per scalar (TensorBoard too) |
| learning_curve.png | evaluation success rate and training return over frames |

Every file is written atomically (temporary file, fsync, rename) and read without pickle.

`--resume RUN_DIR` brings back the networks and their targets, the optimizers, exploration
annealing, RNG states, frame count and (when saved) the replay buffer; the envs start fresh
episodes seeded `seed + frames`, so a resumed run never replays an earlier episode. With
`replay_buffer.checkpoint: false` (image recipes: gigabytes) the buffer refills instead and
DQfD re-records its demonstrations (same seeds, same transitions). Ctrl-C checkpoints first.

Ray (`collector.backend=ray`, `pip install 'mjland[distributed]'`): with `ray_address` null a
local Ray starts on loopback with `num_workers` CPUs. For a cluster, start it (`ray start
--head` on one machine, `ray start --address HEAD:6379` on the others, mjland installed in
the same environment everywhere) and pass `collector.ray_address=auto` from a cluster
machine (or `HEAD:6379`, or `ray://HEAD:10001` through Ray Client).
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import datetime
import functools
import json
import logging
import math
import random
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
import yaml
from tensordict import TensorDict, TensorDictBase
from torchrl.data import (
    LazyTensorStorage,
    PrioritizedSampler,
    RandomSampler,
    TensorDictReplayBuffer,
)
from torchrl.data.replay_buffers.writers import TensorDictRoundRobinWriter
from torchrl.envs import (
    Compose,
    DoubleToFloat,
    InitTracker,
    RewardScaling,
    RewardSum,
    TransformedEnv,
)

from mjland import policies

CONFIG_DIR = Path(__file__).resolve().parent / "configs"
TRAINING_SEED_MIN = 2**30  # (-) evaluation uses seeds from 0 up: training never meets them
ALGORITHMS = {"ddpg": "mjland.train.ddpg", "dqn": "mjland.train.dqn"}
# The rocket paper's networks (hidden layers): V1 2x128, V2 2x256, V3 and V4 512-256-128.
NETWORK_PRESETS = {
    "V1": [128, 128],
    "V2": [256, 256],
    "V3": [512, 256, 128],
    "V4": [512, 256, 128],
}
_RECENT_EPISODES = 100  # (episodes) the progress bar's success rate window


class RecipeError(ValueError):
    """A recipe or an override that cannot be used: unknown name or key, wrong type."""


class TrainingError(RuntimeError):
    """Training cannot go on (a collector worker died, a run folder is not resumable)."""


# -- Recipes. --------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Field:
    """One recipe field: its kind (int, float, bool, str, dict, ints, hidden) and meaning."""

    kind: str
    doc: str
    choices: tuple[str, ...] = ()
    nullable: bool = False


COMMON: dict[str, dict[str, Field]] = {
    "": {
        "algorithm": Field("str", "which loop trains", tuple(ALGORITHMS)),
        "seed": Field("int", f"training seed, >= 2**30 ({TRAINING_SEED_MIN})"),
        "device": Field("str", "where networks train: cpu, cuda, or auto", ("cpu", "cuda", "auto")),
    },
    "env": {
        "task": Field("str", "DOMAIN/TASK"),
        "num_envs": Field("int", "worlds per collector (one batched env; SerialEnv without)"),
        "task_kwargs": Field("dict", "task keyword arguments (reward, sea_state, ...)"),
        "environment_kwargs": Field("dict", "dm_control Environment arguments (time_limit)"),
        "reward_scale": Field("float", "factor on the rewards learned from (logs: the task's)"),
    },
    "collector": {
        "backend": Field(
            "str", "local: one process; ray: TorchRL's RayCollector", ("local", "ray")
        ),
        "num_workers": Field("int", "ray: collector actors, each owning a batched env"),
        "ray_address": Field(
            "str", "ray: cluster address (auto, HOST:6379); null: local", (), True
        ),
        "frames_per_batch": Field("int", "frames per collected batch (all worlds together)"),
        "total_frames": Field("int", "frames to train for"),
        "init_random_frames": Field("int", "uniform random actions before the policy acts"),
        "timeout_s": Field("float", "ray: fail when no batch arrives for this long (s)"),
    },
    "replay_buffer": {
        "size": Field("int", "transitions kept (demonstrations included)"),
        "batch_size": Field("int", "transitions per update"),
        "prioritized": Field("bool", "prioritized replay (Schaul et al.)"),
        "alpha": Field("float", "prioritized: priority exponent"),
        "beta": Field("float", "prioritized: importance-sampling exponent"),
        "priority_eps": Field("float", "prioritized: added to |TD error|"),
        "checkpoint": Field("bool", "save the buffer with each checkpoint (else resume refills)"),
    },
    "optim": {
        "updates_per_batch": Field("int", "gradient steps per collected batch"),
        "grad_clip": Field("float", "global gradient-norm clip (0: none)"),
        "weight_decay": Field("float", "Adam weight decay"),
    },
    "logger": {
        "dir": Field("str", "run folder (default runs/<recipe>-<timestamp>)", (), True),
        "tensorboard": Field("bool", "also log to TensorBoard when it is installed"),
        "checkpoint_interval": Field("int", "frames between checkpoints"),
    },
    "eval": {
        "interval": Field("int", "frames between evaluations (0: only at the end)"),
        "episodes": Field("int", "episodes per evaluation (mjland.evaluate)"),
        "seed": Field("int", "evaluation seed: episode i uses random = seed + i"),
        "task_kwargs": Field("dict", "task keyword arguments for evaluation"),
    },
}


def recipe_names() -> list[str]:
    """Returns the names of the recipes in configs/."""
    return sorted(path.stem for path in CONFIG_DIR.glob("*.yaml"))


def _schema(algorithm: str) -> dict[str, dict[str, Field]]:
    import importlib

    module = importlib.import_module(ALGORITHMS[algorithm])
    schema = {section: dict(fields) for section, fields in COMMON.items()}
    for section, fields in module.SCHEMA.items():
        schema.setdefault(section, {}).update(fields)
    return schema


def _check_value(name: str, field: Field, value: Any) -> Any:
    if value is None and field.nullable:
        return None
    kind = field.kind
    ok = {
        "int": isinstance(value, int) and not isinstance(value, bool),
        "float": isinstance(value, int | float) and not isinstance(value, bool),
        "bool": isinstance(value, bool),
        "str": isinstance(value, str),
        "dict": isinstance(value, dict),
        "ints": isinstance(value, list) and all(type(v) is int for v in value),
        "hidden": (isinstance(value, list) and all(type(v) is int for v in value))
        or (isinstance(value, str) and value in NETWORK_PRESETS),
    }[kind]
    if not ok:
        expected = {
            "ints": "a list of integers like [64, 64]",
            "hidden": "a list of layer sizes like [256, 256] or a preset "
            + ", ".join(NETWORK_PRESETS),
            "float": "a number",
            "int": "an integer",
        }.get(kind, f"a {kind}")
        raise RecipeError(f"{name} must be {expected}, got {value!r}")
    if field.choices and value not in field.choices:
        raise RecipeError(f"{name} must be one of {', '.join(field.choices)}, got {value!r}")
    return float(value) if kind == "float" else value


def _field_name(section: str, key: str) -> str:
    return f"{section}.{key}" if section else key


def validate(cfg: Mapping[str, Any]) -> dict[str, Any]:
    """Returns a checked copy of a recipe: every field known, present and of its type."""
    algorithm = cfg.get("algorithm")
    if algorithm not in ALGORITHMS:
        raise RecipeError(f"algorithm must be one of {', '.join(ALGORITHMS)}, got {algorithm!r}")
    schema = _schema(algorithm)
    checked: dict[str, Any] = {}
    for key, value in cfg.items():
        if key in schema[""]:
            checked[key] = _check_value(key, schema[""][key], value)
        elif key in schema:
            if not isinstance(value, dict):
                raise RecipeError(f"section {key} must be a mapping of fields")
            for name in value:
                if name not in schema[key]:
                    known = ", ".join(schema[key])
                    raise RecipeError(f"unknown recipe key {key}.{name}; known in {key}: {known}")
            checked[key] = {
                name: _check_value(f"{key}.{name}", schema[key][name], value[name])
                for name in value
            }
        else:
            known = ", ".join([*schema[""], *(s for s in schema if s)])
            raise RecipeError(f"unknown recipe key {key}; known: {known}")
    for section, fields in schema.items():
        for name in fields:
            present = name in checked if not section else name in checked.get(section, {})
            if not present:
                raise RecipeError(f"recipe lacks {_field_name(section, name)} ({fields[name].doc})")
    if checked["seed"] < TRAINING_SEED_MIN:
        raise RecipeError(
            f"seed must be >= 2**30 ({TRAINING_SEED_MIN}) so training never meets evaluation "
            f"seeds, got {checked['seed']}"
        )
    return checked


def apply_overrides(cfg: dict[str, Any], overrides: Sequence[str]) -> dict[str, Any]:
    """Returns the recipe with `section.key=value` overrides applied (values parsed as YAML)."""
    cfg = json.loads(json.dumps(cfg))
    schema = _schema(cfg["algorithm"])
    for pair in overrides:
        name, sep, text = pair.partition("=")
        if not sep or not name:
            raise RecipeError(
                f"overrides are KEY=VALUE (e.g. collector.total_frames=1000), got {pair!r}"
            )
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError:
            raise RecipeError(f"{name}: cannot parse value {text!r}") from None
        section, _, key = name.rpartition(".")
        if section not in schema or key not in schema[section]:
            known = sorted(_field_name(s, k) for s, fields in schema.items() for k in fields)
            raise RecipeError(f"unknown recipe key {name}; known: {', '.join(known)}")
        value = _check_value(name, schema[section][key], value)
        if section:
            cfg[section][key] = value
        else:
            cfg[key] = value
    return validate(cfg)


def load_recipe(recipe: str, overrides: Sequence[str] = ()) -> tuple[str, dict[str, Any]]:
    """Returns (name, checked recipe) of a recipe name in configs/ or a YAML path."""
    path = Path(recipe)
    if recipe.endswith((".yaml", ".yml")):
        if not path.is_file():
            raise RecipeError(f"recipe file not found: {recipe}")
    else:
        path = CONFIG_DIR / f"{recipe}.yaml"
        if not path.is_file():
            raise RecipeError(f"unknown recipe {recipe!r}; known: {', '.join(recipe_names())}")
    try:
        cfg = yaml.safe_load(path.read_text())
    except yaml.YAMLError as error:
        raise RecipeError(f"recipe {path} is not valid YAML: {error}") from None
    if not isinstance(cfg, dict):
        raise RecipeError(f"recipe {path} must be a mapping of sections")
    return path.stem, apply_overrides(validate(cfg), overrides)


def hidden_sizes(value: list[int] | str) -> list[int]:
    """Returns hidden layer sizes from a list or a preset name (V1-V4)."""
    return list(NETWORK_PRESETS[value]) if isinstance(value, str) else list(value)


# -- Runs. -----------------------------------------------------------------------------------


@dataclasses.dataclass
class Run:
    """One training run: its recipe, folder, device and (when resuming) the saved state."""

    name: str
    cfg: dict[str, Any]
    dir: Path
    device: torch.device
    resumed: dict[str, Any] | None = None  # {"tensors", "metadata"} of checkpoint.safetensors
    started: float = dataclasses.field(default_factory=time.perf_counter)

    @property
    def task(self) -> str:
        return self.cfg["env"]["task"]

    @property
    def frames(self) -> int:
        """Returns the frames already trained (0 for a new run)."""
        return int(self.resumed["metadata"]["frames"]) if self.resumed else 0

    @property
    def wall_s(self) -> float:
        """Returns the wall-clock seconds trained so far, earlier sessions of a resume included."""
        before = float(self.resumed["metadata"].get("wall_s", 0.0)) if self.resumed else 0.0
        return before + time.perf_counter() - self.started


def _device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise RecipeError("device=cuda but no CUDA device is available; use device=cpu")
    return torch.device(name)


def start_run(
    recipe: str | None,
    overrides: Sequence[str] = (),
    resume: str | Path | None = None,
    out: str | Path | None = None,
) -> Run:
    """Returns a new run (recipe + overrides) or a resumed one (RUN_DIR/recipe.yaml + overrides)."""
    from mjland import tasks

    if resume is not None:
        folder = Path(resume)
        if (
            not (folder / "recipe.yaml").is_file()
            or not (folder / "checkpoint.safetensors").is_file()
        ):
            raise RecipeError(f"cannot resume {folder}: no recipe.yaml and checkpoint.safetensors")
        saved = yaml.safe_load((folder / "recipe.yaml").read_text())
        if not isinstance(saved, dict) or "recipe" not in saved:
            raise RecipeError(f"cannot resume {folder}: recipe.yaml is not an mjland run's")
        name = saved.pop("recipe")
        if recipe is not None and recipe != name:
            raise RecipeError(f"run {folder} trained recipe {name!r}, not {recipe!r}")
        cfg = apply_overrides(validate(saved), overrides)
        tensors, metadata = policies.load_checkpoint(folder / "checkpoint.safetensors")
        resumed = {"tensors": tensors, "metadata": metadata}
        if metadata["frames"] >= cfg["collector"]["total_frames"]:
            raise RecipeError(
                f"run {folder} already trained {metadata['frames']} frames; continue it with "
                f"collector.total_frames=N (N > {metadata['frames']})"
            )
    else:
        if recipe is None:
            raise RecipeError(f"name a recipe ({', '.join(recipe_names())}) or --resume RUN_DIR")
        name, cfg = load_recipe(recipe, overrides)
        stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
        folder = Path(out or cfg["logger"]["dir"] or Path("runs") / f"{name}-{stamp}")
        if (folder / "checkpoint.safetensors").exists():
            raise RecipeError(f"{folder} already holds a run; use --resume {folder} or --out")
        resumed = None
    domain, task = tasks.split_name(cfg["env"]["task"])
    env = tasks.load(domain, task, cfg["env"]["task_kwargs"], cfg["env"]["environment_kwargs"])
    env.physics.free()  # built only to check the task and its kwargs
    device = _device(cfg["device"])
    folder.mkdir(parents=True, exist_ok=True)
    cfg["logger"]["dir"] = str(folder)
    text = yaml.safe_dump({"recipe": name, **cfg}, sort_keys=False)
    policies.atomic_write_text(folder / "recipe.yaml", text)
    return Run(name, cfg, folder, device, resumed)


def train(
    recipe: str | None,
    overrides: Sequence[str] = (),
    resume: str | Path | None = None,
    out: str | Path | None = None,
) -> dict[str, Any]:
    """Starts (or resumes) a run and trains it with its algorithm's loop; returns its summary."""
    import importlib

    run = start_run(recipe, overrides, resume, out)
    summary = importlib.import_module(ALGORITHMS[run.cfg["algorithm"]]).main(run)
    return {"run_dir": str(run.dir), **summary}


def seed_everything(seed: int) -> None:
    """Seeds torch (and its CUDA devices): exploration, replay sampling, initial weights."""
    torch.manual_seed(seed)


# -- Environments. ---------------------------------------------------------------------------


def observation_specs(task: str) -> dict[str, Any]:
    """Returns the policy's observation specs of a task (its dm_control observation_spec).

    Only these keys feed a policy: the outcome keys (success, reason, metrics, context) the
    TorchRL envs carry beside them never do.
    """
    from mjland import tasks

    domain, name = tasks.split_name(task)
    env = tasks.load(domain, name)
    specs = dict(env.observation_spec())
    env.physics.free()
    return specs


def network_inputs(task: str, scales: Mapping[str, float] | None = None) -> list[list[Any]]:
    """Returns [[key, shape, scale], ...] for a Network: images scaled by 1 / their maximum.

    `scales` (a recipe's network.input_scales) sets the factor of named keys, so that inputs
    of metres and metres per second enter the network at order one; the factors are part of
    the network spec, so the shipped policy applies them too.
    """
    specs = observation_specs(task)
    unknown = sorted(set(scales or {}) - set(specs))
    if unknown:
        raise RecipeError(
            f"network.input_scales names {', '.join(unknown)}, not observations of {task} "
            f"({', '.join(specs)})"
        )
    inputs = []
    for key, spec in specs.items():
        scale = 1.0
        if len(spec.shape) >= 2 and hasattr(spec, "maximum"):
            scale = 1.0 / float(np.max(spec.maximum))
        scale = (scales or {}).get(key, scale)
        if isinstance(scale, list):
            if len(spec.shape) != 1 or len(scale) != spec.shape[0]:
                raise RecipeError(
                    f"network.input_scales.{key} has {len(scale)} factors; {key} has shape "
                    f"{list(spec.shape)} (give one number, or one per element of a vector)"
                )
            scale = [float(v) for v in scale]
        elif isinstance(scale, int | float) and not isinstance(scale, bool):
            scale = float(scale)
        else:
            raise RecipeError(f"network.input_scales.{key} must be a number or a list of them")
        inputs.append([key, list(spec.shape), scale])
    return inputs


def make_env(env_cfg: Mapping[str, Any], seed: int, device: str = "cpu") -> TransformedEnv:
    """Returns the training env of a recipe's env section: world i seeded `seed + i`.

    The batched env where the task has one (else SerialEnv), with float64 keys cast to float32,
    an InitTracker (OU noise resets on it), a RewardSum (episode returns for the logs) and, when
    env.reward_scale is not 1, the rewards scaled for learning.
    """
    import mjland

    domain, _, task = env_cfg["task"].partition("/")
    base = mjland.make_torchrl(
        domain,
        task,
        seed=seed,
        num_envs=env_cfg["num_envs"],
        task_kwargs=env_cfg["task_kwargs"],
        environment_kwargs=env_cfg["environment_kwargs"],
        device=device,
    )
    transforms = [DoubleToFloat(), InitTracker(), RewardSum()]  # RewardSum: the task's returns
    if env_cfg["reward_scale"] != 1.0:
        transforms.append(RewardScaling(loc=0.0, scale=env_cfg["reward_scale"]))
    return TransformedEnv(base, Compose(*transforms))


def env_factory(run: Run, seed: int) -> Callable[[], TransformedEnv]:
    """Returns a picklable function building the run's env seeded `seed` (for Ray workers too)."""
    return functools.partial(make_env, dict(run.cfg["env"]), seed, "cpu")


def transition_keys(task: str) -> list[Any]:
    """Returns the keys a replay buffer keeps of a transition (no outcome keys)."""
    observation = list(observation_specs(task))
    flags = ["reward", "done", "terminated", "truncated"]
    return [*observation, "action", *(("next", k) for k in [*observation, *flags])]


_DEMO_SEED_OFFSET = 2**29  # (-) demonstration episodes use seed + 2**29 + i: still >= 2**30


def record_baseline(
    run: Run,
    episodes: int,
    keys: list[str],
    encode: Callable[[list[Any]], torch.Tensor],
) -> list[TensorDict]:
    """Returns one TensorDict [steps] per episode of the task's baseline controller (demo = True).

    Episode i runs the dm_control env of the recipe (task kwargs and control step) with
    random = seed + 2**29 + i; observations are float32 like the training env's; `encode`
    turns the episode's actions into the env's action tensor (one-hot, or float).
    """
    from mjland import controllers, tasks

    domain, name = tasks.split_name(run.task)
    baseline = controllers.BASELINES.get((domain, name))
    if baseline is None:
        raise RecipeError(f"demonstrations need a baseline controller; {run.task} has none")
    recorded = []
    for episode in range(episodes):
        seed = run.cfg["seed"] + _DEMO_SEED_OFFSET + episode
        kwargs = {**run.cfg["env"]["task_kwargs"], "random": seed}
        env = tasks.load(domain, name, kwargs, run.cfg["env"]["environment_kwargs"] or None)
        policy = baseline()
        time_step = env.reset()
        policy.reset(env, seed)
        rows: dict[str, list[Any]] = {"obs": [], "action": [], "next": [], "reward": [], "end": []}
        while not time_step.last():
            action = policy(time_step.observation)
            next_step = env.step(action)
            rows["obs"].append(time_step.observation)
            rows["action"].append(action)
            rows["next"].append(next_step.observation)
            rows["reward"].append(float(next_step.reward or 0.0) * run.cfg["env"]["reward_scale"])
            terminated = next_step.last() and next_step.discount == 0.0
            rows["end"].append((next_step.last(), terminated))
            time_step = next_step
        env.physics.free()
        steps = len(rows["action"])

        def stack(observations: list[Any], key: str) -> torch.Tensor:
            return torch.as_tensor(np.stack([o[key] for o in observations]), dtype=torch.float32)

        ends = torch.tensor(rows["end"], dtype=torch.bool)
        recorded.append(
            TensorDict(
                {
                    **{key: stack(rows["obs"], key) for key in keys},
                    "action": encode(rows["action"]),
                    "demo": torch.ones(steps, 1, dtype=torch.bool),
                    "next": {
                        **{key: stack(rows["next"], key) for key in keys},
                        "reward": torch.tensor(rows["reward"], dtype=torch.float32)[:, None],
                        "done": ends[:, :1],
                        "terminated": ends[:, 1:],
                        "truncated": ends[:, :1] & ~ends[:, 1:],
                    },
                },
                batch_size=[steps],
            )
        )
    return recorded


# -- Collectors. -----------------------------------------------------------------------------


def make_collector(
    run: Run, policy: Any, seed: int, total_frames: int
) -> tuple[Any, Callable[[], None]]:
    """Returns (collector, sync): TorchRL's Collector, or its RayCollector (backend ray).

    `sync()`, called after each round of updates, brings the collector's copy of the policy up
    to date (a no-op when the collector acts with the training policy itself). Each Ray
    worker owns one env of `env.num_envs` worlds, worker k's worlds seeded `seed + k *
    num_envs + i`, and acts on the CPU; with ray_address null, Ray starts on this machine
    (loopback only).
    """
    from torchrl.collectors import Collector

    cfg = run.cfg["collector"]
    frames_per_batch = cfg["frames_per_batch"]
    init_random = max(0, cfg["init_random_frames"] - run.frames)
    if cfg["backend"] == "local":
        collector = Collector(
            env_factory(run, seed),
            policy,
            frames_per_batch=frames_per_batch,
            total_frames=total_frames,
            init_random_frames=init_random,
            env_device="cpu",
            policy_device=run.device,
            storing_device="cpu",
        )
        return collector, lambda: None
    try:
        import ray  # noqa: F401
        from torchrl.collectors.distributed import RayCollector
    except ImportError:
        raise RecipeError(
            "collector.backend=ray needs Ray: pip install 'mjland[distributed]'"
        ) from None
    workers = cfg["num_workers"]
    if workers < 1:
        raise RecipeError(f"collector.num_workers must be >= 1, got {workers}")
    num_envs = run.cfg["env"]["num_envs"]
    if cfg["ray_address"]:
        init = {"address": cfg["ray_address"]}
    else:
        init = {"num_cpus": workers, "_node_ip_address": "127.0.0.1", "include_dashboard": False}
    init.update({"ignore_reinit_error": True, "log_to_driver": False})
    acting = None if policy is None else copy.deepcopy(policy).cpu()  # None: random actions
    collector = RayCollector(
        [env_factory(run, seed + k * num_envs) for k in range(workers)],
        acting,
        collector_class=Collector,
        collector_kwargs={"device": "cpu", "storing_device": "cpu"},
        frames_per_batch=frames_per_batch,
        total_frames=total_frames,
        init_random_frames=init_random,
        sync=False,
        update_after_each_batch=True,  # each worker gets `acting`'s weights with every batch
        ray_init_config=init,
        remote_configs={"num_cpus": 1, "memory": 512 * 1024**2},
    )
    if acting is None:
        return collector, lambda: None
    collector.update_policy_weights_(acting)
    source, target = TensorDict.from_module(policy).data, TensorDict.from_module(acting).data

    def sync() -> None:
        target.update_(source.to("cpu"))

    return collector, sync


def batches(collector: Any, timeout_s: float) -> Iterator[TensorDictBase]:
    """Yields a collector's batches; a dead or silent Ray worker becomes a TrainingError.

    A Ray worker that dies fails the next batch; one that stops answering for `timeout_s` is
    killed by a watchdog, which fails it the same way: training stops with a clear message
    instead of hanging.
    """
    ray_backend = hasattr(collector, "remote_collectors")
    iterator = iter(collector)
    stalled = threading.Event()

    def stall() -> None:
        import ray

        stalled.set()
        for actor in list(collector.remote_collectors):
            ray.kill(actor)

    while True:
        watchdog = threading.Timer(timeout_s, stall) if ray_backend else None
        if watchdog is not None:
            watchdog.daemon = True
            watchdog.start()
        try:
            batch = next(iterator)
        except StopIteration:
            return
        except Exception as error:
            if not ray_backend or not _is_ray_error(error):
                raise
            why = (
                f"no batch arrived for {timeout_s:g} s (collector.timeout_s)"
                if stalled.is_set()
                else f"a worker died ({type(error).__name__})"
            )
            raise TrainingError(
                f"Ray collection failed: {why}; training stopped. The last checkpoint can be "
                "continued with --resume."
            ) from None
        finally:
            if watchdog is not None:
                watchdog.cancel()
        yield batch


def _is_ray_error(error: BaseException) -> bool:
    import ray.exceptions

    return isinstance(error, ray.exceptions.RayError)


def shutdown(collector: Any) -> None:
    """Stops a collector (and Ray's workers), quietly."""
    with contextlib.suppress(Exception):  # a dead worker cannot be stopped twice
        collector.shutdown()


# -- Replay. ---------------------------------------------------------------------------------


class DemonstrationWriter(TensorDictRoundRobinWriter):
    """Round-robin writer that never overwrites the first `protected` slots (demonstrations)."""

    protected = 0

    def extend(self, data: TensorDictBase) -> torch.Tensor:
        size = self._storage._max_size_along_dim0(batched_data=data)
        span = size - self.protected
        if span <= 0:
            raise TrainingError(f"replay buffer of {size} has no room beside its demonstrations")
        start = max(self._cursor, self.protected)
        index = self.protected + (start - self.protected + torch.arange(len(data))) % span
        self._cursor = int(self.protected + (start - self.protected + len(data)) % span)
        self._write_count += len(data)
        data.set("index", index)
        self._storage.set(index, data)
        self._mark_update_entities(index)
        return index


def make_replay_buffer(run: Run) -> TensorDictReplayBuffer:
    """Returns the replay buffer: TorchRL's TensorDictReplayBuffer on a LazyTensorStorage,
    with a PrioritizedSampler when replay_buffer.prioritized (the TensorDictPrioritized...
    composition) and a writer that keeps demonstrations."""
    cfg = run.cfg["replay_buffer"]
    if cfg["prioritized"]:
        sampler = PrioritizedSampler(
            cfg["size"], alpha=cfg["alpha"], beta=cfg["beta"], eps=cfg["priority_eps"]
        )
    else:
        sampler = RandomSampler()
    return TensorDictReplayBuffer(
        storage=LazyTensorStorage(cfg["size"]),
        sampler=sampler,
        writer=DemonstrationWriter(),
        batch_size=cfg["batch_size"],
        priority_key="td_error",
    )


def update_priorities(
    buffer: TensorDictReplayBuffer, sample: TensorDictBase, td_error: torch.Tensor, bonus: float
) -> None:
    """Sets sampled transitions' priorities: |TD error| (+ bonus for demonstrations).

    The sampler stores (priority + replay_buffer.priority_eps) ** alpha.
    """
    if not isinstance(buffer.sampler, PrioritizedSampler):
        return
    priority = td_error.detach().abs().reshape(-1).cpu()
    demo = sample.get("demo", None)
    if demo is not None and bonus:
        priority = priority + bonus * demo.reshape(-1).float().cpu()
    buffer.update_priority(sample["index"], priority)


def save_buffer(buffer: TensorDictReplayBuffer, path: Path) -> None:
    """Writes the buffer's transitions, priorities and cursor to one safetensors file."""
    length = len(buffer)
    tensors: dict[str, torch.Tensor] = {}
    if length:
        data = buffer.storage.get(torch.arange(length))
        for key, value in data.flatten_keys("/").items():
            tensors[f"data/{key}"] = value
    writer = buffer.writer
    metadata: dict[str, Any] = {
        "length": length,
        "cursor": int(writer._cursor),  # noqa: SLF001
        "protected": int(writer.protected),
    }
    sampler = buffer.sampler
    if isinstance(sampler, PrioritizedSampler) and length:
        index = torch.arange(length)
        tensors["sum_tree"] = torch.as_tensor(sampler._sum_tree[index])  # noqa: SLF001
        tensors["min_tree"] = torch.as_tensor(sampler._min_tree[index])  # noqa: SLF001
        maximum, where = sampler._max_priority  # noqa: SLF001
        metadata["max_priority"] = None if maximum is None else [float(maximum), int(where)]
    policies.save_checkpoint(path, tensors, metadata)


def load_buffer(buffer: TensorDictReplayBuffer, path: Path) -> None:
    """Restores a buffer written by save_buffer into an empty buffer of the same recipe."""
    tensors, metadata = policies.load_checkpoint(path)
    length = metadata["length"]
    if not length:
        return
    data = TensorDict(
        {k.removeprefix("data/"): v for k, v in tensors.items() if k.startswith("data/")},
        batch_size=[length],
    ).unflatten_keys("/")
    buffer.extend(data)
    buffer.writer._cursor = metadata["cursor"]  # noqa: SLF001
    buffer.writer.protected = metadata["protected"]
    sampler = buffer.sampler
    if isinstance(sampler, PrioritizedSampler) and "sum_tree" in tensors:
        index = torch.arange(length)
        sampler._sum_tree[index] = tensors["sum_tree"]  # noqa: SLF001
        sampler._min_tree[index] = tensors["min_tree"]  # noqa: SLF001
        if metadata.get("max_priority"):
            maximum, where = metadata["max_priority"]
            sampler._max_priority = (torch.tensor(maximum), torch.tensor(where))  # noqa: SLF001


# -- Optimization. ---------------------------------------------------------------------------


def make_optimizer(parameters: Any, lr: float, weight_decay: float = 0.0) -> torch.optim.Optimizer:
    """Returns Adam over `parameters`."""
    return torch.optim.Adam(parameters, lr=lr, weight_decay=weight_decay)


def clip_gradients(parameters: Any, max_norm: float) -> float:
    """Clips the global gradient norm when max_norm > 0; returns the norm before clipping."""
    parameters = list(parameters)
    if max_norm > 0:
        return float(torch.nn.utils.clip_grad_norm_(parameters, max_norm))
    norms = [p.grad.norm() for p in parameters if p.grad is not None]
    return float(torch.stack(norms).norm()) if norms else 0.0


# -- Logs, progress and evaluation. ----------------------------------------------------------


class RunLogger:
    """TorchRL's CSVLogger (and TensorboardLogger when installed), a tqdm progress bar on
    stderr, and the history the learning curve is drawn from."""

    def __init__(self, run: Run, total_frames: int) -> None:
        from torchrl.record.loggers import CSVLogger

        self.run = run
        self.loggers = [CSVLogger(exp_name="logs", log_dir=str(run.dir))]
        if run.cfg["logger"]["tensorboard"] and _has_tensorboard():
            from torchrl.record.loggers import TensorboardLogger

            self.loggers.append(TensorboardLogger(exp_name="tensorboard", log_dir=str(run.dir)))
        self.history: dict[str, list[tuple[int, float]]] = _read_history(run.dir / "logs")
        self.recent_success: deque[bool] = deque(maxlen=_RECENT_EPISODES)
        self.recent_return: deque[float] = deque(maxlen=_RECENT_EPISODES)
        self.updates = 0
        self._started: float | None = None
        self._frames_at_start = run.frames
        self._updates_at_start = 0
        self.bar = _progress_bar(total_frames, run.frames, run.name)

    def start(self) -> None:
        """Starts the rates (frames/s, updates/s) at the end of the next collected batch.

        The first batch starts the envs (and their renderers) and is left out of the rates.
        """
        self._started = None
        self.updates = 0

    def log(self, values: Mapping[str, float], frames: int) -> None:
        """Logs scalars at a frame count."""
        for name, value in values.items():
            value = float(value)
            if not math.isfinite(value):
                continue
            self.history.setdefault(name, []).append((frames, value))
            for logger in self.loggers:
                logger.log_scalar(name, value, step=frames)

    def episodes(self, batch: TensorDictBase) -> dict[str, float]:
        """Tracks the episodes a collected batch finished; returns their mean return and success.

        Returns come from the env's RewardSum (per world, so batches from several Ray workers
        do not mix); success from the `success` key at each episode's last step.
        """
        done = batch["next", "done"].reshape(-1)
        if not done.any():
            return {}
        returns = batch["next", "episode_reward"].reshape(-1)[done].tolist()
        success = batch["next", "success"].reshape(-1)[done].tolist()
        self.recent_return.extend(returns)
        self.recent_success.extend(bool(s) for s in success)
        return {
            "train/episode_return": float(np.mean(returns)),
            "train/success_rate": float(np.mean(success)),
            "train/episodes": float(len(returns)),
        }

    def progress(self, frames: int, delta: int, extra: Mapping[str, float] = ()) -> None:
        """Advances the progress bar: frames/s, updates/s and the recent success rate."""
        if self._started is None:
            self._started = time.perf_counter()
            self._frames_at_start, self._updates_at_start = frames, self.updates
        rates = self.rates(frames)
        postfix = {
            "frames/s": f"{rates['frames_per_s']:.0f}",
            "updates/s": f"{rates['updates_per_s']:.1f}",
        }
        if self.recent_success:
            postfix["success"] = f"{np.mean(self.recent_success):.0%}"
            postfix["return"] = f"{np.mean(self.recent_return):.3g}"
        postfix.update({k: f"{v:.3g}" for k, v in dict(extra).items()})
        self.bar.set_postfix(postfix, refresh=False)
        self.bar.update(delta)

    def rates(self, frames: int) -> dict[str, float]:
        """Returns frames/s and updates/s, from the end of the first batch on (0 before)."""
        if self._started is None:
            return {"frames_per_s": 0.0, "updates_per_s": 0.0}
        elapsed = max(time.perf_counter() - self._started, 1e-9)
        return {
            "frames_per_s": (frames - self._frames_at_start) / elapsed,
            "updates_per_s": (self.updates - self._updates_at_start) / elapsed,
        }

    def close(self) -> None:
        """Closes the progress bar and draws the learning curve."""
        self.bar.close()
        plot_learning_curve(self.history, self.run.dir / "learning_curve.png", self.run.name)


def _has_tensorboard() -> bool:
    import importlib.util

    return importlib.util.find_spec("tensorboard") is not None


def _progress_bar(total: int, initial: int, name: str) -> Any:
    from tqdm import tqdm

    return tqdm(
        total=total,
        initial=initial,
        desc=name,
        unit="frame",
        unit_scale=True,
        file=sys.stderr,
        dynamic_ncols=True,
        mininterval=1.0,
        disable=None,
    )


def _read_history(folder: Path) -> dict[str, list[tuple[int, float]]]:
    """Reads CSVLogger's scalars back (a resumed run's curve continues the old one)."""
    history: dict[str, list[tuple[int, float]]] = {}
    scalars = folder / "scalars"
    for path in sorted(scalars.rglob("*.csv")) if scalars.is_dir() else []:
        name = str(path.relative_to(scalars).with_suffix(""))
        rows = [line.split(",") for line in path.read_text().splitlines() if line]
        history[name] = [(int(float(step)), float(value)) for step, value in rows]
    return history


def plot_learning_curve(
    history: Mapping[str, list[tuple[int, float]]], path: Path, title: str
) -> None:
    """Draws evaluation success rate and training return against frames into a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    panels = [
        ("eval/success_rate", "evaluation success rate"),
        ("train/episode_return", "training episode return"),
        ("train/loss", "loss"),
    ]
    figure, axes = plt.subplots(1, len(panels), figsize=(4.4 * len(panels), 3.2))
    for axis, (name, label) in zip(axes, panels, strict=True):
        points = history.get(name, [])
        if points:
            steps, values = zip(*points, strict=True)
            axis.plot(steps, values, marker="o" if len(points) < 30 else None, linewidth=1.2)
        else:
            axis.text(0.5, 0.5, "no data yet", ha="center", va="center", transform=axis.transAxes)
        axis.set(title=label, xlabel="frames")
    axes[0].set_ylim(-0.02, 1.02)
    figure.suptitle(title)
    save_figure(figure, path)


def save_figure(figure: Any, path: Path) -> None:
    """Writes a matplotlib figure to a PNG atomically (a temporary file renamed) and closes it."""
    from matplotlib import pyplot as plt

    figure.tight_layout()
    temporary = path.with_name(f".{path.name}.tmp.png")
    figure.savefig(temporary, dpi=90)
    plt.close(figure)
    temporary.replace(path)


def evaluate_policy(run: Run, policy: Any) -> dict[str, Any]:
    """Evaluates a greedy policy with mjland.evaluate on the evaluation seeds."""
    from mjland import evaluate

    cfg = run.cfg["eval"]
    task_kwargs = {**run.cfg["env"]["task_kwargs"], **cfg["task_kwargs"]}
    # On the task's own control step, as users evaluate: a policy trained at a longer one holds
    # its actions (policies.NetworkPolicy), which repeats the training env's physics exactly.
    environment_kwargs = dict(run.cfg["env"]["environment_kwargs"] or {})
    environment_kwargs.pop("control_timestep", None)
    return evaluate.evaluate(
        run.task,
        policy,
        episodes=cfg["episodes"],
        seed=cfg["seed"],
        task_kwargs=task_kwargs,
        environment_kwargs=environment_kwargs or None,
    )


def evaluate_and_log(
    run: Run,
    logger: RunLogger,
    policy: Any,
    frames: int,
    network: torch.nn.Module,
    policy_section: Mapping[str, Any],
) -> dict[str, Any]:
    """Evaluates a greedy policy, logs its scalars, keeps it if it is the run's best so far."""
    report = evaluate_policy(run, policy)
    logger.log(evaluation_scalars(report, run), frames)
    keep_best(run, frames, network, policy_section, report)
    return report


def evaluation_scalars(report: Mapping[str, Any], run: Run) -> dict[str, float]:
    """Returns the scalars logged of an evaluation report, with the run's wall clock so far."""
    values = {"eval/success_rate": report["success_rate"], "eval/wall_s": run.wall_s}
    mean_return = report["metrics"].get("return", {}).get("mean")
    if mean_return is not None:
        values["eval/return"] = mean_return
    return values


# -- Checkpoints. ----------------------------------------------------------------------------


def rng_states() -> dict[str, Any]:
    """Returns the RNG states training draws from (torch, CUDA, Python)."""
    states: dict[str, Any] = {"torch": torch.get_rng_state(), "python": random.getstate()}
    if torch.cuda.is_available():
        states["cuda"] = torch.cuda.get_rng_state_all()
    return states


def set_rng_states(states: Mapping[str, Any]) -> None:
    """Restores RNG states saved by rng_states."""
    torch.set_rng_state(states["torch"])
    version, internal, gauss = states["python"]
    random.setstate((version, tuple(internal), gauss))
    if "cuda" in states and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(list(states["cuda"]))


def policy_metadata(run: Run, network_spec: Mapping[str, Any], action: Mapping[str, Any]) -> dict:
    """Returns the metadata["policy"] section CheckpointPolicy rebuilds the policy from."""
    section = {
        "observation_keys": [entry[0] for entry in network_spec["inputs"]],
        "network": dict(network_spec),
        "action": dict(action),
    }
    timestep = training_timestep(run)
    if timestep is not None:
        section["control_timestep"] = timestep
    return section


def training_timestep(run: Run) -> float | None:
    """Returns the control step a recipe trains at when it overrides the task's, else None."""
    timestep = (run.cfg["env"]["environment_kwargs"] or {}).get("control_timestep")
    return None if timestep is None else float(timestep)


def run_metadata(run: Run, frames: int) -> dict[str, Any]:
    """Returns what every checkpoint of a run records: recipe, task, frames, seed, versions."""
    from mjland import evaluate, tasks

    domain, name = tasks.split_name(run.task)
    return {
        "recipe_name": run.name,
        "recipe": run.cfg,
        "task": run.task,
        "frames": int(frames),
        "seed": run.cfg["seed"],
        "versions": evaluate.versions(),
        "task_hash": tasks.task_hash(domain, name),
        "wall_s": run.wall_s,
        "machine": machine(),
    }


def machine() -> str:
    """Returns a one-line description of this machine: CPU model, cores and GPU if any."""
    import os
    import platform

    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    text = f"{cpu}, {os.cpu_count()} cores, {platform.system()}"
    if torch.cuda.is_available():
        text += f", {torch.cuda.get_device_name(0)}"
    return text


def save_training(
    run: Run,
    frames: int,
    modules: Mapping[str, torch.nn.Module],
    optimizers: Mapping[str, torch.optim.Optimizer],
    policy: tuple[torch.nn.Module, dict[str, Any]],
    buffer: TensorDictReplayBuffer,
    extra: Mapping[str, Any] | None = None,
) -> None:
    """Writes checkpoint.safetensors, policy.safetensors and (if configured) buffer.safetensors.

    modules: every nn.Module whose state dict is saved (loss modules hold online and target
    networks; exploration modules their annealing). policy: (greedy network, policy metadata).
    """
    tensors: dict[str, torch.Tensor] = {}
    network, policy_section = policy
    for name, value in network.state_dict().items():
        tensors[f"policy.{name}"] = value.detach().clone()  # the loss shares these weights
    for key, module in modules.items():
        for name, value in module.state_dict().items():
            tensors[f"{key}.{name}"] = value
    encoded_optim, optim_tensors = policies.pack_state(
        {k: o.state_dict() for k, o in optimizers.items()}, "optim"
    )
    encoded_rng, rng_tensors = policies.pack_state(rng_states(), "rng")
    tensors.update(optim_tensors)
    tensors.update(rng_tensors)
    metadata = run_metadata(run, frames)
    metadata.update(
        {
            "policy": policy_section,
            "modules": sorted(modules),
            "optimizers": encoded_optim,
            "rng": encoded_rng,
            "buffer_saved": bool(run.cfg["replay_buffer"]["checkpoint"]),
            "extra": dict(extra or {}),
        }
    )
    if run.cfg["replay_buffer"]["checkpoint"]:
        save_buffer(buffer, run.dir / "buffer.safetensors")
    policies.save_checkpoint(run.dir / "checkpoint.safetensors", tensors, metadata)
    policy_tensors = {k: v for k, v in tensors.items() if k.startswith("policy.")}
    policy_only = run_metadata(run, frames)
    policy_only["policy"] = policy_section
    policies.save_checkpoint(run.dir / "policy.safetensors", policy_tensors, policy_only)


def keep_best(
    run: Run,
    frames: int,
    network: torch.nn.Module,
    policy_section: Mapping[str, Any],
    report: Mapping[str, Any],
) -> bool:
    """Writes best_policy.safetensors when an evaluation is at least the best one so far.

    Judged on the recipe's evaluation seeds (never a card's episodes); the later of equal
    evaluations wins. Returns whether it was written.
    """
    path = run.dir / "best_policy.safetensors"
    if path.is_file():
        _, metadata = policies.load_checkpoint(path)
        if report["success_rate"] < metadata["evaluation"]["success_rate"]:
            return False
    tensors = {f"policy.{k}": v.detach().clone() for k, v in network.state_dict().items()}
    metadata = run_metadata(run, frames)
    metadata["policy"] = dict(policy_section)
    metadata["evaluation"] = {
        "success_rate": report["success_rate"],
        "episodes": report["episodes"],
        "seed": report["seed"],
    }
    policies.save_checkpoint(path, tensors, metadata)
    return True


def restore_training(
    run: Run,
    modules: Mapping[str, torch.nn.Module],
    optimizers: Mapping[str, torch.optim.Optimizer],
    buffer: TensorDictReplayBuffer,
) -> dict[str, Any]:
    """Loads a resumed run's state into freshly built modules, optimizers and buffer.

    Returns the checkpoint's `extra` section. The buffer comes back when it was saved;
    otherwise it starts empty and refills (collector.init_random_frames counts again).
    """
    tensors, metadata = run.resumed["tensors"], run.resumed["metadata"]
    for key, module in modules.items():
        prefix = f"{key}."
        state = {k.removeprefix(prefix): v for k, v in tensors.items() if k.startswith(prefix)}
        module.load_state_dict(state)
    states = policies.unpack_state(metadata["optimizers"], tensors)
    for key, optimizer in optimizers.items():
        optimizer.load_state_dict(states[key])
    set_rng_states(policies.unpack_state(metadata["rng"], tensors))
    path = run.dir / "buffer.safetensors"
    if metadata.get("buffer_saved") and path.is_file():
        load_buffer(buffer, path)
    return metadata.get("extra", {})


def quiet_torchrl() -> None:
    """Keeps TorchRL's INFO lines off stderr, where the progress bar lives."""
    logging.getLogger("torchrl").setLevel(logging.WARNING)


def due(frames: int, previous: int, interval: int) -> bool:
    """Returns whether a multiple of `interval` was crossed going from `previous` to `frames`."""
    return interval > 0 and frames // interval > previous // interval

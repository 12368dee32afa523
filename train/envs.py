"""The training envs of a recipe, the observation keys networks read, baseline demonstrations."""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import torch
from tensordict import TensorDict
from torchrl.envs import (
    CatFrames,
    Compose,
    DoubleToFloat,
    InitTracker,
    RewardScaling,
    RewardSum,
    TransformedEnv,
    UnsqueezeTransform,
)

from mjland import policies, tasks
from mjland.envs.torchrl_env import make_torchrl
from mjland.train.config import Env, RecipeError, Run

_DEMO_SEED_OFFSET = 2**29  # (-) demonstration episodes use seed + 2**29 + i: still >= 2**30
_STATISTICS_FRAMES = 256  # (frames, all worlds together) of random actions, for input statistics
_MIN_SPREAD = 1e-3  # (-) the smallest standard deviation an input is divided by


@functools.cache
def observation_specs(task: str) -> dict[str, Any]:
    """Returns the policy's observation specs of a task (its dm_control observation_spec).

    Only these keys feed a policy: the outcome keys (success, reason, metrics, context) the
    TorchRL envs carry beside them never do.
    """
    env = tasks.load(*tasks.split_name(task))
    specs = dict(env.observation_spec())
    env.close()
    return specs


def is_image(spec: Any) -> bool:
    """Returns whether an observation spec is an image (policies.is_image_shape)."""
    return policies.is_image_shape(spec.shape)


def float_image_keys(task: str) -> list[str]:
    """Returns the task's float image observation keys (depth)."""
    return [
        name
        for name, spec in observation_specs(task).items()
        if is_image(spec) and np.dtype(spec.dtype).kind == "f"
    ]


def vector_keys(task: str) -> list[str]:
    """Returns the task's vector observation keys: those input statistics normalise."""
    return [name for name, spec in observation_specs(task).items() if not is_image(spec)]


def network_inputs(
    task: str,
    scales: Mapping[str, Any] | str | None = None,
    statistics: Mapping[str, tuple[list[float], list[float]]] | None = None,
    frame_stack: int = 1,
) -> list[list[Any]]:
    """Returns [[key, shape, scale], ...] (or [key, shape, scale, offset]) for a Network.

    Images are scaled by 1 / their maximum. `scales` (a recipe's network.input_scales) sets
    the factor of named keys, so that inputs of metres and metres per second enter the
    network at order one. `scales="auto"` takes every vector input's (mean, standard
    deviation) from `statistics` (input_statistics) instead: the network then feeds
    (x - mean) / std. Either way the factors are part of the network spec, so the shipped
    policy applies the same ones. With `frame_stack` k > 1 every input is k observations side
    by side as the training env's CatFrames gives them (policies.stacked_shape): a vector of d
    elements k * d (a factor list repeated k times), an image k times its channels.
    """
    specs = {key: _StackedSpec(spec, frame_stack) for key, spec in observation_specs(task).items()}
    if scales == "auto":
        return [_normalised(key, spec, (statistics or {}).get(key)) for key, spec in specs.items()]
    unknown = sorted(set(scales or {}) - set(specs))
    if unknown:
        raise RecipeError(
            f"network.input_scales names {', '.join(unknown)}, not observations of {task} "
            f"({', '.join(specs)})"
        )
    inputs = []
    for key, spec in specs.items():
        scale = _image_scale(spec)
        scale = (scales or {}).get(key, scale)
        if isinstance(scale, list):
            if len(spec.shape) != 1 or len(scale) != spec.observed:
                raise RecipeError(
                    f"network.input_scales.{key} has {len(scale)} factors; {key} has shape "
                    f"[{spec.observed}] (give one number, or one per element of a vector)"
                )
            scale = [float(v) for v in scale] * frame_stack
        elif isinstance(scale, int | float) and not isinstance(scale, bool):
            scale = float(scale)
        else:
            raise RecipeError(f"network.input_scales.{key} must be a number or a list of them")
        inputs.append([key, list(spec.shape), scale])
    return inputs


class _StackedSpec:
    """An observation's spec as a network reads it: `frames` observations side by side."""

    def __init__(self, spec: Any, frames: int) -> None:
        self.spec = spec
        self.observed = int(spec.shape[0])  # a vector's elements (every task's are 1-D)
        self.shape = tuple(policies.stacked_shape(spec.shape, frames))


def _image_scale(stacked: _StackedSpec) -> float:
    spec = stacked.spec
    if is_image(spec) and hasattr(spec, "maximum"):
        return 1.0 / float(np.max(spec.maximum))
    return 1.0


def _normalised(
    key: str, spec: _StackedSpec, stats: tuple[list[float], list[float]] | None
) -> list:
    if is_image(spec.spec) or stats is None:
        return [key, list(spec.shape), _image_scale(spec)]
    mean, std = stats
    return [key, list(spec.shape), [1.0 / s for s in std], [float(m) for m in mean]]


def run_inputs(run: Run, scales: Mapping[str, Any] | str) -> list[list[Any]]:
    """Returns a run's network inputs: `scales="auto"` measures the statistics once, and a
    resumed run keeps the ones its checkpoint was trained with."""
    frames = run.cfg.env.frame_stack
    if scales != "auto":
        return network_inputs(run.task, scales, frame_stack=frames)
    if run.resumed:
        return run.resumed["metadata"]["policy"]["network"]["inputs"]
    statistics = input_statistics(run.cfg.env, run.cfg.seed)
    return network_inputs(run.task, "auto", statistics, frame_stack=frames)


def input_statistics(env: Env, seed: int) -> dict[str, tuple[list[float], list[float]]]:
    """Returns each vector observation's (mean, std) per element over random-action steps.

    The statistics of TorchRL's ObservationNorm.init_stats, gathered as it gathers them (on
    the recipe's training env, rollouts of uniformly random actions that each stop at the first
    episode end, until they hold _STATISTICS_FRAMES frames), in one set of rollouts for every
    key where init_stats makes its own per key; under their own torch seed so that the figures
    depend on `seed` alone. Spreads below 1e-3 (a constant input) are raised to it, and those
    below the task's declared spread of an input (tasks.input_spreads: the ship's deck motion,
    which random flights end before seeing) to that.
    """
    floors = tasks.input_spreads(*tasks.split_name(env.task))
    keys = vector_keys(env.task)
    with torch.random.fork_rng():
        torch.manual_seed(seed)
        base = make_env(env, seed)
        try:
            rollouts, frames = [], 0
            while frames < _STATISTICS_FRAMES:
                rollout = base.rollout(max_steps=_STATISTICS_FRAMES)
                frames += rollout.numel()
                rollouts.append(rollout.select(*keys))
        finally:
            base.close(raise_if_closed=False)
    data = torch.cat(rollouts, dim=1)  # (worlds, steps)
    statistics = {}
    for key in keys:
        values = data.get(key)
        mean, std = values.mean((0, 1)), values.std((0, 1))
        std = torch.clamp(std.reshape(-1), min=_MIN_SPREAD)
        if key in floors:  # per element of one observation: repeated over a stack
            floor = torch.tensor(floors[key], dtype=std.dtype).reshape(-1)
            std = torch.maximum(std, floor.repeat(std.numel() // floor.numel()))
        statistics[key] = (mean.reshape(-1).tolist(), std.tolist())
    return statistics


def action_spec(env: Env, seed: int) -> Any:
    """Returns the unbatched action spec of a recipe's training env (built, read and closed)."""
    probe = make_env(env, seed)
    try:
        return probe.action_spec_unbatched
    finally:
        probe.close(raise_if_closed=False)


def transition_keys(task: str) -> list[Any]:
    """Returns the keys a replay buffer keeps of a transition (no outcome keys)."""
    observation = list(observation_specs(task))
    flags = ["reward", "done", "terminated", "truncated"]
    return [*observation, "action", *(("next", k) for k in [*observation, *flags])]


def make_env(env: Env, seed: int, device: str = "cpu") -> TransformedEnv:
    """Returns the training env of a recipe's env section: world i seeded `seed + i`.

    The batched env, with float64 keys cast to float32, an InitTracker (OU noise resets on
    it), a RewardSum (episode returns for the logs), when env.frame_stack is k > 1 TorchRL's
    CatFrames over the observations (each the last k side by side, oldest first, images along
    their channels, a one-channel image given its channel axis first; a new episode's first
    observation repeated), and, when env.reward_scale is not 1, the rewards scaled for
    learning.
    """
    domain, task = tasks.split_name(env.task)
    base = make_torchrl(
        domain,
        task,
        seed=seed,
        num_envs=env.num_envs,
        task_kwargs=env.task_kwargs,
        environment_kwargs=env.environment_kwargs,
        device=device,
    )
    transforms = [DoubleToFloat(), InitTracker(), RewardSum()]  # RewardSum: the task's returns
    if env.frame_stack > 1:
        specs = observation_specs(env.task)
        flat = [key for key, spec in specs.items() if is_image(spec) and len(spec.shape) == 2]
        if flat:
            transforms.append(UnsqueezeTransform(-1, in_keys=flat))
        transforms.append(CatFrames(N=env.frame_stack, dim=-1, in_keys=list(specs), padding="same"))
    if env.reward_scale != 1.0:
        transforms.append(RewardScaling(loc=0.0, scale=env.reward_scale))
    return TransformedEnv(base, Compose(*transforms))


def env_factory(run: Run, seed: int) -> Callable[[], TransformedEnv]:
    """Returns a picklable function building the run's env seeded `seed` (for Ray workers too)."""
    return functools.partial(make_env, run.cfg.env, seed, "cpu")


def recipe_env(run: Run, seed: int) -> Any:
    """Returns the dm_control env of a recipe (its task kwargs and control step), seeded
    `random = seed`: the env its demonstrations and DAgger's flights are flown in."""
    env_cfg = run.cfg.env
    return tasks.load(
        *tasks.split_name(run.task),
        {**env_cfg.task_kwargs, "random": seed},
        env_cfg.environment_kwargs or None,
    )


def record_baseline(
    run: Run,
    episodes: int,
    keys: list[str],
    encode: Callable[[list[Any]], torch.Tensor],
    controller: str = "baseline",
) -> list[TensorDict]:
    """Returns one TensorDict [steps] per episode of the task's baseline controller (demo = True),
    or of its privileged teacher (`controller="teacher"`, mjland.tasks.teacher).

    Episode i runs the dm_control env of the recipe (task kwargs and control step) with
    random = seed + 2**29 + i; float64 observations are cast to float32 as in the training
    env, and stacked as its CatFrames stacks them (env.frame_stack); `encode` turns the
    episode's actions into the env's action tensor (one-hot, or float).
    """
    domain, name = tasks.split_name(run.task)
    env_cfg = run.cfg.env
    recorded = []
    stacks = {key: env_cfg.frame_stack for key in keys}
    for episode in range(episodes):
        seed = run.cfg.seed + _DEMO_SEED_OFFSET + episode
        env = recipe_env(run, seed)
        make = tasks.teacher if controller == "teacher" else tasks.baseline
        policy = make(domain, name)
        time_step = env.reset()
        policy.reset(env, seed)
        rows: dict[str, list[Any]] = {"obs": [], "action": [], "next": [], "reward": [], "end": []}
        while not time_step.last():
            action = policy(time_step.observation)
            next_step = env.step(action)
            rows["obs"].append(time_step.observation)
            rows["action"].append(action)
            rows["next"].append(next_step.observation)
            rows["reward"].append(float(next_step.reward or 0.0) * env_cfg.reward_scale)
            terminated = next_step.last() and next_step.discount == 0.0
            rows["end"].append((next_step.last(), terminated))
            time_step = next_step
        env.close()
        recorded.append(_episode(rows, keys, encode, stacks))
    return recorded


def stacked_frames(values: np.ndarray, frames: int) -> np.ndarray:
    """Returns an episode's observations (T, ...) as a frame stack sees them: row t holds rows
    t - frames + 1 ... t side by side as policies.stack_frames lays them out (a vector (T, d)
    becomes (T, frames * d), an image (T, H, W) (T, H, W, frames)), the first row standing in
    for those before it (CatFrames' padding="same")."""
    if frames == 1:
        return values
    if values.ndim == 3:  # one-channel images: their channel axis made
        values = values[..., None]
    padded = np.concatenate([np.repeat(values[:1], frames - 1, axis=0), values])
    steps = len(values)
    return np.concatenate([padded[i : i + steps] for i in range(frames)], axis=-1)


def _episode(
    rows: Mapping[str, list[Any]],
    keys: list[str],
    encode: Callable[[list[Any]], torch.Tensor],
    stacks: Mapping[str, int] | None = None,
) -> TensorDict:
    """Returns one recorded episode as a TensorDict [steps] in the replay buffer's layout;
    `stacks` gives the frames each stacked key holds."""
    steps = len(rows["action"])

    def stack(key: str) -> tuple[torch.Tensor, torch.Tensor]:
        # the episode's observations, then its last next one: (steps + 1, ...)
        values = np.stack([o[key] for o in rows["obs"]] + [rows["next"][-1][key]])
        values = stacked_frames(values, (stacks or {}).get(key, 1))
        tensor = torch.as_tensor(  # float64 -> float32, as the env's
            values, dtype=torch.float32 if values.dtype == np.float64 else None
        )
        return tensor[:-1], tensor[1:]

    ends = torch.tensor(rows["end"], dtype=torch.bool)
    observed = {key: stack(key) for key in keys}
    return TensorDict(
        {
            **{key: now for key, (now, _) in observed.items()},
            "action": encode(rows["action"]),
            "demo": torch.ones(steps, 1, dtype=torch.bool),
            "next": {
                **{key: after for key, (_, after) in observed.items()},
                "reward": torch.tensor(rows["reward"], dtype=torch.float32)[:, None],
                "done": ends[:, :1],
                "terminated": ends[:, 1:],
                "truncated": ends[:, :1] & ~ends[:, 1:],
            },
        },
        batch_size=[steps],
    )

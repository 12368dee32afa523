"""TorchRL adapter: mjland tasks as TorchRL envs, with the episode outcome as tensor keys."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import torch
from torchrl.data import Bounded, Categorical, Unbounded
from torchrl.envs import SerialEnv
from torchrl.envs.gym_like import default_info_dict_reader
from torchrl.envs.libs.dm_control import DMControlWrapper

from mjland import tasks
from mjland.envs.batch import BatchedEnv
from mjland.tasks import base


def outcome_arrays(outcome: Mapping[str, Any], names: tuple[str, ...]) -> dict[str, np.ndarray]:
    """Returns an outcome dict as arrays: success (bool), reason (index into REASONS), metrics.

    A metric that does not apply (None) becomes NaN.
    """
    arrays = {
        "success": np.array([bool(outcome["success"])]),
        "reason": np.array([base.REASON_INDEX[outcome["reason"]]], dtype=np.int64),
    }
    for name in names:
        value = outcome.get(name)
        arrays[name] = np.array([np.nan if value is None else float(value)])
    return arrays


class MjlandTorchEnv(DMControlWrapper):
    """DMControlWrapper over an mjland dm_control env; every step carries the outcome keys.

    Keys beside the observation: `success` (bool), `reason` (int64, an index into
    mjland.tasks.base.REASONS; 0 "running" until the episode ends), and each of the task's
    metrics and context values (float64, NaN where they do not apply). Time limits come out as
    `truncated`, true terminals as `terminated`.
    """

    def __init__(self, env: Any, **kwargs: Any) -> None:
        super().__init__(env=env, **kwargs)
        task = env.task
        self._outcome_names = (*task.metric_names, *task.context_names)
        self.control_timestep = float(env.control_timestep())
        spec = {
            "success": Categorical(2, shape=(1,), dtype=torch.bool),
            "reason": Bounded(0, len(base.REASONS) - 1, shape=(1,), dtype=torch.int64),
            **{name: Unbounded(shape=(1,), dtype=torch.float64) for name in self._outcome_names},
        }
        self.set_info_dict_reader(default_info_dict_reader(list(spec), spec=spec))

    def _outcome(self) -> dict[str, np.ndarray]:
        return outcome_arrays(self._env.task.outcome(self._env.physics), self._outcome_names)

    def _output_transform(self, timestep_tuple: Any) -> tuple:
        observation, reward, terminated, truncated, done, _ = super()._output_transform(
            timestep_tuple
        )
        return observation, reward, terminated, truncated, done, self._outcome()


def make_torchrl(
    domain: str,
    task: str,
    seed: int = 0,
    num_envs: int = 1,
    task_kwargs: Mapping[str, Any] | None = None,
    environment_kwargs: Mapping[str, Any] | None = None,
    device: str | torch.device = "cpu",
    backend: str | None = None,
) -> Any:
    """Returns a TorchRL env of a task.

    num_envs = 1: the dm_control env behind DMControlWrapper (MjlandTorchEnv). num_envs > 1:
    by default the batched env (mjland.envs.batch.BatchedEnv, N worlds in one mujoco.batch);
    backend="warp" the batched env on MuJoCo Warp (the `gpu` extra), on `device`;
    backend="dm_control" gives a SerialEnv of dm_control envs instead, the reference path.
    World i is seeded with `seed + i` either way, and both give the same episodes.
    """
    tasks.check(domain, task)
    if num_envs < 1:
        raise tasks.TaskError(f"num_envs must be >= 1, got {num_envs}")
    if backend not in (None, "batch", "warp", "dm_control"):
        raise tasks.TaskError(f"unknown backend {backend!r}; known: batch, warp, dm_control")
    if backend in ("batch", "warp") or (backend is None and num_envs > 1):
        return BatchedEnv(
            domain,
            task,
            num_envs,
            seed,
            task_kwargs,
            environment_kwargs,
            device=device,
            backend="warp" if backend == "warp" else "mujoco",
        )

    def make(world_seed: int) -> MjlandTorchEnv:
        kwargs = {**(task_kwargs or {}), "random": world_seed}
        env = MjlandTorchEnv(tasks.load(domain, task, kwargs, environment_kwargs), device=device)
        env.set_seed(world_seed)
        return env

    if num_envs == 1:
        return make(seed)
    return SerialEnv(num_envs, [lambda i=i: make(seed + i) for i in range(num_envs)], device=device)

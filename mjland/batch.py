"""Batched simulation: one TorchRL env stepping N worlds of a task with mujoco.batch.

The worlds run the task's own `Worlds` logic (the object its dm_control task runs with
N = 1), over arrays bound to one `mujoco.batch.Batch`: observations, rewards, touchdown and
outcome come from the same code as `mjland.load`. World i's episodes draw from
`RandomState(seed + i)` across resets, so world i of a batch seeded S replays the dm_control
env seeded S + i.

    env = BatchedEnv("ship_landing", "vertical", num_envs=256, seed=0)
    rollout = env.rollout(100, break_when_any_done=False)
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import mujoco
import mujoco.batch
import numpy as np
import torch
from dm_env import specs as dm_specs
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, OneHot, Unbounded
from torchrl.envs import EnvBase

from mjland.tasks import common

_TORCH_DTYPES = {
    np.dtype(np.float64): torch.float64,
    np.dtype(np.float32): torch.float32,
    np.dtype(np.uint8): torch.uint8,
    np.dtype(np.int64): torch.int64,
    np.dtype(np.int32): torch.int32,
}
_ACTUATION = int(mujoco.mjtDisableBit.mjDSBL_ACTUATION)


def _observation_spec(spec: Any, num_envs: int, device: Any) -> Any:
    dtype = _TORCH_DTYPES[np.dtype(spec.dtype)]
    shape = (num_envs, *spec.shape)
    if isinstance(spec, dm_specs.BoundedArray):
        low = torch.as_tensor(np.broadcast_to(spec.minimum, spec.shape).copy(), dtype=dtype)
        high = torch.as_tensor(np.broadcast_to(spec.maximum, spec.shape).copy(), dtype=dtype)
        return Bounded(
            low.expand(shape), high.expand(shape), shape=shape, dtype=dtype, device=device
        )
    return Unbounded(shape=shape, dtype=dtype, device=device)


class BatchedEnv(EnvBase):
    """A TorchRL env with batch size [num_envs] over one mujoco.batch.Batch of a task.

    Finished worlds are reset through TorchRL's `_reset` masks (the terminal observation stays
    under "next"); `success`, `reason` (index into mjland.tasks.common.REASONS) and the task's
    metrics ride along as tensor keys, as in mjland.make_torchrl. `threads` is the batch's
    thread count (0: all CPUs).
    """

    def __init__(
        self,
        domain: str,
        task: str,
        num_envs: int,
        seed: int = 0,
        task_kwargs: Mapping[str, Any] | None = None,
        environment_kwargs: Mapping[str, Any] | None = None,
        device: str | torch.device = "cpu",
        threads: int = 0,
    ) -> None:
        from mjland import tasks

        if num_envs < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        device = torch.device(device)
        if device.type == "cuda" and not torch.cuda.is_available():
            raise ValueError("device='cuda' requested but torch sees no CUDA device")
        super().__init__(device=device, batch_size=torch.Size([num_envs]))
        kwargs = {**(task_kwargs or {}), "random": seed}
        # A dm_control env of the task supplies the compiled model, the specs and the limits.
        reference = tasks.load(domain, task, kwargs, environment_kwargs)
        self._task = reference.task
        self.control_timestep = float(reference.control_timestep())
        model = mujoco.MjModel.__copy__(reference.physics.model.ptr)
        self._substeps = round(self.control_timestep / model.opt.timestep)
        limit = reference.task.time_limit
        self._max_steps = int(np.ceil(limit / self.control_timestep - 1e-9))
        self._batch = mujoco.batch.Batch(model, nsim=num_envs, nthread=threads, persistent=True)
        batch = self._batch
        self._disable_flags = batch.expand("opt.disableflags")
        time = batch.bind("time")
        self._sim = common.SimArrays(
            batch.bind("qpos"),
            batch.bind("qvel"),
            batch.bind("act"),
            batch.bind("ctrl"),
            batch.bind("sensordata"),
            lambda: time,
            batch.expand("opt.wind"),
        )
        self._worlds = self._task.make_worlds(model, num_envs)
        self._seed = seed
        self._randoms = [np.random.RandomState(seed + i) for i in range(num_envs)]
        self._steps = np.zeros(num_envs, dtype=np.int64)
        self._outcome_names = (*self._worlds.metric_names, *self._worlds.context_names)
        self._task_keys = tuple(reference.observation_spec())
        self._make_specs(reference)
        reference.physics.free()

    def _make_specs(self, reference: Any) -> None:
        n, device = self.batch_size[0], self.device
        observation = {
            name: _observation_spec(spec, n, device)
            for name, spec in reference.observation_spec().items()
        }
        observation["success"] = Categorical(2, shape=(n, 1), dtype=torch.bool, device=device)
        observation["reason"] = Bounded(
            0, len(common.REASONS) - 1, shape=(n, 1), dtype=torch.int64, device=device
        )
        for name in self._outcome_names:
            observation[name] = Unbounded(shape=(n, 1), dtype=torch.float64, device=device)
        self.observation_spec = Composite(observation, shape=(n,), device=device)
        action = reference.action_spec()
        if isinstance(action, dm_specs.DiscreteArray):
            self.action_spec = OneHot(
                action.num_values, shape=(n, action.num_values), device=device
            )
        else:
            low = torch.as_tensor(np.broadcast_to(action.minimum, action.shape).copy())
            high = torch.as_tensor(np.broadcast_to(action.maximum, action.shape).copy())
            shape = (n, *action.shape)
            self.action_spec = Bounded(
                low.expand(shape),
                high.expand(shape),
                shape=shape,
                dtype=torch.float64,
                device=device,
            )
        self.reward_spec = Unbounded(shape=(n, 1), dtype=torch.float64, device=device)
        flag = Categorical(2, shape=(n, 1), dtype=torch.bool, device=device)
        self.done_spec = Composite(
            done=flag.clone(), terminated=flag.clone(), truncated=flag.clone(), shape=(n,)
        )

    @property
    def batch(self) -> mujoco.batch.Batch:
        """Returns the mujoco.batch.Batch the worlds run in."""
        return self._batch

    @property
    def worlds(self) -> common.Worlds:
        """Returns the task logic of the N worlds."""
        return self._worlds

    def _set_seed(self, seed: int | None) -> None:
        self._seed = 0 if seed is None else int(seed)
        self._randoms = [np.random.RandomState(self._seed + i) for i in range(self.batch_size[0])]

    def _begin(self, ids: np.ndarray) -> None:
        """Starts new episodes in worlds `ids`, as dm_control's reset does for one."""
        batch, sim = self._batch, self._sim
        batch.reset(ids, stage=mujoco.mjtStage.mjSTAGE_NONE)
        draws = [self._task.draw_episode(self._randoms[i]) for i in ids]
        self._worlds.begin(sim, ids, draws)
        # dm_control computes the first observation with actuation disabled: do the same.
        self._disable_flags[ids] = self._disable_flags[ids].astype(int) | _ACTUATION
        batch.forward(ids)
        self._disable_flags[ids] = self._disable_flags[ids].astype(int) & ~_ACTUATION
        self._steps[ids] = 0

    def _output(
        self, terminated: np.ndarray, truncated: np.ndarray, reward: np.ndarray | None
    ) -> TensorDict:
        arrays = dict(self._worlds.observe(self._sim))
        reason = self._worlds.reason.copy()
        reason[truncated] = common.REASON_INDEX["timeout"]
        arrays["reason"] = reason[:, None]
        arrays["success"] = np.isin(
            reason, [common.REASON_INDEX[r] for r in common.SUCCESS_REASONS]
        )[:, None]
        for name in self._outcome_names:
            arrays[name] = self._worlds.values[name][:, None]
        arrays["terminated"] = terminated[:, None]
        arrays["truncated"] = truncated[:, None]
        arrays["done"] = (terminated | truncated)[:, None]
        if reward is not None:
            arrays["reward"] = reward[:, None]
        tensors = {
            # Copies: observations can be views of the batch's buffers, which the next call
            # overwrites.
            name: torch.from_numpy(np.array(value))
            for name, value in arrays.items()
        }
        out = TensorDict(tensors, batch_size=self.batch_size)
        return out.to(self.device) if self.device.type != "cpu" else out

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs: Any) -> TensorDictBase:
        n = self.batch_size[0]
        mask = None if tensordict is None else tensordict.get("_reset", None)
        ids = np.arange(n) if mask is None else np.flatnonzero(mask.reshape(n).cpu().numpy())
        if ids.size:
            self._begin(ids)
        running = np.zeros(n, dtype=bool)
        return self._output(running, running.copy(), None)

    def _actions(self, action: torch.Tensor) -> np.ndarray:
        values = action.detach().cpu().numpy()
        if isinstance(self.action_spec, OneHot):
            return values.argmax(axis=-1)
        return values.astype(np.float64)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        batch, sim, worlds = self._batch, self._sim, self._worlds
        worlds.apply_action(sim, self._actions(tensordict.get("action")))
        for _ in range(self._substeps):
            worlds.drive(sim)
            worlds.blow(sim)
            before, time_before = sim.sensordata.copy(), sim.time().copy()
            batch.step(nstep=1, stage=mujoco.mjtStage.mjSTAGE_VEL)
            worlds.watch(sim, before, time_before)
        worlds.judge(sim)
        self._steps += 1
        reward = worlds.reward(sim)
        terminated = ~worlds.running()
        truncated = (self._steps >= self._max_steps) & ~terminated
        return self._output(terminated, truncated, reward)

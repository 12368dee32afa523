"""Batched simulation: one TorchRL env stepping N worlds of a task with mujoco.batch.

The worlds (mjland.envs.worlds.WorldBatch) run the task's own `Worlds` logic (the object its
dm_control task runs with N = 1) through the same physics-step loop
(mjland.tasks.base.physics_steps), over arrays bound to one `mujoco.batch.Batch`:
observations, rewards, touchdown and outcome come from the same code as `mjland.load`. World
i's episodes draw from `RandomState(seed + i)` across resets, so world i of a batch seeded S
replays the dm_control env seeded S + i.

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

from mjland import tasks
from mjland.envs.worlds import WorldBatch
from mjland.tasks import base

_TORCH_DTYPES = {
    np.dtype(np.float64): torch.float64,
    np.dtype(np.float32): torch.float32,
    np.dtype(np.uint8): torch.uint8,
    np.dtype(np.int64): torch.int64,
    np.dtype(np.int32): torch.int32,
}


def _torch_spec(spec: Any, num_envs: int, device: Any) -> Any:
    """Returns a dm_env array spec as TorchRL's, with a leading axis of num_envs."""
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
    under "next"); `success`, `reason` (index into mjland.tasks.base.REASONS) and the task's
    metrics ride along as tensor keys, as in mjland.make_torchrl. `threads` is the batch's
    thread count (0: all CPUs). `backend="warp"` runs the worlds in MuJoCo Warp on the env's
    device (mjland.envs.warp_batch; the `gpu` extra) instead of MuJoCo's C engine. Image
    tasks render every world with renderers (GL contexts) the env owns: `close()` frees them.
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
        backend: str = "mujoco",
    ) -> None:
        device = torch.device(device)
        if device.type == "cuda" and not torch.cuda.is_available():
            raise tasks.TaskError("device='cuda' requested but torch sees no CUDA device")
        # backend="warp" puts the worlds on the env's device (Warp's "cpu" or "cuda:i")
        warp_device = "cpu" if device.type == "cpu" else f"cuda:{device.index or 0}"
        core = WorldBatch(
            domain,
            task,
            num_envs,
            seed,
            task_kwargs,
            environment_kwargs,
            threads,
            backend=backend,
            backend_device=warp_device,
        )
        super().__init__(device=device, batch_size=torch.Size([num_envs]))
        self.core = core
        self.control_timestep = core.control_timestep
        self._make_specs()

    def _make_specs(self) -> None:
        n, device, core = self.batch_size[0], self.device, self.core
        observation = {
            name: _torch_spec(spec, n, device) for name, spec in core.observation_spec.items()
        }
        observation["success"] = Categorical(2, shape=(n, 1), dtype=torch.bool, device=device)
        observation["reason"] = Bounded(
            0, len(base.REASONS) - 1, shape=(n, 1), dtype=torch.int64, device=device
        )
        for name in core.outcome_names:
            observation[name] = Unbounded(shape=(n, 1), dtype=torch.float64, device=device)
        self.observation_spec = Composite(observation, shape=(n,), device=device)
        action = core.action_spec
        if isinstance(action, dm_specs.DiscreteArray):
            self.action_spec = OneHot(
                action.num_values, shape=(n, action.num_values), device=device
            )
        else:
            self.action_spec = _torch_spec(action, n, device)
        self.reward_spec = Unbounded(shape=(n, 1), dtype=torch.float64, device=device)
        flag = Categorical(2, shape=(n, 1), dtype=torch.bool, device=device)
        self.done_spec = Composite(
            done=flag.clone(), terminated=flag.clone(), truncated=flag.clone(), shape=(n,)
        )

    def close(self, *, raise_if_closed: bool = True) -> None:
        """Closes the worlds' renderers (GL contexts), then the env."""
        self.core.close()
        super().close(raise_if_closed=raise_if_closed)

    @property
    def batch(self) -> mujoco.batch.Batch:
        """Returns the mujoco.batch.Batch the worlds run in."""
        return self.core.batch

    @property
    def worlds(self) -> base.Worlds:
        """Returns the task logic of the N worlds."""
        return self.core.worlds

    def _set_seed(self, seed: int | None) -> None:
        self.core.seed(0 if seed is None else int(seed))

    def _output(
        self, terminated: np.ndarray, truncated: np.ndarray, reward: np.ndarray | None
    ) -> TensorDict:
        arrays = self.core.observation()
        arrays.update(
            {name: value[:, None] for name, value in self.core.outcome(truncated).items()}
        )
        arrays["terminated"] = terminated[:, None]
        arrays["truncated"] = truncated[:, None]
        arrays["done"] = (terminated | truncated)[:, None]
        if reward is not None:
            arrays["reward"] = reward[:, None]
        tensors = {name: torch.from_numpy(np.ascontiguousarray(v)) for name, v in arrays.items()}
        # On the env's device, so that setting it under "next" has nothing to move
        return TensorDict(tensors, batch_size=self.batch_size, device=self.device)

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs: Any) -> TensorDictBase:
        n = self.batch_size[0]
        mask = None if tensordict is None else tensordict.get("_reset", None)
        ids = np.arange(n) if mask is None else np.flatnonzero(mask.reshape(n).cpu().numpy())
        return self._started(ids)

    def _started(self, ids: np.ndarray) -> TensorDict:
        """Starts new episodes in worlds `ids` (none: nothing to reset); returns every world's
        output, none of them done."""
        if ids.size:
            self.core.reset(ids)
        running = np.zeros(self.batch_size[0], dtype=bool)
        return self._output(running, running.copy(), None)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        values = tensordict.get("action").detach().cpu().numpy()
        actions = _from_one_hot(values) if isinstance(self.action_spec, OneHot) else values
        reward, terminated, truncated = self.core.step(actions)
        return self._output(terminated, truncated, reward)

    def _step_and_maybe_reset(
        self, tensordict: TensorDictBase
    ) -> tuple[TensorDictBase, TensorDictBase]:
        """Steps every world, then starts new episodes in those whose episode ended: the pair
        EnvBase's gives (the step with its "next", and the next step's input with the ended
        worlds reset), the reset written into the ended worlds' rows at once instead of
        through a second `reset` call and its merge (as TorchRL's own batched envs fuse the
        two). A subclass's hooks or its own `_reset` take EnvBase's path."""
        if self._post_step_mdp_hooks is not None or type(self)._reset is not BatchedEnv._reset:
            return super()._step_and_maybe_reset(tensordict)
        if tensordict.device != self.device:
            tensordict = tensordict.to(self.device)
        tensordict = self.step(tensordict)
        following = self._step_mdp(tensordict)
        done = following.get("done").reshape(-1)
        if not done.any():
            return tensordict, following
        ids = np.flatnonzero(done.cpu().numpy())
        fresh = self._started(ids)
        rows = torch.from_numpy(ids).to(self.device)
        # What the reset does not give (the action) TorchRL's merge zeroes in the reset worlds
        # when only some of them reset, and keeps when all of them do.
        partial, given = ids.size < self.batch_size[0], set(fresh.keys())
        for key in list(following.keys()):
            if key not in given and not partial:
                continue
            merged = following.get(key).clone()
            merged[rows] = fresh.get(key)[rows] if key in given else 0
            following.set(key, merged)
        return tensordict, following


def _from_one_hot(values: np.ndarray) -> np.ndarray:
    """Returns the action index of each one-hot row (N, A); NaN where a row is not finite.

    Raises TaskError for a row that is not one 1 among 0s (an all-zero row is no action).
    """
    values = np.asarray(values, dtype=np.float64)
    finite = np.isfinite(values).all(axis=-1)
    hot = np.where(finite[:, None], values, 0.0)
    valid = np.all((hot == 0) | (hot == 1), axis=-1) & (hot.sum(axis=-1) == 1)
    if not np.all(valid | ~finite):
        rows = np.flatnonzero(~valid & finite).tolist()
        raise tasks.TaskError(
            f"one-hot actions must hold one 1 and {values.shape[-1] - 1} zeros per world; "
            f"worlds {rows} do not"
        )
    return np.where(finite, hot.argmax(axis=-1), np.nan)

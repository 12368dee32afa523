"""The replay buffer: TorchRL's, with demonstrations kept for good and a pickle-free file.

TorchRL keeps a buffer's position and priorities in attributes it does not publish; saving and
restoring a buffer reads and writes them, so they are named here once, and
tests/test_train.py checks they are still what this module expects (a TorchRL upgrade that
renames them fails that test, not a resumed run):

| TorchRL internal | what it holds |
|---|---|
| `TensorDictRoundRobinWriter._cursor` | the next slot the writer fills |
| `TensorDictRoundRobinWriter._write_count` | transitions written so far |
| `LazyTensorStorage._max_size_along_dim0(batched_data=...)` | the storage's capacity |
| `PrioritizedSampler._sum_tree`, `._min_tree` | the priority segment trees (per slot) |
| `PrioritizedSampler._max_priority` | (the largest priority so far, its slot) |
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import (
    LazyTensorStorage,
    PrioritizedSampler,
    RandomSampler,
    TensorDictReplayBuffer,
)
from torchrl.data.replay_buffers.writers import TensorDictRoundRobinWriter
from torchrl.envs.transforms import DTypeCastTransform

from mjland import policies
from mjland.train.config import ReplayBuffer, TrainingError

TORCHRL_INTERNALS = {
    TensorDictRoundRobinWriter: ("_cursor", "_write_count"),
    LazyTensorStorage: ("_max_size_along_dim0",),
    PrioritizedSampler: ("_sum_tree", "_min_tree", "_max_priority"),
}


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


def make_replay_buffer(
    cfg: ReplayBuffer, sampler: Any = None, image_keys: Sequence[Any] = ()
) -> TensorDictReplayBuffer:
    """Returns the replay buffer: TorchRL's TensorDictReplayBuffer on a LazyTensorStorage,
    a writer that keeps demonstrations and `sampler`, by default a PrioritizedSampler when
    `prioritized` and a uniform one otherwise.

    With `image_dtype: float16`, the float images among `image_keys` (with their "next"
    copies) are stored as float16 and handed out as float32: TorchRL's DTypeCastTransform,
    whose inverse the buffer applies to what it writes and whose forward to what it samples.
    """
    if sampler is None and cfg.prioritized:
        sampler = PrioritizedSampler(cfg.size, alpha=cfg.alpha, beta=cfg.beta, eps=cfg.priority_eps)
    elif sampler is None:
        sampler = RandomSampler()
    transform = None
    if cfg.image_dtype == "float16" and image_keys:
        keys = [*image_keys, *(("next", key) for key in image_keys)]
        transform = DTypeCastTransform(torch.float16, torch.float32, in_keys=keys, in_keys_inv=keys)
    return TensorDictReplayBuffer(
        storage=LazyTensorStorage(cfg.size),
        sampler=sampler,
        writer=DemonstrationWriter(),
        batch_size=cfg.batch_size,
        priority_key="td_error",
        transform=transform,
    )


def anneal_beta(buffer: TensorDictReplayBuffer, cfg: ReplayBuffer, fraction: float) -> None:
    """Sets a prioritized sampler's beta `fraction` of the way from cfg.beta to cfg.beta_end
    (Schaul et al. 2016 anneal it to 1, so that the importance weights correct the bias of
    prioritized sampling fully by the end of training); nothing when beta is fixed."""
    if cfg.beta_end is None or not isinstance(buffer.sampler, PrioritizedSampler):
        return
    buffer.sampler.beta = cfg.beta + (cfg.beta_end - cfg.beta) * min(max(fraction, 0.0), 1.0)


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


def save_buffer(buffer: TensorDictReplayBuffer, path: Path, frames: int) -> None:
    """Writes the buffer's transitions, priorities and cursor to one safetensors file, with
    the frame count of the checkpoint it belongs to."""
    length = len(buffer)
    tensors: dict[str, torch.Tensor] = {}
    if length:
        data = buffer.storage.get(torch.arange(length))
        for key, value in data.flatten_keys("/").items():
            tensors[f"data/{key}"] = value
    writer = buffer.writer
    metadata: dict[str, Any] = {
        "frames": int(frames),
        "length": length,
        "cursor": int(writer._cursor),
        "protected": int(writer.protected),
    }
    sampler = buffer.sampler
    if isinstance(sampler, PrioritizedSampler) and length:
        index = torch.arange(length)
        tensors["sum_tree"] = torch.as_tensor(sampler._sum_tree[index])
        tensors["min_tree"] = torch.as_tensor(sampler._min_tree[index])
        maximum, where = sampler._max_priority
        metadata["max_priority"] = None if maximum is None else [float(maximum), int(where)]
    policies.save_checkpoint(path, tensors, metadata)


def buffer_frames(path: Path) -> int | None:
    """Returns the frame count a saved buffer belongs to (None: a file from before it was kept)."""
    return policies.read_metadata(path).get("frames")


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
    buffer.writer._cursor = metadata["cursor"]
    buffer.writer.protected = metadata["protected"]
    sampler = buffer.sampler
    if isinstance(sampler, PrioritizedSampler) and "sum_tree" in tensors:
        index = torch.arange(length)
        sampler._sum_tree[index] = tensors["sum_tree"]
        sampler._min_tree[index] = tensors["min_tree"]
        if metadata.get("max_priority"):
            maximum, where = metadata["max_priority"]
            sampler._max_priority = (torch.tensor(maximum), torch.tensor(where))

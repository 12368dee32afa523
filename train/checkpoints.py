"""A run's checkpoints: networks, optimizers, exploration, RNG states, buffer; best policy.

Every file is one safetensors file written atomically and read without pickle
(mjland.policies.checkpoints). `--resume RUN_DIR` brings back the networks and their targets,
the optimizers, exploration annealing, RNG states, frame count and (when saved) the replay
buffer.

A kill may land between any two writes, so the buffer and the checkpoint, two files, are
written in an order that leaves a matching pair whatever the moment:

    buffer.next.safetensors (frames F) -> checkpoint.safetensors (F) -> rename the buffer
    to buffer.safetensors -> policy.safetensors

Each buffer file records the frames of its checkpoint. On resume, a buffer.next that matches
the checkpoint (killed before the rename) becomes the buffer; one that does not (killed before
the checkpoint) is dropped, and buffer.safetensors still matches the checkpoint before. So a
resumed run's buffer holds exactly the transitions of the frames its checkpoint counts: none
twice, none lost but the frames collected after the last checkpoint, which it collects again.
"""

from __future__ import annotations

import os
import platform
import random
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torchrl.data import TensorDictReplayBuffer

from mjland import policies, tasks
from mjland.evaluation import versions
from mjland.train import replay
from mjland.train.config import RecipeError, Run, TrainingError, to_mapping

BUFFER = "buffer.safetensors"
NEXT_BUFFER = "buffer.next.safetensors"  # written before its checkpoint, renamed after it


def rng_states() -> dict[str, Any]:
    """Returns the RNG states training draws from: torch, CUDA, Python and numpy's global one
    (TorchRL's PrioritizedSampler draws from it)."""
    states: dict[str, Any] = {
        "torch": torch.get_rng_state(),
        "python": random.getstate(),
        "numpy": np.random.get_state(),  # noqa: NPY002
    }
    if torch.cuda.is_available():
        states["cuda"] = torch.cuda.get_rng_state_all()
    return states


def set_rng_states(states: Mapping[str, Any]) -> None:
    """Restores RNG states saved by rng_states (numpy's when the checkpoint has it)."""
    torch.set_rng_state(states["torch"])
    version, internal, gauss = states["python"]
    random.setstate((version, tuple(internal), gauss))
    if "numpy" in states:
        np.random.set_state(tuple(states["numpy"]))  # noqa: NPY002 (TorchRL uses the global one)
    if "cuda" in states and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(list(states["cuda"]))


def policy_metadata(run: Run, network_spec: Mapping[str, Any], action: Mapping[str, Any]) -> dict:
    """Returns the metadata["policy"] section CheckpointPolicy rebuilds the policy from."""
    section = {
        "observation_keys": [entry[0] for entry in network_spec["inputs"]],
        "network": dict(network_spec),
        "action": dict(action),
    }
    timestep = run.training_timestep()
    if timestep is not None:
        section["control_timestep"] = timestep
    if run.cfg.env.frame_stack > 1:
        section["frame_stack"] = run.cfg.env.frame_stack
    return section


def run_metadata(run: Run, frames: int) -> dict[str, Any]:
    """Returns what every checkpoint of a run records: recipe, task, frames, seed, versions."""
    return {
        "recipe_name": run.name,
        "recipe": to_mapping(run.cfg),
        "task": run.task,
        "frames": int(frames),
        "seed": run.cfg.seed,
        "versions": versions(),
        "fingerprint": tasks.fingerprint(*tasks.split_name(run.task)),
        "wall_s": run.wall_s,
        "machine": machine(),
    }


def machine() -> str:
    """Returns a one-line description of this machine: CPU model, cores and GPU if any."""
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
            "buffer_saved": bool(run.cfg.replay_buffer.checkpoint),
            "extra": dict(extra or {}),
        }
    )
    if run.cfg.replay_buffer.checkpoint:
        replay.save_buffer(buffer, run.dir / NEXT_BUFFER, frames)
    policies.save_checkpoint(run.dir / "checkpoint.safetensors", tensors, metadata)
    if run.cfg.replay_buffer.checkpoint:
        os.replace(run.dir / NEXT_BUFFER, run.dir / BUFFER)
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
        module.load_state_dict(_section(tensors, key))
    states = policies.unpack_state(metadata["optimizers"], tensors)
    for key, optimizer in optimizers.items():
        optimizer.load_state_dict(states[key])
    set_rng_states(policies.unpack_state(metadata["rng"], tensors))
    path = matching_buffer(run.dir, int(metadata["frames"]))
    if metadata.get("buffer_saved") and path is not None:
        replay.load_buffer(buffer, path)
    return metadata.get("extra", {})


def _section(tensors: Mapping[str, torch.Tensor], key: str) -> dict[str, torch.Tensor]:
    """Returns the tensors a checkpoint saved under `key.` (one module's), without the prefix."""
    prefix = f"{key}."
    return {k.removeprefix(prefix): v for k, v in tensors.items() if k.startswith(prefix)}


def _network_state(module: torch.nn.Module) -> dict[str, torch.Tensor]:
    """Returns a loss module's network weights (online and target), without its settings
    (a value estimator's gamma, action bounds), which belong to the new run's recipe."""
    return {k: v for k, v in module.state_dict().items() if "network_params." in k}


def initialise_networks(
    modules: Mapping[str, torch.nn.Module], network: torch.nn.Module, source: Mapping[str, Any]
) -> str:
    """Starts a new run's networks from another checkpoint (`init_from`); returns what it took.

    A training checkpoint gives every network of the loss with its target. A policy file
    (policy.safetensors, a shipped policy) gives the greedy network (DQN's Q-network, DDPG's
    actor), whose targets then start as copies of it; the other networks start fresh.
    Optimisers, exploration, buffer, frames and the run's observation normalisation are the
    new run's own. Raises RecipeError when the networks differ (another algorithm or shape).
    """
    tensors, metadata, where = source["tensors"], source["metadata"], source["path"]
    loss = modules["loss"]
    if "loss" in metadata.get("modules", ()):
        theirs = {k: v for k, v in _section(tensors, "loss").items() if "network_params." in k}
        ours = _network_state(loss)
        if set(theirs) != set(ours):
            differing = sorted(set(ours) ^ set(theirs))[0]
            raise RecipeError(
                f"init_from {where}: its networks are not this recipe's (e.g. {differing}): "
                "a checkpoint of another algorithm or architecture"
            )
        _load(loss, theirs, where, strict=False)  # the networks only, not the loss's settings
        return "every network and its target"
    _load(network, _section(tensors, "policy"), where, strict=True)
    copy_to_targets(loss)
    return "the greedy network (targets copied from it)"


def copy_to_targets(loss: torch.nn.Module) -> None:
    """Copies every online network of a TorchRL loss into its target (`target_<name>_params`)."""
    state = loss.state_dict()
    for key, target in state.items():
        online = key.removeprefix("target_")
        if key.startswith("target_") and "network_params." in key and online in state:
            target.copy_(state[online])


def _load(
    module: torch.nn.Module, state: Mapping[str, torch.Tensor], where: Any, strict: bool
) -> None:
    """Loads weights into a module; RecipeError naming the first name or shape that misfits."""
    try:
        module.load_state_dict(state, strict=strict)
    except RuntimeError as error:  # names or shapes differ
        first = str(error).strip().splitlines()[-1].strip()
        raise RecipeError(
            f"init_from {where}: its networks do not fit this recipe's ({first})"
        ) from None


def matching_buffer(folder: Path, frames: int) -> Path | None:
    """Returns the saved buffer that belongs to the checkpoint of `frames` (see the module
    doc), after settling a write a kill interrupted; None when no buffer was saved.

    TrainingError when the buffer on disk belongs to another checkpoint: the pair cannot
    be trusted (copied over by hand?).
    """
    upcoming, current = folder / NEXT_BUFFER, folder / BUFFER
    if upcoming.is_file():
        if replay.buffer_frames(upcoming) == frames:
            os.replace(upcoming, current)  # killed after the checkpoint, before the rename
        else:
            upcoming.unlink()  # killed before its checkpoint was written
    if not current.is_file():
        return None
    saved = replay.buffer_frames(current)
    if saved is not None and saved != frames:
        raise TrainingError(
            f"{current} holds the buffer of {saved} frames but the checkpoint is at {frames}: "
            "remove it to resume with an empty buffer"
        )
    return current

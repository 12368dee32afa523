"""DAgger from a task's privileged teacher: imitation before reinforcement learning.

DAgger (Ross, Gordon and Bagnell 2011, "A reduction of imitation learning and structured
prediction to no-regret online learning") trains a policy on the states it visits itself, each
labelled with the expert's action there, which cloning the expert's own flights does not: a
cloned policy drifts into states the expert never flew and has no label for. Round 0 flies
the teacher; every later round flies the actor (greedy); every step of every flight is
labelled with the teacher's action, the teacher running alongside so that its own state (its
integrators) follows the flight; after each round the actor is trained by squared error on
every label so far.

The teacher is the task's privileged controller (mjland.tasks.teacher: for ship_landing/vision
the full task's PID on the true relative state), so the actor learns from its images what the
teacher reads from the physics. The flights are dm_control envs of the recipe (task kwargs
and control step), seeded seed + 2**29 + 2**28 + i, apart from the demonstrations' and the
evaluations' seeds; the observations are stacked as the training env's CatFrames stacks them.
"""

from __future__ import annotations

import copy
import sys
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import torch
from tensordict import TensorDict

from mjland import policies, tasks
from mjland.train import envs
from mjland.train.config import Run

_SEED_OFFSET = 2**29 + 2**28  # (-) DAgger's flights: seed + 2**29 + 2**28 + i


class Labels:
    """The labelled states so far: each observation key's rows and the teacher's actions,
    float64 vectors kept as float32 (as the training env casts them), the float images of
    `image_keys` (depth) in `image_dtype`, as the replay buffer keeps them. Rows added since
    the last `sample` wait in lists, then join the table."""

    def __init__(
        self, keys: list[str], image_dtype: torch.dtype, image_keys: Sequence[str] = ()
    ) -> None:
        self.keys, self.image_dtype, self.image_keys = keys, image_dtype, set(image_keys)
        self._new: dict[str, list[torch.Tensor]] = {key: [] for key in [*keys, "label"]}
        self._table: TensorDict | None = None

    def __len__(self) -> int:
        table = 0 if self._table is None else self._table.shape[0]
        return table + len(self._new["label"])

    def add(self, observation: Mapping[str, np.ndarray], action: np.ndarray) -> None:
        """Adds one state (as the network reads it) and the teacher's action there."""
        for key in self.keys:
            value = torch.as_tensor(np.asarray(observation[key]))
            if value.dtype == torch.float64:
                value = value.to(torch.float32)
            if key in self.image_keys:
                value = value.to(self.image_dtype)
            self._new[key].append(value)
        label = torch.as_tensor(np.asarray(action), dtype=torch.float32).reshape(-1)
        self._new["label"].append(label)

    def sample(self, size: int, generator: torch.Generator) -> TensorDict:
        """Returns `size` labelled states drawn uniformly with replacement (the float images of
        `image_keys` as float32)."""
        if self._new["label"]:
            count = len(self._new["label"])
            rows = TensorDict({k: torch.stack(v) for k, v in self._new.items()}, batch_size=[count])
            self._table = rows if self._table is None else torch.cat([self._table, rows])
            self._new = {key: [] for key in self._new}
        index = torch.randint(len(self), (size,), generator=generator)
        batch = self._table[index]
        for key in self.image_keys & set(self.keys):
            batch[key] = batch[key].to(torch.float32)
        return batch


def fly(
    run: Run,
    seed: int,
    student: policies.NetworkPolicy,
    labels: Labels,
    teacher_flies: bool,
) -> dict[str, Any]:
    """Flies one episode of the recipe's env, the teacher or the student acting, and adds
    every step's state with the teacher's action to `labels`; returns the episode's outcome."""
    env = envs.recipe_env(run, seed)
    try:
        teacher = tasks.teacher(*tasks.split_name(run.task))
        time_step = env.reset()
        teacher.reset(env, seed)
        student.reset(env, seed)
        while not time_step.last():
            observation = student.stack(time_step.observation)
            label = np.asarray(teacher(time_step.observation))
            labels.add(observation, label)
            action = label if teacher_flies else student.act(observation)
            time_step = env.step(action)
        return env.task.outcome(env.physics)
    finally:
        env.close()


def train_actor(
    actor: Any,
    optimizer: torch.optim.Optimizer,
    labels: Labels,
    updates: int,
    batch_size: int,
    generator: torch.Generator,
    device: Any,
) -> float:
    """Takes `updates` Adam steps of the actor on the squared error to the teacher's actions
    (summed over the action's elements, averaged over a batch); returns the last 100 steps'
    mean error."""
    errors = []
    for _ in range(updates):
        batch = labels.sample(batch_size, generator).to(device)
        action = actor(batch.select(*labels.keys))["action"]
        error = (action - batch["label"]).pow(2).sum(dim=-1).mean()
        optimizer.zero_grad()
        error.backward()
        optimizer.step()
        errors.append(float(error.detach()))
    return float(np.mean(errors[-100:])) if errors else float("nan")


def dagger(
    run: Run,
    actor: Any,
    network: torch.nn.Module,
    keys: list[str],
    action: Mapping[str, Any],
    optimizer: torch.optim.Optimizer,
    image_dtype: torch.dtype,
) -> dict[str, float]:
    """Runs the recipe's DAgger rounds (demonstrations.dagger_*) on the actor; returns the last
    round's flights' success rate, its training error and the number of labels.

    actor: the TensorDict module giving "action" from the observation `keys` (trained);
    network: its network, whose greedy policy (`action`: the action section) flies the rounds
    after the first.
    """
    cfg, device = run.cfg.demonstrations, run.device
    labels = Labels(keys, image_dtype, envs.float_image_keys(run.task))
    generator = torch.Generator().manual_seed(run.cfg.seed)
    episode, parts = 0, {}
    for round_ in range(cfg.dagger_rounds):
        teacher_flies = round_ == 0
        student = policies.NetworkPolicy(
            copy.deepcopy(network).cpu().eval(),
            keys,
            action,
            "actor",
            frame_stack=run.cfg.env.frame_stack,
        )
        outcomes = []
        for _ in range(cfg.dagger_episodes):
            seed = run.cfg.seed + _SEED_OFFSET + episode
            outcomes.append(fly(run, seed, student, labels, teacher_flies))
            episode += 1
        error = train_actor(
            actor,
            optimizer,
            labels,
            cfg.dagger_updates,
            run.cfg.replay_buffer.batch_size,
            generator,
            device,
        )
        success = float(np.mean([bool(o["success"]) for o in outcomes]))
        flier = "teacher" if teacher_flies else "actor"
        print(
            f"{run.dir}: DAgger round {round_ + 1}/{cfg.dagger_rounds}: the {flier} landed "
            f"{success:.0%} of {len(outcomes)}, {len(labels)} labels, error {error:.4f}",
            file=sys.stderr,
            flush=True,
        )
        parts = {"dagger_success": success, "dagger_error": error, "dagger_labels": len(labels)}
    return parts

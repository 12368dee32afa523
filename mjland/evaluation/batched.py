"""The evaluation protocol on many worlds at once: the same report, episode for episode.

Episode i of an evaluation seeded S is world i of a mujoco.batch seeded S (world i replays the
dm_control env seeded S + i bit for bit, mjland.envs.worlds). Each world gets its own copy of
the policy, called with that world's observation alone, exactly as `mjland.evaluate` calls
it, so the report equals `evaluate`'s except for its wall time. Policies that read nothing but
the specs at reset qualify (networks, random; `batchable`); the baselines read the dm_control
physics (privileged parameters) and stay on `evaluate`.
"""

from __future__ import annotations

import copy
import time
from collections.abc import Mapping
from typing import Any

import numpy as np

from mjland import policies, tasks
from mjland.envs.worlds import WorldBatch
from mjland.evaluation import protocol
from mjland.tasks.single_world import fresh_observation

_WORLDS = 128  # (-) most worlds per batch: more only adds to the longest episode's wait


class _Specs:
    """What a batchable policy's reset reads of its env: the specs and the control step."""

    def __init__(self, batch: WorldBatch) -> None:
        self._batch = batch

    def observation_spec(self) -> Any:
        return self._batch.observation_spec

    def action_spec(self) -> Any:
        return self._batch.action_spec

    def control_timestep(self) -> float:
        return self._batch.control_timestep


def batchable(policy: Any) -> bool:
    """Whether a policy runs on the batched evaluation: it needs only the specs at reset."""
    return isinstance(policy, policies.NetworkPolicy | policies.RandomPolicy)


def evaluate_batched(
    task: str,
    policy: Any,
    episodes: int = 100,
    seed: int = 0,
    task_kwargs: Mapping[str, Any] | None = None,
    environment_kwargs: Mapping[str, Any] | None = None,
    progress: bool = False,
    worlds: int = _WORLDS,
) -> dict[str, Any]:
    """Evaluates a batchable policy (a spec or a policy object) on up to `worlds` worlds at a
    time; returns mjland.evaluate's report for the same arguments (docs/evaluation.md)."""
    domain, name = tasks.split_name(task)
    kwargs = protocol.check_request(episodes, seed, task_kwargs)
    resolved = policies.resolve(policy, task) if isinstance(policy, str) else policy
    if not batchable(resolved):
        raise protocol.EvaluationError(
            f"{protocol.policy_name(resolved, policy)} reads the dm_control env at reset; "
            "evaluate it with mjland.evaluate"
        )
    started = time.perf_counter()
    rows: list[dict[str, Any]] = []
    trajectories: list[list[float]] = []
    bar = protocol.progress_bar(episodes, task, progress)
    try:
        with protocol.one_torch_thread():
            for first in range(0, episodes, worlds):
                count = min(worlds, episodes - first)
                batch = WorldBatch(domain, name, count, seed + first, kwargs, environment_kwargs)
                try:
                    chunk_rows, chunk_traces = _run(batch, resolved, seed + first, first, bar)
                finally:
                    batch.close()
                rows += chunk_rows
                trajectories += chunk_traces
            return protocol.assemble_report(
                task,
                protocol.policy_name(resolved, policy),
                seed,
                kwargs,
                rows,
                batch.task,
                batch.control_timestep,
                trajectories,
                time.perf_counter() - started,
            )
    finally:
        if bar is not None:
            bar.close()


def _run(
    batch: WorldBatch, policy: Any, seed: int, first: int, bar: Any
) -> tuple[list[dict[str, Any]], list[list[float]]]:
    """Runs each world's first episode; returns their rows and the first episodes' traces.

    A finished world keeps stepping (with its last action) until the last one finishes; what
    it does then is not looked at.
    """
    count = batch.num_worlds
    batch.reset(np.arange(count))
    specs = _Specs(batch)
    copies = [copy.copy(policy) for _ in range(count)]
    for i, world_policy in enumerate(copies):
        world_policy.reset(specs, seed + i)
    key, index = batch.task.trajectory_key, batch.task.trajectory_index
    recorded = max(0, min(count, protocol.TRAJECTORY_EPISODES - first))
    traces: list[list[float]] = [[] for _ in range(recorded)]
    returns = np.zeros(count)
    rows: list[dict[str, Any] | None] = [None] * count
    running = np.ones(count, dtype=bool)
    actions: list[np.ndarray] = [np.zeros(0)] * count
    while running.any():
        observation = batch.observation(np.flatnonzero(running))  # finished: not rendered
        for i in np.flatnonzero(running):
            seen = fresh_observation(observation, i)  # as the dm_control env gives it
            if i < recorded:
                traces[i].append(float(np.ravel(seen[key])[index]))
            actions[i] = np.asarray(copies[i](seen))
        reward, terminated, truncated = batch.step(np.stack(actions))
        returns[running] += reward[running]
        for i in np.flatnonzero(running & (terminated | truncated)):
            rows[i] = _row(batch, i, seed + i, float(returns[i]), bool(truncated[i]))
            running[i] = False
            if bar is not None:
                bar.update(1)
    return rows, traces


def _row(batch: WorldBatch, i: int, seed: int, episode_return: float, truncated: bool) -> dict:
    """Returns world i's report row, its outcome read as the dm_control task reads it."""
    outcome = batch.worlds.outcome(i)
    if truncated and outcome["reason"] == "running":
        outcome["reason"] = "timeout"
    return protocol.episode_row(seed, outcome, episode_return, int(batch.steps[i]))


def evaluate_fastest(
    task: str,
    policy: Any,
    episodes: int = 100,
    seed: int = 0,
    task_kwargs: Mapping[str, Any] | None = None,
    environment_kwargs: Mapping[str, Any] | None = None,
    progress: bool = False,
) -> dict[str, Any]:
    """Returns mjland.evaluate's report, run on the batched worlds when the policy allows."""
    resolved = policies.resolve(policy, task) if isinstance(policy, str) else policy
    run = evaluate_batched if batchable(resolved) else protocol.evaluate
    return run(task, resolved, episodes, seed, task_kwargs, environment_kwargs, progress)


__all__ = ["batchable", "evaluate_batched", "evaluate_fastest"]

"""The evaluation protocol: seeded episodes, success with a Wilson interval, metrics.

Episode i of an evaluation with seed S draws everything from `random = S + i`, so any episode
can be rebuilt alone with `mjland.load(..., task_kwargs={"random": S + i})`. Policies act with
one torch thread: how a network's sums are split over threads changes their last bits, so a
report (a card) would otherwise depend on the number of cores of the machine that made it.
"""

from __future__ import annotations

import collections
import contextlib
import importlib.metadata
import math
import sys
import time
from collections.abc import Mapping
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

from mjland import policies, tasks

_Z95 = 1.959963984540054  # (-) two-sided 95 % normal quantile
_VERSIONED = ("mjland", "mujoco", "dm_control", "gymnasium", "torch", "torchrl", "tensordict")
_UNITS = {"_mps": "m/s", "_deg": "deg", "_Ns": "N s", "_s": "s", "_m": "m"}
TRAJECTORY_EPISODES = 10  # (-) episodes whose trajectories a report plots
_SEEDS = 2**32  # numpy's RandomState takes seeds 0 .. 2**32 - 1


class EvaluationError(ValueError):
    """Evaluation arguments that cannot give a report (checked before any episode runs)."""


def check_arguments(episodes: Any, seed: Any) -> None:
    """Raises EvaluationError unless episodes >= 1 and seeds seed .. seed + episodes - 1 are
    all valid numpy seeds (0 .. 2**32 - 1)."""
    for name, value, low in (("episodes", episodes, 1), ("seed", seed, 0)):
        if isinstance(value, bool) or not isinstance(value, int | np.integer):
            raise EvaluationError(f"{name} must be an integer, got {value!r}")
        if value < low:
            raise EvaluationError(f"{name} must be >= {low}, got {value}")
    if seed + episodes > _SEEDS:
        raise EvaluationError(
            f"seeds {seed} .. {seed + episodes - 1} run past numpy's last seed {_SEEDS - 1}: "
            f"use seed <= {_SEEDS - episodes}"
        )


def wilson_interval(successes: int, trials: int, z: float = _Z95) -> tuple[float, float]:
    """Returns the Wilson score interval of a success rate (95 % by default)."""
    if trials == 0:
        return (0.0, 1.0)
    p = successes / trials
    centre = (p + z * z / (2 * trials)) / (1 + z * z / trials)
    half = (
        z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / (1 + z * z / trials)
    )
    return (max(0.0, centre - half), min(1.0, centre + half))


def unit_of(metric: str) -> str:
    """Returns a metric's unit from its name's suffix (time_to_land_s -> s)."""
    for suffix, unit in _UNITS.items():
        if metric.endswith(suffix):
            return unit
    return ""


def summarize(values: list[float | None], unit: str = "") -> dict[str, Any]:
    """Returns mean / median / p95 / min / max over the values that apply (None is left out)."""
    present = np.array([v for v in values if v is not None], dtype=float)
    if present.size == 0:
        empty = dict.fromkeys(("mean", "median", "p95", "min", "max"))
        return {**empty, "count": 0, "unit": unit}
    return {
        "mean": float(present.mean()),
        "median": float(np.median(present)),
        "p95": float(np.percentile(present, 95)),
        "min": float(present.min()),
        "max": float(present.max()),
        "count": int(present.size),
        "unit": unit,
    }


def versions() -> dict[str, str]:
    """Returns the versions of mjland and the libraries results depend on."""
    found = {}
    for package in _VERSIONED:
        try:
            found[package] = importlib.metadata.version(package.replace("_", "-"))
        except importlib.metadata.PackageNotFoundError:
            found[package] = "not installed"
    return found


def run_episode(env: Any, policy: Any, seed: int, record: bool = False) -> dict[str, Any]:
    """Runs one episode from `random = seed`; returns its outcome, return and trajectory."""
    env.task._random = np.random.RandomState(seed)  # dm_control's seeding point
    time_step = env.reset()
    policy.reset(env, seed)
    episode_return, steps = 0.0, 0
    trace_key, trace_index = env.task.trajectory_key, env.task.trajectory_index
    trajectory: list[float] = []
    while not time_step.last():
        if record:
            trajectory.append(float(np.ravel(time_step.observation[trace_key])[trace_index]))
        time_step = env.step(policy(time_step.observation))
        episode_return += float(time_step.reward)
        steps += 1
    outcome = env.task.outcome(env.physics)
    return {
        "outcome": outcome,
        "return": episode_return,
        "steps": steps,
        "trajectory": trajectory,
    }


def evaluate(
    task: str,
    policy: Any,
    episodes: int = 100,
    seed: int = 0,
    task_kwargs: Mapping[str, Any] | None = None,
    environment_kwargs: Mapping[str, Any] | None = None,
    progress: bool = False,
) -> dict[str, Any]:
    """Evaluates a policy (a spec for mjland.policies.resolve, or a policy object) on a task.

    Returns the report (docs/evaluation.md): success rate with its 95 % Wilson interval,
    outcome counts, the task's metrics (mean / median / p95), every episode, the versions and
    the task's fingerprint. Episode i uses `random = seed + i`.
    """
    domain, name = tasks.split_name(task)
    kwargs = check_request(episodes, seed, task_kwargs)
    resolved = policies.resolve(policy, task) if isinstance(policy, str) else policy
    env = tasks.load(domain, name, kwargs, environment_kwargs)
    started = time.perf_counter()
    try:
        with one_torch_thread():
            per_episode, trajectories = _episodes(env, resolved, episodes, seed, task, progress)
        return assemble_report(
            task,
            policy_name(resolved, policy),
            seed,
            kwargs,
            per_episode,
            env.task,
            env.control_timestep(),
            trajectories,
            time.perf_counter() - started,
        )
    finally:
        env.close()


def check_request(episodes: Any, seed: Any, task_kwargs: Mapping[str, Any] | None) -> dict:
    """Returns the task kwargs of an evaluation after checking its arguments (EvaluationError)."""
    check_arguments(episodes, seed)
    kwargs = dict(task_kwargs or {})
    if "random" in kwargs:
        raise EvaluationError("pass the evaluation seed as seed=, not task_kwargs['random']")
    return kwargs


def policy_name(resolved: Any, spec: Any) -> str:
    """Returns the name a report gives a policy: its own, the spec it came from, or custom."""
    return getattr(resolved, "name", spec if isinstance(spec, str) else "custom")


def assemble_report(
    task: str,
    policy: str,
    seed: int,
    task_kwargs: Mapping[str, Any],
    per_episode: list[dict[str, Any]],
    task_object: Any,
    control_timestep: float,
    trajectories: list[list[float]],
    wall_s: float,
) -> dict[str, Any]:
    """Returns the report of episodes already run (rows as `_episodes` makes them)."""
    domain, name = tasks.split_name(task)
    episodes = len(per_episode)
    successes = sum(row["success"] for row in per_episode)
    metrics = {
        metric: summarize([row.get(metric) for row in per_episode], unit_of(metric))
        for metric in (*task_object.metric_names, "return")
    }
    return {
        "task": task,
        "policy": policy,
        "episodes": episodes,
        "seed": seed,
        "task_kwargs": dict(task_kwargs),
        "success_rate": successes / episodes,
        "success_ci95": list(wilson_interval(successes, episodes)),
        "outcomes": dict(collections.Counter(row["reason"] for row in per_episode)),
        "metrics": metrics,
        "per_episode": per_episode,
        "trajectories": {
            "key": task_object.trajectory_key,
            "index": task_object.trajectory_index,
            "dt": control_timestep,
            "episodes": trajectories,
        },
        "versions": versions(),
        "fingerprint": tasks.fingerprint(domain, name),
        "wall_s": wall_s,
    }


def headline(report: Mapping[str, Any]) -> dict[str, float]:
    """Returns a report's headline numbers: success_rate, the return's mean, min and max
    (return, return_min, return_max) and steps, the mean episode length in control steps;
    those a report lacks are left out."""
    values = {"success_rate": report["success_rate"]}
    returns = report["metrics"].get("return", {})
    for name, statistic in (("return", "mean"), ("return_min", "min"), ("return_max", "max")):
        if returns.get(statistic) is not None:
            values[name] = returns[statistic]
    steps = [row["steps"] for row in report.get("per_episode", ())]
    if steps:
        values["steps"] = sum(steps) / len(steps)
    return values


def episode_row(seed: int, outcome: Mapping[str, Any], episode_return: float, steps: int) -> dict:
    """Returns one episode's row of a report: seed, success, reason, metrics, return, steps."""
    row = {"seed": int(seed), "success": bool(outcome["success"])}  # int: numpy's are not JSON
    row.update({k: v for k, v in outcome.items() if k != "success"})
    row["return"] = episode_return
    row["steps"] = int(steps)
    return row


def _episodes(
    env: Any, policy: Any, episodes: int, seed: int, task: str, progress: bool
) -> tuple[list[dict[str, Any]], list[list[float]]]:
    """Returns each episode's row and the trajectories of the first ones."""
    per_episode, trajectories = [], []
    bar = progress_bar(episodes, task, progress)
    try:
        for i in range(episodes):
            episode = run_episode(env, policy, seed + i, record=i < TRAJECTORY_EPISODES)
            row = episode_row(seed + i, episode["outcome"], episode["return"], episode["steps"])
            per_episode.append(row)
            if episode["trajectory"]:
                trajectories.append(episode["trajectory"])
            if bar is not None:
                bar.update(1)
                bar.set_postfix(success=f"{np.mean([r['success'] for r in per_episode]):.0%}")
    finally:
        if bar is not None:
            bar.close()
    return per_episode, trajectories


@contextlib.contextmanager
def one_torch_thread() -> Any:
    """Runs the block with one torch intra-op thread, then restores the previous count."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(threads)


def progress_bar(total: int, task: str, enabled: bool) -> Any:
    if not enabled:
        return None
    return tqdm(total=total, desc=task, unit="ep", file=sys.stderr, leave=False)

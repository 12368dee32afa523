"""The evaluation protocol: seeded episodes, success with a Wilson interval, metrics, reports.

Episode i of an evaluation with seed S draws everything from `random = S + i`, so any episode
can be rebuilt alone with `mjland.load(..., task_kwargs={"random": S + i})`.
"""

from __future__ import annotations

import collections
import importlib.metadata
import json
import math
import os
import sys
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

_Z95 = 1.959963984540054  # (-) two-sided 95 % normal quantile
_VERSIONED = ("mjland", "mujoco", "dm_control", "gymnasium", "torch", "torchrl", "tensordict")
_UNITS = {"_mps": "m/s", "_deg": "deg", "_Ns": "N s", "_s": "s", "_m": "m"}
_TRAJECTORY_EPISODES = 10  # (-) episodes whose trajectories a report plots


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
    """Returns mean / median / p95 over the values that apply (None is left out)."""
    present = np.array([v for v in values if v is not None], dtype=float)
    if present.size == 0:
        return {"mean": None, "median": None, "p95": None, "count": 0, "unit": unit}
    return {
        "mean": float(present.mean()),
        "median": float(np.median(present)),
        "p95": float(np.percentile(present, 95)),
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
    env.task._random = np.random.RandomState(seed)  # noqa: SLF001 - dm_control's seeding point
    time_step = env.reset()
    policy.reset(env, seed)
    episode_return, steps = 0.0, 0
    trace_key = getattr(env.task, "trajectory_key", None)
    trace_index = getattr(env.task, "trajectory_index", 0)
    trajectory: list[float] = []
    while not time_step.last():
        if record and trace_key is not None:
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

    Returns the report of DESIGN.md section 6: success rate with its 95 % Wilson interval,
    outcome counts, the task's metrics (mean / median / p95), every episode, the versions and
    the task hash. Episode i uses `random = seed + i`.
    """
    from mjland import policies, tasks

    domain, name = tasks.split_name(task)
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    kwargs = dict(task_kwargs or {})
    if "random" in kwargs:
        raise ValueError("pass the evaluation seed as seed=, not task_kwargs['random']")
    resolved = policies.resolve(policy, task) if isinstance(policy, str) else policy
    env = tasks.load(domain, name, kwargs, environment_kwargs)
    metric_names = env.task.metric_names
    control_timestep = env.control_timestep()
    started = time.perf_counter()
    per_episode, trajectories = [], []
    bar = _progress_bar(episodes, task, progress)
    try:
        for i in range(episodes):
            episode = run_episode(env, resolved, seed + i, record=i < _TRAJECTORY_EPISODES)
            outcome = episode["outcome"]
            row = {"seed": seed + i, "success": bool(outcome["success"])}
            row.update({k: v for k, v in outcome.items() if k != "success"})
            row["return"] = episode["return"]
            row["steps"] = episode["steps"]
            per_episode.append(row)
            if episode["trajectory"]:
                trajectories.append(episode["trajectory"])
            if bar is not None:
                bar.update(1)
                bar.set_postfix(success=f"{np.mean([r['success'] for r in per_episode]):.0%}")
    finally:
        if bar is not None:
            bar.close()
        env.physics.free()
    successes = sum(row["success"] for row in per_episode)
    metrics = {
        name: summarize([row.get(name) for row in per_episode], unit_of(name))
        for name in (*metric_names, "return")
    }
    return {
        "task": task,
        "policy": getattr(resolved, "name", policy if isinstance(policy, str) else "custom"),
        "episodes": episodes,
        "seed": seed,
        "task_kwargs": kwargs,
        "success_rate": successes / episodes,
        "success_ci95": list(wilson_interval(successes, episodes)),
        "outcomes": dict(collections.Counter(row["reason"] for row in per_episode)),
        "metrics": metrics,
        "per_episode": per_episode,
        "trajectories": {
            "key": getattr(env.task, "trajectory_key", None),
            "dt": control_timestep,
            "episodes": trajectories,
        },
        "versions": versions(),
        "task_hash": tasks.task_hash(domain, name),
        "wall_s": time.perf_counter() - started,
    }


def _progress_bar(total: int, task: str, enabled: bool) -> Any:
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=task, unit="ep", file=sys.stderr, leave=False)


def _format(value: Any) -> str:
    if value is None:
        return "-"
    return f"{value:.3g}" if isinstance(value, float) else str(value)


def format_table(report: Mapping[str, Any]) -> str:
    """Returns a readable Markdown summary of a report."""
    low, high = report["success_ci95"]
    outcomes = ", ".join(f"{k} {v}" for k, v in sorted(report["outcomes"].items()))
    lines = [
        f"{report['task']}  policy={report['policy']}  episodes={report['episodes']}  "
        f"seed={report['seed']}  task_kwargs={json.dumps(report['task_kwargs'])}",
        "",
        f"success rate {report['success_rate']:.1%}  (95 % CI {low:.1%} - {high:.1%})",
        f"outcomes     {outcomes}",
        "",
        "| metric | mean | median | p95 | n | unit |",
        "|---|---|---|---|---|---|",
    ]
    for name, stats in report["metrics"].items():
        cells = [_format(stats[k]) for k in ("mean", "median", "p95", "count")]
        lines.append(f"| {name} | {' | '.join(cells)} | {stats['unit']} |")
    lines += ["", f"task hash {report['task_hash']}  wall {report['wall_s']:.1f} s"]
    return "\n".join(lines)


def write_report(report: Mapping[str, Any], path: str | os.PathLike) -> list[Path]:
    """Writes report.json, report.md and report.png (metric histograms, trajectories) beside it.

    Returns the paths written.
    """
    from mjland.policies import atomic_write_text

    path = Path(path)
    if path.suffix != ".json":
        path = path / "report.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, json.dumps(report, indent=2) + "\n")
    markdown = path.with_suffix(".md")
    atomic_write_text(markdown, format_table(report) + "\n")
    plot = path.with_suffix(".png")
    plot_report(report, plot)
    return [path, markdown, plot]


def plot_report(report: Mapping[str, Any], path: Path) -> None:
    """Draws the trajectories of the first episodes and a histogram per metric into one PNG."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    names = [n for n, s in report["metrics"].items() if s["count"] > 0]
    panels = len(names) + 1
    columns = min(panels, 3)
    rows = math.ceil(panels / columns)
    figure, axes = plt.subplots(rows, columns, figsize=(4.2 * columns, 3.2 * rows), squeeze=False)
    axes = axes.ravel()
    traces = report["trajectories"]
    for trace in traces["episodes"]:
        axes[0].plot(np.arange(len(trace)) * traces["dt"], trace, linewidth=1)
    axes[0].set(title=f"{traces['key'] or 'trajectory'} (first episodes)", xlabel="time (s)")
    for axis, name in zip(axes[1:], names, strict=False):
        values = [row[name] for row in report["per_episode"] if row.get(name) is not None]
        axis.hist(values, bins=20, color="#3b6ea8")
        unit = report["metrics"][name]["unit"]
        axis.set(title=name, xlabel=unit or "value", ylabel="episodes")
    for axis in axes[panels:]:
        axis.axis("off")
    low, high = report["success_ci95"]
    figure.suptitle(
        f"{report['task']} / {report['policy']}: success {report['success_rate']:.0%} "
        f"[{low:.0%}, {high:.0%}] over {report['episodes']} episodes"
    )
    figure.tight_layout()
    figure.savefig(path, dpi=90)
    plt.close(figure)

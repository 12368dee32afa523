"""Evaluation reports: a Markdown table, the JSON, and a PNG of trajectories and metrics."""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from mjland.sim.files import atomic_path, write_text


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
    lines += ["", f"fingerprint {report['fingerprint']}  wall {report['wall_s']:.1f} s"]
    return "\n".join(lines)


def write_report(report: Mapping[str, Any], path: str | os.PathLike) -> list[Path]:
    """Writes report.json, report.md and report.png (metric histograms, trajectories) beside it.

    Returns the paths written.
    """
    path = Path(path)
    if path.suffix != ".json":
        path = path / "report.json"
    write_text(path, json.dumps(report, indent=2) + "\n")
    markdown = path.with_suffix(".md")
    write_text(markdown, format_table(report) + "\n")
    plot = path.with_suffix(".png")
    plot_report(report, plot)
    return [path, markdown, plot]


def plot_report(report: Mapping[str, Any], path: Path) -> None:
    """Draws the trajectories of the first episodes and a histogram per metric into one PNG."""
    names = [n for n, s in report["metrics"].items() if s["count"] > 0]
    panels = len(names) + 1
    columns = min(panels, 3)
    rows = math.ceil(panels / columns)
    figure = Figure(figsize=(4.2 * columns, 3.2 * rows))
    axes = figure.subplots(rows, columns, squeeze=False)
    axes = axes.ravel()
    traces = report["trajectories"]
    for trace in traces["episodes"]:
        axes[0].plot(np.arange(len(trace)) * traces["dt"], trace, linewidth=1)
    name = f"{traces['key']}[{traces.get('index', 0)}]"
    axes[0].set(title=f"{name} (first episodes)", xlabel="time (s)")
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
    save_figure(figure, path)


def save_figure(figure: Figure, path: str | os.PathLike) -> None:
    """Writes a matplotlib figure to a PNG atomically (see mjland.sim.files)."""
    figure.tight_layout()
    with atomic_path(path) as temporary:
        figure.savefig(temporary, dpi=90)

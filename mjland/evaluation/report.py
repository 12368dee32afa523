"""Evaluation reports: a Markdown table, the JSON, and a PNG of trajectories and metrics."""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from mjland.evaluation import plots
from mjland.sim.files import write_text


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
    plots.report_figure(report, path)

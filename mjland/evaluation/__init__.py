"""Judging policies: the evaluation protocol, its batched runner, reports, plots and the suite."""

from mjland.evaluation.batched import batchable, evaluate_batched, evaluate_fastest
from mjland.evaluation.plots import save_figure
from mjland.evaluation.protocol import (
    EvaluationError,
    check_arguments,
    evaluate,
    run_episode,
    summarize,
    unit_of,
    versions,
    wilson_interval,
)
from mjland.evaluation.report import format_table, plot_report, write_report

__all__ = [
    "EvaluationError",
    "batchable",
    "check_arguments",
    "evaluate",
    "evaluate_batched",
    "evaluate_fastest",
    "format_table",
    "plot_report",
    "run_episode",
    "save_figure",
    "summarize",
    "unit_of",
    "versions",
    "wilson_interval",
    "write_report",
]

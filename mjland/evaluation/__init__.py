"""Judging policies: the evaluation protocol and its reports."""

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
from mjland.evaluation.report import format_table, plot_report, save_figure, write_report

__all__ = [
    "EvaluationError",
    "check_arguments",
    "evaluate",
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

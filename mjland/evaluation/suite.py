"""The task suite: every task x policy x named condition, on fixed evaluation seeds.

    cells = plan(["rocket"], ["baseline", "pretrained"])
    suite = run_suite(cells, episodes=100, seed=7)
    write_suite(suite, "suite/")          # suite.json, suite.md, suite_heatmap.png, ...

A cell is one evaluation (mjland.evaluate's protocol: episode i uses random = seed + i) of one
policy on one task under one condition. The conditions are task kwargs by name, declared by
each domain (`Domain.conditions`, `mjland.tasks.conditions`); "default" is the task as
declared. The policies are the random one, the task's baseline and its shipped policy. Networks
and the random policy run on the batched worlds (mjland.evaluation.batched: the same episodes,
bit for bit), the baselines on the dm_control env. The default seed is the cards' (7), so a
default cell of a shipped policy repeats its card's evaluation.

`compare(old, new)` lines two suites up cell by cell and flags the cells whose 95 % intervals
no longer overlap: the regression check to run before publishing results.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import datetime
import json
import multiprocessing
import os
import platform
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from mjland import policies, tasks
from mjland.evaluation import plots, protocol
from mjland.evaluation.batched import batchable, evaluate_fastest
from mjland.sim.files import write_text

SCHEMA = "mjland.suite"
SCHEMA_VERSION = 1
POLICY_KINDS = ("random", "baseline", "pretrained", "pretrained:robust")
CARD_SEED = 7  # (-) the seed the shipped policies' cards are evaluated on

_STATS = {"type": ["number", "null"]}
_INTERVAL = {"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2}
CELL_SCHEMA: dict[str, Any] = {
    "type": "object",
    "required": [
        "task",
        "policy",
        "algorithm",
        "condition",
        "task_kwargs",
        "episodes",
        "seed",
        "success_rate",
        "success_ci95",
        "outcomes",
        "metrics",
        "return",
        "runner",
        "wall_s",
        "episodes_per_s",
        "fingerprint",
        "versions",
    ],
    "properties": {
        "task": {"type": "string"},
        "policy": {"enum": ["random", "pid", "scripted", "pretrained", "pretrained:robust"]},
        "algorithm": {"type": "string"},
        "condition": {"type": "string"},
        "task_kwargs": {"type": "object"},
        "episodes": {"type": "integer", "minimum": 1},
        "seed": {"type": "integer", "minimum": 0},
        "success_rate": {"type": "number", "minimum": 0, "maximum": 1},
        "success_ci95": _INTERVAL,
        "outcomes": {"type": "object", "additionalProperties": {"type": "integer"}},
        "metrics": {
            "type": "object",
            "additionalProperties": {
                "type": "object",
                "required": ["mean", "median", "p95", "min", "max", "count", "unit"],
                "properties": {
                    **{k: _STATS for k in ("mean", "median", "p95", "min", "max")},
                    "count": {"type": "integer"},
                    "unit": {"type": "string"},
                },
            },
        },
        "return": {
            "type": "object",
            "required": ["mean", "sd", "min", "max"],
            "properties": {k: {"type": "number"} for k in ("mean", "sd", "min", "max")},
        },
        "runner": {"enum": ["batched", "single"]},
        "wall_s": {"type": "number"},
        "episodes_per_s": {"type": "number"},
        "fingerprint": {"type": "string"},
        "versions": {"type": "object", "additionalProperties": {"type": "string"}},
    },
}
SUITE_SCHEMA: dict[str, Any] = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "mjland suite results",
    "type": "object",
    "required": ["schema", "schema_version", "created", "episodes", "seed", "machine", "cells"],
    "properties": {
        "schema": {"const": SCHEMA},
        "schema_version": {"const": SCHEMA_VERSION},
        "created": {"type": "string"},
        "episodes": {"type": "integer", "minimum": 1},
        "seed": {"type": "integer", "minimum": 0},
        "machine": {"type": "string"},
        "wall_s": {"type": "number"},
        "cells": {"type": "array", "items": CELL_SCHEMA},
    },
}


@dataclasses.dataclass(frozen=True)
class Cell:
    """One evaluation of the suite: a policy on a task under a named condition."""

    task: str
    policy: str  # "random", the baseline's name ("pid" / "scripted") or "pretrained"
    condition: str
    task_kwargs: Mapping[str, Any]

    @property
    def key(self) -> tuple[str, str, str]:
        return (self.task, self.policy, self.condition)


def _selected_tasks(names: Sequence[str] | None) -> list[str]:
    """Returns DOMAIN/TASK names from tasks and whole domains (all of them when None)."""
    if not names:
        return [f"{domain}/{task}" for domain, task in tasks.ALL_TASKS]
    selected = []
    for name in names:
        if name in tasks.DOMAINS:
            selected += [f"{name}/{task}" for task in tasks.DOMAINS[name].variants]
        else:
            tasks.split_name(name)  # TaskError naming the known ones
            selected.append(name)
    return list(dict.fromkeys(selected))


def _policy_names(task: str, kinds: Sequence[str]) -> list[str]:
    """Returns the policies of a task among the kinds asked for (pretrained only if shipped)."""
    names = []
    for kind in kinds:
        if kind == "baseline":
            names.append(tasks.variant(*tasks.split_name(task)).baseline.name)
        elif not kind.startswith("pretrained") or _shipped(task, kind):
            names.append(kind)
    return names


def _shipped(task: str, kind: str) -> bool:
    """Returns whether a policy of a kind ("pretrained", "pretrained:robust") is shipped."""
    return policies.shipped_path(kind, task).is_file()


def plan(
    task_names: Sequence[str] | None = None,
    policy_kinds: Sequence[str] | None = None,
    condition_names: Sequence[str] | None = None,
) -> list[Cell]:
    """Returns the suite's cells: each selected task (or domain) x policy kind x condition.

    None selects everything. Raises TaskError / EvaluationError for a name that selects
    nothing, naming what exists.
    """
    selected = _selected_tasks(task_names)
    kinds = list(dict.fromkeys(policy_kinds or POLICY_KINDS))
    unknown = [k for k in kinds if k not in POLICY_KINDS]
    if unknown:
        raise protocol.EvaluationError(
            f"unknown suite policy {unknown[0]!r}; known: {', '.join(POLICY_KINDS)}"
        )
    declared = {name: tasks.conditions(*tasks.split_name(name)) for name in selected}
    if condition_names:
        known = list(dict.fromkeys(c for conditions in declared.values() for c in conditions))
        missing = [c for c in condition_names if c not in known]
        if missing:
            raise protocol.EvaluationError(
                f"no selected task has the condition {missing[0]!r}; known: {', '.join(known)}"
            )
    cells = []
    for name in selected:
        for condition, kwargs in declared[name].items():
            if condition_names and condition not in condition_names:
                continue
            for policy in _policy_names(name, kinds):
                cells.append(Cell(name, policy, condition, kwargs))
    if not cells:
        raise protocol.EvaluationError(
            "the selection has no cells (is a policy shipped for these tasks?)"
        )
    return cells


def _algorithm(task: str, policy: str) -> str:
    """Returns what a cell's policy is: the shipped card's algorithm, or the policy's name."""
    if not policy.startswith("pretrained"):
        return {"pid": "PID", "scripted": "scripted", "random": "uniform random"}[policy]
    card = policies.shipped_path(policy, task).with_suffix(".json")
    try:
        return str(json.loads(card.read_text()).get("algorithm", "network"))
    except (OSError, ValueError):
        return "network"


def cell_record(cell: Cell, report: Mapping[str, Any], runner: str) -> dict[str, Any]:
    """Returns a cell's suite.json record from its evaluation report."""
    rows = report["per_episode"]
    returns = np.array([row["return"] for row in rows], dtype=float)
    metrics = {name: stats for name, stats in report["metrics"].items() if name != "return"}
    wall = float(report["wall_s"])
    return {
        "task": cell.task,
        "policy": cell.policy,
        "algorithm": _algorithm(cell.task, cell.policy),
        "condition": cell.condition,
        "task_kwargs": dict(cell.task_kwargs),
        "episodes": report["episodes"],
        "seed": report["seed"],
        "success_rate": report["success_rate"],
        "success_ci95": report["success_ci95"],
        "outcomes": dict(sorted(report["outcomes"].items())),
        "metrics": metrics,
        "return": {
            "mean": float(returns.mean()),
            "sd": float(returns.std()),
            "min": float(returns.min()),
            "max": float(returns.max()),
        },
        "runner": runner,
        "wall_s": wall,
        "episodes_per_s": report["episodes"] / wall if wall > 0 else float(report["episodes"]),
        "fingerprint": report["fingerprint"],
        "versions": report["versions"],
    }


def run_cell(cell: Cell, episodes: int, seed: int, progress: bool = False) -> dict[str, Any]:
    """Evaluates one cell; returns its record."""
    policy = policies.resolve(cell.policy, cell.task)
    report = evaluate_fastest(cell.task, policy, episodes, seed, cell.task_kwargs, None, progress)
    return cell_record(cell, report, "batched" if batchable(policy) else "single")


def run_suite(
    cells: Sequence[Cell],
    episodes: int = 100,
    seed: int = CARD_SEED,
    progress: bool = False,
    on_cell: Callable[[dict[str, Any]], None] | None = None,
    workers: int = 1,
) -> dict[str, Any]:
    """Evaluates every cell; returns the suite (SUITE_SCHEMA). `on_cell` sees each record as
    it comes. `workers` > 1 evaluates cells in that many processes at once (each cell's
    episodes are the same whichever process runs it); the records keep the cells' order."""
    protocol.check_arguments(episodes, seed)
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise protocol.EvaluationError(f"workers must be an integer >= 1, got {workers!r}")
    started = time.perf_counter()
    records: list[dict[str, Any]] = []
    if workers == 1:
        for cell in cells:
            records.append(run_cell(cell, episodes, seed, progress))
            if on_cell is not None:
                on_cell(records[-1])
    else:
        context = multiprocessing.get_context("spawn")  # no GL context or torch state forked
        with concurrent.futures.ProcessPoolExecutor(workers, mp_context=context) as pool:
            futures = [pool.submit(run_cell, cell, episodes, seed) for cell in cells]
            for future in concurrent.futures.as_completed(futures):
                if on_cell is not None:
                    on_cell(future.result())
            records = [future.result() for future in futures]
    return {
        "schema": SCHEMA,
        "schema_version": SCHEMA_VERSION,
        "created": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "episodes": episodes,
        "seed": seed,
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"{platform.system()}",
        "versions": protocol.versions(),
        "wall_s": time.perf_counter() - started,
        "workers": workers,
        "cells": records,
    }


def cell_key(record: Mapping[str, Any]) -> tuple[str, str, str]:
    """Returns what names a cell record (or a comparison entry): (task, policy, condition)."""
    return (record["task"], record["policy"], record["condition"])


def check_update(old: Mapping[str, Any], episodes: int, seed: int) -> None:
    """Raises EvaluationError unless cells of `episodes` and `seed` can update suite `old`."""
    for field, value in (("episodes", episodes), ("seed", seed)):
        if old[field] != value:
            raise protocol.EvaluationError(
                f"cannot update a suite of {field} {old[field]} with cells of {field} "
                f"{value}: give --{field} {old[field]}"
            )


def merge(old: Mapping[str, Any], new: Mapping[str, Any]) -> dict[str, Any]:
    """Returns suite `old` with each cell `new` evaluated in place of its namesake (same task,
    policy and condition) and new cells added: rerunning only what changed (a new shipped
    policy) keeps one suite. A new cell goes after the last of its task and condition (as a
    whole run places it: `plan` lists the policies within each), else after the last of its
    task, else at the end, so a merged policy's rows sit with its task's. Both must share
    episodes and seed (check_update); `new` gives created, machine and versions, and wall_s
    is the two runs' together."""
    check_update(old, new["episodes"], new["seed"])
    fresh = {cell_key(cell): cell for cell in new["cells"]}
    cells = [fresh.pop(cell_key(cell), cell) for cell in old["cells"]]
    for cell in (cell for cell in new["cells"] if cell_key(cell) in fresh):
        cells.insert(_merge_place(cells, cell), cell)
    merged = {**old, **{k: new[k] for k in ("created", "machine", "versions") if k in new}}
    merged["cells"] = cells
    merged["wall_s"] = float(old.get("wall_s", 0.0)) + float(new.get("wall_s", 0.0))
    return merged


def _merge_place(cells: Sequence[Mapping[str, Any]], cell: Mapping[str, Any]) -> int:
    """Returns where merge inserts a new cell: after the last cell of its task and condition,
    else of its task, else at the end."""
    for same in (("task", "condition"), ("task",)):
        places = [i for i, c in enumerate(cells) if all(c[k] == cell[k] for k in same)]
        if places:
            return places[-1] + 1
    return len(cells)


def load_suite(path: str | os.PathLike) -> dict[str, Any]:
    """Reads a suite.json; raises EvaluationError unless it is one this version reads."""
    try:
        suite = json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise protocol.EvaluationError(f"no suite results at {path}") from None
    except (OSError, UnicodeDecodeError, ValueError) as error:
        raise protocol.EvaluationError(f"{path} is not a suite.json ({error})") from None
    if not isinstance(suite, dict) or suite.get("schema") != SCHEMA:
        raise protocol.EvaluationError(f"{path} is not a suite.json (no schema {SCHEMA!r})")
    if suite.get("schema_version") != SCHEMA_VERSION:
        raise protocol.EvaluationError(
            f"{path} has suite schema version {suite.get('schema_version')!r}; this mjland "
            f"reads version {SCHEMA_VERSION}"
        )
    cells = suite.get("cells")
    needed = ("task", "policy", "condition", "success_rate", "success_ci95", "episodes")
    if not isinstance(cells, list) or not all(
        isinstance(c, dict) and all(k in c for k in needed) for c in cells
    ):
        raise protocol.EvaluationError(f"{path}: its cells lack {', '.join(needed)}")
    return suite


def format_percent(rate: float, interval: Sequence[float]) -> str:
    """Returns "97 % [91, 99]": a success rate and its interval in percent."""
    low, high = interval
    return f"{rate:.0%} [{low * 100:.0f}, {high * 100:.0f}]".replace("%", " %")


def _by_task(records: Iterable[Mapping[str, Any]]) -> dict[str, list[Mapping[str, Any]]]:
    grouped: dict[str, list[Mapping[str, Any]]] = {}
    for record in records:
        grouped.setdefault(record["task"], []).append(record)
    return grouped


def format_suite(suite: Mapping[str, Any]) -> str:
    """Returns the suite as Markdown: per task, one row per condition, one column per policy."""
    lines = [
        f"# mjland suite: {suite['episodes']} episodes per cell, seeds {suite['seed']} .. "
        f"{suite['seed'] + suite['episodes'] - 1}",
        "",
        "Success rate with its 95 % Wilson interval. Conditions are task kwargs "
        "(`mjland.tasks.conditions`); `default` is the task as declared.",
        "",
    ]
    for task, records in _by_task(suite["cells"]).items():
        policy_names = list(dict.fromkeys(r["policy"] for r in records))
        algorithms = {r["policy"]: r["algorithm"] for r in records}
        header = [
            f"{p} ({algorithms[p]})" if p.startswith("pretrained") else p for p in policy_names
        ]
        lines += [f"## {task}", "", "| condition | " + " | ".join(header) + " |"]
        lines.append("|---" * (len(policy_names) + 1) + "|")
        cells = {(r["condition"], r["policy"]): r for r in records}
        for condition in dict.fromkeys(r["condition"] for r in records):
            row = [condition]
            for policy in policy_names:
                record = cells.get((condition, policy))
                row.append(
                    format_percent(record["success_rate"], record["success_ci95"])
                    if record
                    else "-"
                )
            lines.append("| " + " | ".join(row) + " |")
        lines.append("")
    total = sum(r["episodes"] for r in suite["cells"])
    lines.append(
        f"{len(suite['cells'])} cells, {total} episodes in {suite.get('wall_s', 0.0):.0f} s "
        f"on {suite['machine']}; created {suite['created']}."
    )
    return "\n".join(lines)


def _domain(task: str) -> str:
    return task.partition("/")[0]


def plot_suite(suite: Mapping[str, Any], folder: Path) -> list[Path]:
    """Draws suite_heatmap.png (task and policy x condition, per domain) and one bar chart of
    success with intervals per domain (suite_<domain>.png); returns their paths."""
    by_domain: dict[str, list[Mapping[str, Any]]] = {}
    for record in suite["cells"]:
        by_domain.setdefault(_domain(record["task"]), []).append(record)
    panels = {}
    written = []
    for domain, records in by_domain.items():
        label = {id(r): f"{r['task'].partition('/')[2]} · {r['policy']}" for r in records}
        rows = list(dict.fromkeys(label.values()))
        columns = list(dict.fromkeys(r["condition"] for r in records))
        rates = np.full((len(rows), len(columns)), np.nan)
        for record in records:
            row = rows.index(label[id(record)])
            rates[row, columns.index(record["condition"])] = record["success_rate"]
        panels[domain] = (rows, columns, rates)
        groups = {
            task: {
                policy: [
                    (r["condition"], r["success_rate"], *r["success_ci95"])
                    for r in task_records
                    if r["policy"] == policy
                ]
                for policy in dict.fromkeys(r["policy"] for r in task_records)
            }
            for task, task_records in _by_task(records).items()
        }
        path = folder / f"suite_{domain}.png"
        plots.success_bars(groups, path, f"{domain}: success per condition")
        written.append(path)
    heatmap = folder / "suite_heatmap.png"
    plots.success_heatmap(
        panels, heatmap, f"mjland suite: success rate, {suite['episodes']} episodes per cell"
    )
    return [heatmap, *written]


def write_suite(suite: Mapping[str, Any], folder: str | os.PathLike) -> list[Path]:
    """Writes suite.json, suite.md and the figures into a folder; returns the paths written."""
    folder = Path(folder)
    results = folder / "suite.json"
    write_text(results, json.dumps(suite, indent=2) + "\n")
    markdown = folder / "suite.md"
    write_text(markdown, format_suite(suite) + "\n")
    return [results, markdown, *plot_suite(suite, folder)]


def _overlap(a: Sequence[float], b: Sequence[float]) -> bool:
    return a[0] <= b[1] and b[0] <= a[1]


def compare(old: Mapping[str, Any], new: Mapping[str, Any]) -> dict[str, Any]:
    """Lines two suites up by (task, policy, condition).

    Returns {"changed": [...], "flagged": [...], "only_old": [...], "only_new": [...]}: every
    common cell whose success rate moved, those whose 95 % intervals no longer overlap
    (flagged, with "worse" true when the rate fell), and cells in one suite only. A cell whose
    task fingerprint changed is noted: its task is no longer the same.
    """

    def keyed(suite: Mapping[str, Any]) -> dict[tuple[str, str, str], Mapping[str, Any]]:
        return {cell_key(c): c for c in suite["cells"]}

    before, after = keyed(old), keyed(new)
    changed, flagged = [], []
    for key in (k for k in after if k in before):
        a, b = before[key], after[key]
        entry = {
            "task": key[0],
            "policy": key[1],
            "condition": key[2],
            "old": a["success_rate"],
            "old_ci95": a["success_ci95"],
            "new": b["success_rate"],
            "new_ci95": b["success_ci95"],
            "worse": b["success_rate"] < a["success_rate"],
            "fingerprint_changed": a.get("fingerprint") != b.get("fingerprint"),
        }
        if a["success_rate"] != b["success_rate"] or entry["fingerprint_changed"]:
            changed.append(entry)
        if not _overlap(a["success_ci95"], b["success_ci95"]):
            flagged.append(entry)
    return {
        "changed": changed,
        "flagged": flagged,
        "only_old": [list(k) for k in before if k not in after],
        "only_new": [list(k) for k in after if k not in before],
    }


def format_comparison(result: Mapping[str, Any]) -> str:
    """Returns a comparison (compare) as readable lines, flagged cells marked with !!."""
    flagged = {cell_key(e) for e in result["flagged"]}
    lines = []
    for entry in result["changed"]:
        key = cell_key(entry)
        mark = "!!" if key in flagged else "  "
        note = "  (task fingerprint changed)" if entry["fingerprint_changed"] else ""
        lines.append(
            f"{mark} {' '.join(key)}: {format_percent(entry['old'], entry['old_ci95'])} -> "
            f"{format_percent(entry['new'], entry['new_ci95'])}{note}"
        )
    for name, label in (("only_old", "only in the old suite"), ("only_new", "new cell")):
        lines += [f"   {' '.join(key)}: {label}" for key in result[name]]
    worse = sum(e["worse"] for e in result["flagged"])
    lines.append(
        f"{len(result['changed'])} cells changed; {len(result['flagged'])} with intervals that "
        f"no longer overlap ({worse} worse)" + ("" if result["flagged"] else ": no regression")
    )
    return "\n".join(lines)


__all__ = [
    "CARD_SEED",
    "CELL_SCHEMA",
    "POLICY_KINDS",
    "SUITE_SCHEMA",
    "Cell",
    "cell_record",
    "compare",
    "format_comparison",
    "format_suite",
    "load_suite",
    "plan",
    "plot_suite",
    "run_cell",
    "run_suite",
    "write_suite",
]

"""The task registry: every subpackage with a `DOMAIN` is a domain; its tasks are its variants.

    env = load("ship_landing", "vertical", task_kwargs={"random": 0, "sea_state": 4})

A domain is discovered, not listed: adding `tasks/<domain>/` with a `DOMAIN` (a
mjland.tasks.declarations.Domain) adds its tasks here, to ALL_TASKS, the Gymnasium ids, `mjland
tasks` and the suite-wide tests. Each task's facts (baseline, kwargs, target) come from its
`Variant` declaration.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib
import inspect
import pkgutil
from collections.abc import Mapping
from typing import Any

from dm_control.rl import control

from mjland.tasks.declarations import Domain, Variant
from mjland.tasks.fingerprint import rollout_fingerprint
from mjland.tasks.options import TaskError, Values


def _discover() -> dict[str, Domain]:
    domains = {}
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda i: i.name):
        if info.ispkg:
            module = importlib.import_module(f"{__name__}.{info.name}")
            if isinstance(getattr(module, "DOMAIN", None), Domain):
                domains[info.name] = module.DOMAIN
    return domains


DOMAINS: dict[str, Domain] = _discover()
ALL_TASKS: tuple[tuple[str, str], ...] = tuple(
    (domain, task) for domain, declared in DOMAINS.items() for task in declared.variants
)


def split_name(name: str) -> tuple[str, str]:
    """Returns (domain, task) from "domain/task", with an error naming the known tasks."""
    domain, slash, task = str(name).partition("/")
    if not slash:
        raise TaskError(f"tasks are named DOMAIN/TASK (e.g. rocket/gimbal), got {name!r}")
    check(domain, task)
    return domain, task


def check(domain: str, task: str) -> None:
    """Raises TaskError naming the known domains or tasks when (domain, task) does not exist."""
    if domain not in DOMAINS:
        raise TaskError(f"unknown domain {domain!r}; known: {', '.join(DOMAINS)}")
    if task not in DOMAINS[domain].variants:
        known = ", ".join(DOMAINS[domain].variants)
        raise TaskError(f"unknown task '{domain}/{task}'; known: {known}")


def variant(domain: str, task: str) -> Variant:
    """Returns a task's declaration: its config, baseline, summary and target."""
    check(domain, task)
    return DOMAINS[domain].variants[task]


def vector_tasks() -> list[str]:
    """Returns every task ("domain/task") whose observations are vectors alone, no images."""
    return [f"{d}/{t}" for d, t in ALL_TASKS if not DOMAINS[d].variants[t].images]


def input_spreads(domain: str, task: str) -> dict[str, tuple[float, ...]]:
    """Returns the least spread of each of a task's observations that its domain declares
    (Domain.input_spreads): what measured input normalisation divides by at least."""
    check(domain, task)
    return dict(DOMAINS[domain].input_spreads)


def task_kwargs(domain: str, task: str) -> list[str]:
    """Returns the keyword arguments a task accepts (besides random and environment_kwargs)."""
    check(domain, task)
    params = inspect.signature(DOMAINS[domain].suite[task]).parameters
    return [name for name in params if name not in ("random", "environment_kwargs")]


def kwarg_values(domain: str, task: str) -> dict[str, Values]:
    """Returns the values each of a task's keyword arguments takes (mjland.tasks.options.Values)."""
    names = task_kwargs(domain, task)
    fields = dataclasses.fields(variant(domain, task).config)
    return {field.name: field.metadata["values"] for field in fields if field.name in names}


def kwarg_table(domain: str) -> str:
    """Returns a Markdown table of a domain's task kwargs: default, values, the tasks that
    take each (all when blank) and its doc: the table of its page in the documentation
    (docs/generate.py)."""
    if domain not in DOMAINS:
        raise TaskError(f"unknown domain {domain!r}; known: {', '.join(DOMAINS)}")
    declared = DOMAINS[domain]
    every = list(declared.variants)
    lines = ["| kwarg | default | values | tasks (blank: all) | what |", "|---|---|---|---|---|"]
    for name, field in declared.kwarg_fields().items():
        taking = [t for t in every if name in declared.kwarg_fields(declared.variants[t])]
        defaults = {repr(getattr(declared.variants[t].config, name)) for t in taking}
        default = defaults.pop() if len(defaults) == 1 else "per task"
        scope = "" if taking == every else ", ".join(taking)
        values = field.metadata["values"].describe() if field.metadata["values"].kind else "-"
        doc = field.metadata["doc"].replace("|", "\\|")
        lines.append(f"| `{name}` | `{default}` | {values} | {scope} | {doc} |")
    return "\n".join(lines)


def observation_units(domain: str) -> dict[str, str]:
    """Returns the unit of each observation key a domain documents: the `unit` column of the
    Markdown tables with `key` and `unit` columns in its package docstring (the first entry of
    a key wins). Exported policies record them; tests/test_docs.py checks that every task's
    observation keys are documented there."""
    if domain not in DOMAINS:
        raise TaskError(f"unknown domain {domain!r}; known: {', '.join(DOMAINS)}")
    units: dict[str, str] = {}
    header: list[str] | None = None
    for line in (importlib.import_module(f"{__name__}.{domain}").__doc__ or "").splitlines():
        cells = [cell.strip() for cell in line.strip().strip("|").split("|")]
        if not line.lstrip().startswith("|"):
            header = None
        elif header is None:
            header = cells if {"key", "unit"} <= set(cells) else []
        elif header and not set(line.strip()) <= set("|-: "):
            row = dict(zip(header, cells, strict=False))
            units.setdefault(row["key"].strip("`"), row["unit"])
    return units


def conditions(domain: str, task: str) -> dict[str, dict[str, Any]]:
    """Returns the named conditions a task is evaluated under by the suite: task kwargs by
    name, "default" (the task as declared) first, as its domain declares them."""
    return DOMAINS[domain].task_conditions(variant(domain, task))


def baseline(domain: str, task: str) -> Any:
    """Returns a new instance of a task's classical baseline (a policy)."""
    return variant(domain, task).baseline()


def teacher(domain: str, task: str) -> Any:
    """Returns a new instance of a task's privileged teacher (a policy reading the true state
    from a dm_control env's physics); ValueError for a task that declares none."""
    declared = variant(domain, task).teacher
    if declared is None:
        with_one = [f"{d}/{t}" for d, t in ALL_TASKS if DOMAINS[d].variants[t].teacher]
        raise ValueError(
            f"{domain}/{task} has no teacher (tasks with one: {', '.join(with_one) or 'none'})"
        )
    return declared()


def load(
    domain: str,
    task: str,
    task_kwargs: Mapping[str, Any] | None = None,
    environment_kwargs: Mapping[str, Any] | None = None,
) -> control.Environment:
    """Returns the dm_control environment of a task, e.g. load("ship_landing", "vertical").

    task_kwargs go to the task factory (`random` seeds it); environment_kwargs to
    dm_control's Environment (`time_limit`, ...). Unknown names and bad values raise TaskError
    (a ValueError).
    """
    check(domain, task)
    return DOMAINS[domain].suite[task](environment_kwargs=environment_kwargs, **(task_kwargs or {}))


@functools.cache
def fingerprint(domain: str, task: str) -> str:
    """Returns the task's fingerprint: 8 hex digits over its compiled model and a short seeded
    rollout (mjland.tasks.fingerprint). Reports and cards carry it; results are comparable only
    when their fingerprints match."""
    env = load(domain, task, {"random": 0})
    try:
        return rollout_fingerprint(env)
    finally:
        env.close()


__all__ = [
    "ALL_TASKS",
    "DOMAINS",
    "TaskError",
    "Values",
    "baseline",
    "check",
    "conditions",
    "fingerprint",
    "kwarg_table",
    "kwarg_values",
    "load",
    "observation_units",
    "split_name",
    "task_kwargs",
    "variant",
]

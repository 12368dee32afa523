"""Task registry: every module here with a SUITE is a domain; its tasks are its SUITE's entries."""

from __future__ import annotations

import functools
import hashlib
import importlib
import inspect
import pkgutil
from collections.abc import Mapping
from types import ModuleType
from typing import Any

import mujoco
from dm_control.rl import control

from mjland.models import scene_path


def _discover() -> dict[str, ModuleType]:
    domains = {}
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda i: i.name):
        module = importlib.import_module(f"{__name__}.{info.name}")
        if hasattr(module, "SUITE"):
            domains[info.name] = module
    return domains


DOMAINS: dict[str, ModuleType] = _discover()
ALL_TASKS: tuple[tuple[str, str], ...] = tuple(
    (domain, task) for domain, module in DOMAINS.items() for task in module.SUITE
)


def split_name(name: str) -> tuple[str, str]:
    """Returns (domain, task) from "domain/task", with an error naming the known tasks."""
    domain, _, task = name.partition("/")
    check(domain, task)
    return domain, task


def check(domain: str, task: str) -> None:
    """Raises ValueError naming the known domains or tasks when (domain, task) does not exist."""
    if domain not in DOMAINS:
        raise ValueError(f"unknown domain {domain!r}; known: {', '.join(DOMAINS)}")
    if task not in DOMAINS[domain].SUITE:
        known = ", ".join(DOMAINS[domain].SUITE)
        raise ValueError(f"unknown task '{domain}/{task}'; known: {known}")


def task_kwargs(domain: str, task: str) -> list[str]:
    """Returns the keyword arguments a task accepts (besides random and environment_kwargs)."""
    check(domain, task)
    params = inspect.signature(DOMAINS[domain].SUITE[task]).parameters
    return [name for name in params if name not in ("random", "environment_kwargs")]


def load(
    domain: str,
    task: str,
    task_kwargs: Mapping[str, Any] | None = None,
    environment_kwargs: Mapping[str, Any] | None = None,
) -> control.Environment:
    """Returns the dm_control environment of a task, e.g. load("ship_landing", "vertical").

    task_kwargs go to the task factory (`random` seeds it); environment_kwargs to
    dm_control's Environment (`time_limit`, ...). Unknown names raise ValueError.
    """
    kwargs = dict(task_kwargs or {})
    accepted = globals()["task_kwargs"](domain, task)
    unknown = sorted(set(kwargs) - set(accepted) - {"random"})
    if unknown:
        raise ValueError(
            f"unknown task kwarg {unknown[0]!r} for {domain}/{task}; known: {', '.join(accepted)}"
        )
    return DOMAINS[domain].SUITE[task](environment_kwargs=environment_kwargs, **kwargs)


# Core modules whose code shapes every task's episodes (sea, wind); domains' own code is added.
_CORE_SOURCES = ("mjland.waves", "mjland.wind")


@functools.cache
def task_hash(domain: str, task: str) -> str:
    """Returns 8 hex digits over the domain's model XML and the task code.

    The model part is the domain's scene with its includes inlined (so other domains' models
    do not change it); the code part is the domain module and the core modules it builds on.
    Results are comparable only when their hashes match.
    """
    check(domain, task)
    digest = hashlib.sha256(task.encode())
    scene = mujoco.MjSpec.from_file(str(scene_path(domain)))
    digest.update(scene.to_xml().encode())
    digest.update(inspect.getsource(DOMAINS[domain]).encode())
    for name in _CORE_SOURCES:
        digest.update(inspect.getsource(importlib.import_module(name)).encode())
    return digest.hexdigest()[:8]

"""Task keyword arguments and dm_control Environment arguments: declared, then checked.

A domain's Config declares each keyword argument once, as a dataclass field made by `option`
(its default, one line of doc, the `Values` it takes) or, for what a variant fixes, `setting`.
`check_options` checks them all when the Config is built; `environment_kwargs` checks
`time_limit` and `control_timestep`. Anything wrong raises TaskError, a ValueError naming the
argument and what it takes.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Mapping
from typing import Any

import numpy as np


class TaskError(ValueError):
    """A task that cannot be built or stepped as asked: unknown name, bad kwarg, bad action."""


@dataclasses.dataclass(frozen=True)
class Values:
    """The values a task kwarg takes: a kind (bool, int, float, str) with bounds or choices.

    `choices` lists the allowed strings, or values allowed besides the kind's ("dnv" beside a
    number); `nullable` allows None. kind None: the Config checks the field itself.
    """

    kind: type | None
    low: float | None = None
    high: float | None = None
    choices: tuple[Any, ...] = ()
    nullable: bool = False

    def check(self, name: str, value: Any) -> Any:
        """Returns the value as stored (a plain bool, int or float), or raises TaskError."""
        if value is None and self.nullable:
            return None
        if isinstance(value, str) or self.kind is str:
            if value in self.choices:
                return value
            raise TaskError(f"{name} must be {self.describe()}, got {value!r}")
        if self.kind is bool:
            if isinstance(value, bool | np.bool_):
                return bool(value)
            raise TaskError(f"{name} must be true or false, got {value!r}")
        integral = isinstance(value, numbers.Integral) and not isinstance(value, bool | np.bool_)
        real = isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)
        fits = integral if self.kind is int else real and math.isfinite(value)
        if not fits or not (self.low is None or value >= self.low):
            raise TaskError(f"{name} must be {self.describe()}, got {value!r}")
        if not (self.high is None or value <= self.high):
            raise TaskError(f"{name} must be {self.describe()}, got {value!r}")
        return int(value) if self.kind is int else float(value)

    def describe(self) -> str:
        """Returns the values in words, e.g. "a number within [0, 1] or null"."""
        if self.kind is str:
            text = "one of " + ", ".join(map(str, self.choices))
        elif self.kind is bool:
            text = "true or false"
        else:
            text = "an integer" if self.kind is int else "a number"
            if self.low is not None and self.high is not None:
                text += f" within [{self.low:g}, {self.high:g}]"
            elif self.low is not None:
                text += f" >= {self.low:g}"
            if self.choices:
                text += " or " + " or ".join(repr(c) for c in self.choices)
        return text + (" or null" if self.nullable else "")


def option(default: Any, doc: str, values: Values) -> Any:
    """Declares a task keyword argument: a Config field users set, its doc and its values."""
    return dataclasses.field(
        default=default, metadata={"doc": doc, "kwarg": True, "values": values}
    )


def setting(default: Any, doc: str) -> Any:
    """Declares a Config field a variant fixes (not a keyword argument), with its doc."""
    return dataclasses.field(default=default, metadata={"doc": doc, "kwarg": False})


def check_options(config: Any) -> None:
    """Checks (and stores as plain bools, ints, floats) every kwarg of a frozen Config.

    Called first in each Config's __post_init__; the Config checks what its fields' Values
    leave to it (kind None) and how fields constrain each other.
    """
    for field in dataclasses.fields(config):
        values = field.metadata.get("values")
        if values is not None and values.kind is not None:
            stored = values.check(field.name, getattr(config, field.name))
            object.__setattr__(config, field.name, stored)


def environment_kwargs(
    defaults: dict[str, float], given: Mapping[str, Any] | None, physics_timestep: float
) -> dict[str, float]:
    """Returns checked dm_control Environment kwargs: the task's defaults, then `given`."""
    unknown = sorted(set(given or {}) - set(defaults))
    if unknown:
        raise TaskError(f"unknown environment kwarg {unknown[0]!r}; known: {', '.join(defaults)}")
    kwargs = dict(defaults)
    for name, value in (given or {}).items():
        real = isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)
        if not (real and value > 0):  # NaN fails too; inf is time_limit's "no limit"
            raise TaskError(f"{name} must be a number of seconds > 0, got {value!r}")
        kwargs[name] = float(value)
    steps = kwargs["control_timestep"] / physics_timestep
    if kwargs["control_timestep"] == float("inf") or abs(steps - round(steps)) > 1e-6:
        raise TaskError(
            f"control_timestep must be a whole multiple of the physics step "
            f"({physics_timestep:g} s), got {kwargs['control_timestep']!r}"
        )
    return kwargs

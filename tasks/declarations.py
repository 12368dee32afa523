"""Declarations: a domain (`Domain`) and its tasks (`Variant`), from which the registry serves
everything it knows of a task and builds its dm_control factory.
"""

from __future__ import annotations

import dataclasses
import inspect
from collections.abc import Callable, Mapping
from typing import Any

import mujoco
from dm_control.mujoco import wrapper
from dm_control.rl import control
from dm_control.utils import containers

from mjland.tasks import options
from mjland.tasks.base import Worlds
from mjland.tasks.options import TaskError
from mjland.tasks.single_world import Environment, WorldsPhysics, WorldsTask

# The suite's sim-to-real conditions, which every domain evaluates its tasks under: randomised
# dynamics, degraded sensors, and both (mjland.tasks.dynamics, mjland.tasks.sensing).
FIDELITY_CONDITIONS = {
    "dynamics_mild": {"dynamics": "mild"},
    "dynamics_wide": {"dynamics": "wide"},
    "sensing_degraded": {"sensing": "degraded"},
    "randomised": {"dynamics": "wide", "sensing": "degraded"},
}


@dataclasses.dataclass(frozen=True)
class Variant:
    """One task of a domain, declared once: its settings and the facts the registry serves.

    config: the domain's Config with this task's settings and its kwargs' defaults.
    baseline: the classical controller (a policy class with `name`, `reset`, `__call__`).
    summary: one line on what the task is. exclude: Config kwargs this task does not take.
    trajectory: (observation key, element) reports plot, when not the domain's.
    target: what a shipped policy of this task must reach on its card's episodes.
    images: whether its observations hold camera images (rendered as it steps).
    teacher: a privileged controller (a policy class reading the true state from the env's
    physics) for a task whose observations hide it: it labels visited states for imitation.
    """

    name: str
    config: Any
    baseline: type
    summary: str
    exclude: tuple[str, ...] = ()
    trajectory: tuple[str, int] | None = None
    target: Mapping[str, Any] | None = None
    images: bool = False
    teacher: type | None = None


@dataclasses.dataclass
class Domain:
    """A domain's declaration: its types, timing, compiled model and tasks (`add`)."""

    name: str
    config: type  # the Config dataclass (option() fields are the task kwargs)
    worlds: type[Worlds]
    physics: type[WorldsPhysics]
    compile_model: Callable[[Any], mujoco.MjModel]  # Config -> compiled scene (cached)
    control_timestep: float  # (s)
    time_limit: float  # (s)
    trajectory: tuple[str, int]
    video_camera: str = "chase"
    task: type[WorldsTask] = WorldsTask
    # The named conditions the suite evaluates every task under, beside its defaults: task
    # kwargs by name. A condition applies to the tasks that take all of its kwargs.
    conditions: Mapping[str, Mapping[str, Any]] = dataclasses.field(default_factory=dict)
    # The least spread (standard deviation, per element) an observation has over the flights a
    # policy of the domain's tasks makes, for inputs that a few seconds of random actions
    # understate; training's measured input normalisation divides by no less.
    input_spreads: Mapping[str, tuple[float, ...]] = dataclasses.field(default_factory=dict)
    variants: dict[str, Variant] = dataclasses.field(default_factory=dict)
    suite: containers.TaggedTasks = dataclasses.field(default_factory=containers.TaggedTasks)

    def add(self, variant: Variant) -> Variant:
        """Declares a task: registers its dm_control factory (named after it) in `suite`."""
        unknown = set(variant.exclude) - set(self.kwarg_fields())
        if unknown:
            raise ValueError(f"{variant.name} excludes unknown kwargs {sorted(unknown)}")
        self.variants[variant.name] = variant
        self.suite.add("benchmarking")(_factory(self, variant))
        return variant

    def task_conditions(self, variant: Variant) -> dict[str, dict[str, Any]]:
        """Returns the conditions that apply to a variant, "default" (no kwargs) first."""
        fields = self.kwarg_fields(variant)
        applying = {"default": {}}
        for name, kwargs in self.conditions.items():
            if set(kwargs) <= set(fields):
                applying[name] = dict(kwargs)
        return applying

    def kwarg_fields(self, variant: Variant | None = None) -> dict[str, dataclasses.Field]:
        """Returns the Config fields that are task kwargs (of one variant, when given)."""
        exclude = set(variant.exclude) if variant is not None else set()
        return {
            field.name: field
            for field in dataclasses.fields(self.config)
            if field.metadata.get("kwarg") and field.name not in exclude
        }

    def make(
        self,
        variant: Variant,
        config: Any,
        random: Any,
        environment_kwargs: Mapping[str, Any] | None,
    ) -> control.Environment:
        """Returns the dm_control environment of a variant with a config.

        environment_kwargs: `time_limit` (s, > 0, inf for none) and `control_timestep` (s, a
        whole multiple of the physics step); anything else raises TaskError.
        """
        model = mujoco.MjModel.__copy__(self.compile_model(config))
        kwargs = options.environment_kwargs(
            {"time_limit": self.time_limit, "control_timestep": self.control_timestep},
            environment_kwargs,
            model.opt.timestep,
        )
        physics = self.physics.from_model(wrapper.MjModel(model))
        task = self.task(self, variant, config, random=random)
        task._time_limit = kwargs["time_limit"]  # set once, before any episode
        task._control_timestep = kwargs["control_timestep"]
        return Environment(physics, task, **kwargs)


def _factory(domain: Domain, variant: Variant) -> Callable[..., control.Environment]:
    """Returns the dm_control factory of a variant: its kwargs as keyword-only parameters."""
    fields = domain.kwarg_fields(variant)

    def factory(
        random: Any = None,
        environment_kwargs: Mapping[str, Any] | None = None,
        **kwargs: Any,
    ) -> control.Environment:
        unknown = sorted(set(kwargs) - set(fields))
        if unknown:
            raise TaskError(
                f"unknown task kwarg {unknown[0]!r} for {domain.name}/{variant.name}; "
                f"known: {', '.join(fields)}"
            )
        config = dataclasses.replace(variant.config, **kwargs)
        return domain.make(variant, config, random, environment_kwargs)

    parameters = [
        inspect.Parameter(
            name,
            inspect.Parameter.KEYWORD_ONLY,
            default=getattr(variant.config, name),
            annotation=field.type,
        )
        for name, field in fields.items()
    ]
    for name in ("random", "environment_kwargs"):
        parameters.append(inspect.Parameter(name, inspect.Parameter.KEYWORD_ONLY, default=None))
    factory.__signature__ = inspect.Signature(parameters)
    factory.__name__ = factory.__qualname__ = variant.name
    factory.__doc__ = f"Returns {domain.name}/{variant.name}: {variant.summary}\n\n" + "\n".join(
        f"{name}: {field.metadata['doc']}" for name, field in fields.items()
    )
    return factory

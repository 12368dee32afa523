"""What every mjland domain shares: outcome reasons, sensor layouts, task base, env construction."""

from __future__ import annotations

import collections
import inspect
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from dm_control.rl import control
from dm_control.suite import base

# Every reason an episode can end with (DESIGN.md section 6). "running" marks an episode that has
# not ended; it never appears in a report. The batched env stores reasons as indices into this.
REASONS = (
    "running",
    "landed",
    "crashed",
    "out_of_bounds",
    "timeout",
    "caught",
    "collision",
    "geofence",
    "physics_diverged",
)
SUCCESS_REASONS = frozenset({"landed", "caught"})
REASON_INDEX = {reason: index for index, reason in enumerate(REASONS)}


class SensorLayout:
    """Slices of `sensordata` by sensor name, for array code over any number of worlds."""

    def __init__(self, model: Any) -> None:
        self.slices: dict[str, slice] = {}
        for i in range(model.nsensor):
            start = int(model.sensor_adr[i])
            self.slices[model.sensor(i).name] = slice(start, start + int(model.sensor_dim[i]))
        self.size = int(model.nsensordata)

    def split(self, sensordata: np.ndarray) -> dict[str, np.ndarray]:
        """Returns {name: array (N, dim)} views of a (N, nsensordata) array."""
        return {name: sensordata[:, index] for name, index in self.slices.items()}


class OutcomeTask(base.Task):
    """A task whose episodes end with a reason and a dict of metrics, readable from the last step.

    Subclasses set `self._reason` (one of REASONS) and fill `self._metrics` as the episode goes.
    `metric_names` lists the metrics reports summarize, `context_names` what describes the
    episode's draw (sea state, ...): both are declared up front so spec-driven adapters
    (TorchRL) know them before the first episode. `trajectory_key` names the observation that
    reports plot over time, `video_camera` the camera videos use by default.
    """

    metric_names: tuple[str, ...] = ()
    context_names: tuple[str, ...] = ()
    trajectory_key: str | None = None
    video_camera: str = "chase"

    def __init__(self, random: Any = None, time_limit: float = float("inf")) -> None:
        super().__init__(random=random)
        self._time_limit = time_limit
        self._reason = "running"
        self._metrics: dict[str, float | None] = {}

    def reset_outcome(self) -> None:
        """Forgets the previous episode's outcome; call at the start of initialize_episode."""
        self._reason = "running"
        self._metrics = dict.fromkeys((*self.metric_names, *self.context_names))

    def get_termination(self, physics: Any) -> float | None:
        """Returns 0.0 (a true terminal) once the episode has a reason, else None."""
        return 0.0 if self._reason != "running" else None

    def outcome(self, physics: Any) -> dict[str, Any]:
        """Returns {"success", "reason", metrics...} of the episode so far.

        An episode still running when its time limit is reached ends as "timeout".
        """
        reason = self._reason
        if reason == "running" and physics.data.time >= self._time_limit - 1e-9:
            reason = "timeout"
        return {"success": reason in SUCCESS_REASONS, "reason": reason, **self._metrics}


def task_kwarg_names(factory: Callable[..., Any]) -> list[str]:
    """Returns the keyword arguments a task factory accepts, excluding the env-level ones."""
    params = inspect.signature(factory).parameters
    return [name for name in params if name not in ("environment_kwargs",)]


def make_environment(
    physics: Any,
    task: OutcomeTask,
    control_timestep: float,
    time_limit: float,
    environment_kwargs: Mapping[str, Any] | None,
) -> control.Environment:
    """Wraps a physics and task into dm_control's Environment with mjland's defaults.

    `time_limit` in environment_kwargs overrides the task's default and is passed to the task,
    so its outcome can say "timeout". legacy_step stays on: observations and sensors are
    consistent with the state the agent acts from.
    """
    kwargs = {"time_limit": time_limit, "control_timestep": control_timestep}
    kwargs.update(environment_kwargs or {})
    task._time_limit = float(kwargs["time_limit"])  # noqa: SLF001 - set once, before any episode
    return control.Environment(physics, task, **kwargs)


def fresh_observation(arrays: Mapping[str, np.ndarray]) -> collections.OrderedDict:
    """Returns the first world of per-world arrays as an OrderedDict of fresh float64 arrays."""
    return collections.OrderedDict(
        (name, np.array(value[0], dtype=np.float64)) for name, value in arrays.items()
    )

"""What every mjland domain shares: outcome reasons, sensor layouts, task base, env construction."""

from __future__ import annotations

import collections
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


class SimArrays:
    """(N, ...) arrays over the MuJoCo state of N worlds: what task logic reads and writes.

    For a dm_control Physics they are views of its data with a leading axis of 1; for
    mujoco.batch they are the batch's bound fields. `wind` is each world's `opt.wind`.

    Optional, for domains that need them (keyword arguments; None where a runner has none):
    `mocap_pos` / `mocap_quat` (N, nmocap, 3 / 4) state arrays; `ncon` returns each world's
    contact count (N,); `model_field(name)` returns an MjModel field with per-world values
    (N, ...), written in place (the batch expands it on first use); `world(i)` returns world
    i's (MjModel, MjData) to render it or to pass it to any mj_ function, valid until the next
    call (the batch materializes it into one cached pair); `renderer(height, width)` returns
    the runner's mjland.render.Renderer of that size over the model `world` returns, which the
    runner owns and closes.
    """

    def __init__(
        self,
        qpos: np.ndarray,
        qvel: np.ndarray,
        act: np.ndarray,
        ctrl: np.ndarray,
        sensordata: np.ndarray,
        time: Callable[[], np.ndarray],
        wind: np.ndarray,
        *,
        mocap_pos: np.ndarray | None = None,
        mocap_quat: np.ndarray | None = None,
        ncon: Callable[[], np.ndarray] | None = None,
        model_field: Callable[[str], np.ndarray] | None = None,
        world: Callable[[int], tuple[Any, Any]] | None = None,
        renderer: Callable[[int, int], Any] | None = None,
    ) -> None:
        self.qpos, self.qvel, self.act, self.ctrl = qpos, qvel, act, ctrl
        self.sensordata, self.wind = sensordata, wind
        self.mocap_pos, self.mocap_quat = mocap_pos, mocap_quat
        self._time, self._ncon = time, ncon
        self._model_field, self._world, self._renderer = model_field, world, renderer

    @classmethod
    def of_physics(
        cls, physics: Any, renderer: Callable[[int, int], Any] | None = None
    ) -> SimArrays:
        """Returns views of one dm_control Physics as a single world.

        `renderer(height, width)`: the physics' renderers, for domains that render images.
        """
        data, model = physics.data, physics.model
        return cls(
            data.qpos[None],
            data.qvel[None],
            data.act[None],
            data.ctrl[None],
            data.sensordata[None],
            lambda: np.array([physics.data.time]),
            model.opt.wind[None],
            mocap_pos=data.mocap_pos[None],
            mocap_quat=data.mocap_quat[None],
            ncon=lambda: np.array([physics.data.ncon]),
            model_field=lambda name: getattr(physics.model.ptr, name)[None],
            world=lambda i: (physics.model.ptr, physics.data.ptr),
            renderer=renderer,
        )

    def time(self) -> np.ndarray:
        """Returns each world's simulation time (N,) in s."""
        return self._time()

    def ncon(self) -> np.ndarray:
        """Returns each world's number of contacts (N,), as of its last physics step."""
        return self._needs("ncon", self._ncon)()

    def model_field(self, name: str) -> np.ndarray:
        """Returns an MjModel field's per-world values (N, ...), a live array to write into."""
        return self._needs("model_field", self._model_field)(name)

    def world(self, index: int) -> tuple[Any, Any]:
        """Returns world `index`'s (mujoco.MjModel, mujoco.MjData), valid until the next call."""
        return self._needs("world", self._world)(index)

    def renderer(self, height: int, width: int) -> Any:
        """Returns the runner's renderer of that image size over the models `world` returns."""
        return self._needs("renderer", self._renderer)(height, width)

    @staticmethod
    def _needs(name: str, value: Any) -> Any:
        if value is None:
            raise ValueError(f"these SimArrays were built without {name!r}")
        return value


class Worlds:
    """Episode bookkeeping of N worlds: each one's reason and metrics, as (N,) arrays.

    A domain subclasses it with the state its logic carries between physics steps; the
    dm_control task runs one world, the batched env N, through the same methods.
    """

    metric_names: tuple[str, ...] = ()
    context_names: tuple[str, ...] = ()

    def __init__(self, num_worlds: int) -> None:
        self.num_worlds = num_worlds
        self.reason = np.zeros(num_worlds, dtype=np.int64)  # indices into REASONS
        # World i's RNG: the one its current episode was drawn from, set by whoever starts the
        # episode (dm_control: the task's; the batch: world i's). Noise the task draws during the
        # episode (intercept's detector) continues it, so both replay the same stream.
        self.randoms: list[Any] = [None] * num_worlds
        self.values = {
            name: np.full(num_worlds, np.nan) for name in (*self.metric_names, *self.context_names)
        }

    def clear(self, ids: np.ndarray) -> None:
        """Forgets the outcome of worlds `ids` (their episodes start again)."""
        self.reason[ids] = REASON_INDEX["running"]
        for values in self.values.values():
            values[ids] = np.nan

    def running(self) -> np.ndarray:
        """Returns whether each world's episode is still running (N,)."""
        return self.reason == REASON_INDEX["running"]

    def observe_worlds(self, sim: SimArrays, ids: np.ndarray) -> dict[str, np.ndarray]:
        """Returns the observation arrays of worlds `ids` only, {name: (len(ids), ...)}.

        This default observes every world (the domain's `observe(sim)`) and keeps those; a
        domain whose observations cost (images) or draw noise computes only `ids`. The batch
        re-observes just the worlds it resets, so each state is observed once, as in dm_control.
        """
        return {name: value[ids] for name, value in self.observe(sim).items()}

    def stepping(self) -> np.ndarray | None:
        """Returns which worlds the next physics step advances (N,) bool, or None for all.

        A domain whose episodes end inside a control step (intercept's catch) freezes a world
        for the rest of it, as its dm_control physics stops stepping there.
        """
        return None

    def outcome(self, world: int) -> dict[str, Any]:
        """Returns world's {"success", "reason", metrics...}; metrics that do not apply are None."""
        reason = REASONS[self.reason[world]]
        metrics = {
            name: (None if np.isnan(values[world]) else float(values[world]))
            for name, values in self.values.items()
        }
        return {"success": reason in SUCCESS_REASONS, "reason": reason, **metrics}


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
    trajectory_index: int = 0  # element of that observation (e.g. the altitude in a state vector)
    video_camera: str = "chase"

    def __init__(self, random: Any = None, time_limit: float = float("inf")) -> None:
        super().__init__(random=random)
        self._time_limit = time_limit
        self._reason = "running"
        self._metrics: dict[str, float | None] = {}

    @property
    def time_limit(self) -> float:
        """Returns the episode time limit in s (set by the Environment that runs the task)."""
        return self._time_limit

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


class WorldsTask(OutcomeTask):
    """A dm_control task that runs one world of its domain's `Worlds` logic.

    Subclasses provide `make_worlds(model, num_worlds)` and `draw_episode(random)` (the batched
    env's entry points too) and an `action_spec`; stepping, termination, reward, observation
    and outcome are read from the worlds, so they are the batched env's to the bit. The Physics
    must offer `sim()` (its data as one world of SimArrays) and a `worlds` attribute.
    """

    worlds: Worlds | None = None

    def _attach(self, physics: Any) -> Worlds:
        # Built on first use: dm_control asks for an observation (for its spec) before any reset.
        if self.worlds is None:
            self.worlds = physics.worlds = self.make_worlds(physics.model, 1)
        return self.worlds

    def initialize_episode(self, physics: Any) -> None:
        worlds = self._attach(physics)
        worlds.begin(physics.sim(), np.array([0]), [self.draw_episode(self.random)])

    def before_step(self, action: Any, physics: Any) -> None:
        self.worlds.apply_action(physics.sim(), np.asarray(action)[None])

    def after_step(self, physics: Any) -> None:
        self.worlds.judge(physics.sim())

    def get_observation(self, physics: Any) -> collections.OrderedDict:
        return fresh_observation(self._attach(physics).observe(physics.sim()))

    def get_reward(self, physics: Any) -> float:
        return float(self.worlds.reward(physics.sim())[0])

    def get_termination(self, physics: Any) -> float | None:
        return 0.0 if self.worlds is not None and not self.worlds.running()[0] else None

    def outcome(self, physics: Any) -> dict[str, Any]:
        result = self.worlds.outcome(0)
        if result["reason"] == "running" and physics.data.time >= self._time_limit - 1e-9:
            result["reason"] = "timeout"
        return result


class Environment(control.Environment):
    """dm_control's Environment, except that a true terminal on the last step stays terminal.

    dm_control reports discount 1 (a truncation) on the step that reaches the time limit even
    when the task terminated on that very step (caught on step 200); mjland's TD targets, the
    batched env and the outcome all treat that step as terminal, so the discount is 0 here too.
    """

    def step(self, action: Any) -> Any:
        time_step = super().step(action)
        if (
            time_step.last()
            and time_step.discount == 1.0
            and self.task.get_termination(self.physics) is not None
        ):
            return time_step._replace(discount=0.0)
        return time_step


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
    return Environment(physics, task, **kwargs)


def fresh_observation(arrays: Mapping[str, np.ndarray]) -> collections.OrderedDict:
    """Returns the first world of per-world arrays as an OrderedDict of fresh float64 arrays."""
    return collections.OrderedDict(
        (name, np.array(value[0], dtype=np.float64)) for name, value in arrays.items()
    )

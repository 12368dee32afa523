"""The domain contract: what a domain declares and provides, and the one physics-step loop.

A domain is a package `mjland.tasks.<domain>` with a `DOMAIN` (a `Domain`): its Config (every
task keyword argument declared once, as a dataclass field), its `Worlds` (the task logic over
arrays with a leading world axis N), its Physics, its compiled model and one `Variant` per task.
The dm_control task (`WorldsTask`) runs one world of that logic; the batched env
(mjland.envs.batch) runs N worlds of the very same methods, through the same `physics_steps`
loop, so world i of a batch seeded S replays the dm_control env seeded S + i bit for bit.

One control step, in the order the methods run (both runners):

    before_control_step(sim, action)       actions -> commands held for the control step
    repeat for each physics step (physics_steps):
        before_physics_step(sim)           servo references, inner loops, from the state now
        [engine]  before_velocity_stage(sim) where the engine computes velocity-dependent
                  forces (MuJoCo's fluid model reads opt.wind there), then integrates
        after_physics_step(sim, before, t)  contacts and events, with the state before it
    after_control_step(sim)                classify episode ends (reason, metrics)
    reward(sim), observe(sim)              what the agent gets

and at an episode start `draw_episode(random)` then `reset_worlds(sim, ids, draws)`.
"""

from __future__ import annotations

import abc
import collections
import dataclasses
import inspect
from collections.abc import Callable, Mapping
from typing import Any, ClassVar

import mujoco
import numpy as np
from dm_control.mujoco import engine, wrapper
from dm_control.rl import control
from dm_control.suite import base as suite_base
from dm_control.utils import containers
from dm_env import specs

from mjland.render import Renderer
from mjland.tasks import actions, options
from mjland.tasks.options import TaskError

# Every reason an episode can end with (docs/architecture.md lists them). "running" marks an
# episode that has not ended; it never appears in a report. Arrays store indices into REASONS.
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
_TIME_TOLERANCE = 1e-9  # (s) an episode at its time limit within this has reached it
# MuJoCo's warnings that it reset a world whose state had blown up (NaN, inf or beyond 1e10).
UNSTABLE = np.array(
    [
        int(mujoco.mjtWarning.mjWARN_BADQPOS),
        int(mujoco.mjtWarning.mjWARN_BADQVEL),
        int(mujoco.mjtWarning.mjWARN_BADQACC),
        int(mujoco.mjtWarning.mjWARN_BADCTRL),
    ]
)


# -- Arrays over N worlds. --------------------------------------------------------------------


class SensorLayout:
    """Slices of `sensordata` by sensor name, for array code over any number of worlds."""

    def __init__(self, model: Any) -> None:
        model = getattr(model, "ptr", model)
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
    mujoco.batch they are the batch's bound fields. `wind` is each world's `opt.wind`;
    `mocap_pos` / `mocap_quat` (N, nmocap, 3 / 4). `ncon()` returns each world's contact
    count (N,); `model_field(name)` an MjModel field with per-world values (N, ...), written in
    place; `world(i)` world i's (MjModel, MjData) to render it or pass it to any mj_ function,
    valid until the next call; `renderer(height, width)` the runner's mjland.render.Renderer of
    that size over the model `world` returns, which the runner owns and closes; `unstable()`
    each world's count of MuJoCo's instability warnings (UNSTABLE) so far (N,).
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
        mocap_pos: np.ndarray,
        mocap_quat: np.ndarray,
        ncon: Callable[[], np.ndarray],
        model_field: Callable[[str], np.ndarray],
        world: Callable[[int], tuple[Any, Any]],
        renderer: Callable[[int, int], Renderer],
        unstable: Callable[[], np.ndarray],
    ) -> None:
        self.qpos, self.qvel, self.act, self.ctrl = qpos, qvel, act, ctrl
        self.sensordata, self.wind = sensordata, wind
        self.mocap_pos, self.mocap_quat = mocap_pos, mocap_quat
        self.time, self.ncon, self.model_field = time, ncon, model_field
        self.world, self.renderer, self.unstable = world, renderer, unstable


class Worlds(abc.ABC):
    """A domain's task logic over N worlds, and their episodes' outcomes as (N,) arrays.

    A domain subclasses it with the state its logic carries between physics steps; the
    dm_control task runs one world, the batched env N, through the same methods. The abstract
    methods are the contract (the module docstring shows when each runs). Built as
    `Worlds(config, model, num_worlds)`.
    """

    metric_names: ClassVar[tuple[str, ...]] = ()  # what reports summarize
    context_names: ClassVar[tuple[str, ...]] = ()  # what describes an episode's draw

    def __init__(self, config: Any, model: Any, num_worlds: int) -> None:
        self.config = config
        self.num_worlds = num_worlds
        self.reason = np.zeros(num_worlds, dtype=np.int64)  # indices into REASONS
        # World i's RNG: the one its current episode was drawn from, set by whoever starts the
        # episode (dm_control: the task's; the batch: world i's). Noise the task draws during the
        # episode (intercept's detector) continues it, so both replay the same stream.
        self.randoms: list[Any] = [None] * num_worlds
        self.values = {
            name: np.full(num_worlds, np.nan) for name in (*self.metric_names, *self.context_names)
        }
        # Worlds whose episode ended in "physics_diverged" (a non-finite action, or a state
        # MuJoCo had to reset): they step no more, observe zeros and earn 0 until their reset.
        self.diverged = np.zeros(num_worlds, dtype=bool)

    # -- The contract. ----------------------------------------------------------------------

    @abc.abstractmethod
    def draw_episode(self, random: Any) -> Any:
        """Returns everything random about one world's next episode, drawn from `random`."""

    @abc.abstractmethod
    def reset_worlds(self, sim: SimArrays, ids: np.ndarray, draws: list[Any]) -> None:
        """Starts episodes in worlds `ids` from their draws (before the runner's forward)."""

    @abc.abstractmethod
    def before_control_step(self, sim: SimArrays, action: np.ndarray) -> None:
        """Turns every world's action into the commands it holds for the control step.

        Actions arrive checked against the action contract (check_actions).
        """

    @abc.abstractmethod
    def before_physics_step(self, sim: SimArrays) -> None:
        """Sets what each physics step needs from the state it starts at (ctrl, mocap)."""

    def before_velocity_stage(self, sim: SimArrays) -> None:
        """Sets what MuJoCo's velocity stage reads (opt.wind) for each world's current time.

        The engine calls it where it computes a state's velocity-dependent forces: after
        mj_step2 and before mj_step1 in dm_control's legacy stepping, before the batch's step.
        Nothing by default: only wind (ship_landing/full) needs it.
        """
        return None

    @abc.abstractmethod
    def after_physics_step(
        self, sim: SimArrays, before: np.ndarray, time_before: np.ndarray
    ) -> None:
        """Records what the physics step did (contacts, events); `before` holds the sensors and
        `time_before` the times of the state it started from."""

    @abc.abstractmethod
    def after_control_step(self, sim: SimArrays) -> None:
        """Classifies the running worlds after a control step: which episodes ended, and how."""

    @abc.abstractmethod
    def observe(self, sim: SimArrays) -> dict[str, np.ndarray]:
        """Returns every world's observation arrays, {name: (N, ...)}."""

    @abc.abstractmethod
    def reward(self, sim: SimArrays) -> np.ndarray:
        """Returns every world's reward (N,) for the control step just classified."""

    @abc.abstractmethod
    def action_spec(self) -> specs.Array:
        """Returns one world's action spec."""

    def observation_spec(self) -> Mapping[str, specs.Array] | None:
        """Returns one world's observation specs, or None to infer them from an observation."""
        return None

    def observe_worlds(self, sim: SimArrays, ids: np.ndarray) -> dict[str, np.ndarray]:
        """Returns the observation arrays of worlds `ids` only, {name: (len(ids), ...)}.

        This default observes every world and keeps those; a domain whose observations cost
        (images) or draw noise computes only `ids`. The batch re-observes just the worlds it
        resets, so each state is observed once, as in dm_control.
        """
        return {name: value[ids] for name, value in self.observe(sim).items()}

    def stepping(self) -> np.ndarray | None:
        """Returns which worlds the next physics step advances (N,) bool, or None for all.

        A domain whose episodes end inside a control step (intercept's catch) freezes a world
        for the rest of it, as its dm_control physics stops stepping there.
        """
        return None

    # -- Bookkeeping. -----------------------------------------------------------------------

    def clear(self, ids: np.ndarray) -> None:
        """Forgets the outcome of worlds `ids` (their episodes start again)."""
        self.reason[ids] = REASON_INDEX["running"]
        self.diverged[ids] = False
        for values in self.values.values():
            values[ids] = np.nan

    def diverge(self, mask: np.ndarray) -> None:
        """Ends the running episodes of the worlds in `mask` (N,) as "physics_diverged"."""
        ended = mask & self.running()
        self.reason[ended] = REASON_INDEX["physics_diverged"]
        self.diverged |= ended

    def observations(self, sim: SimArrays, ids: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """Returns the observation arrays of every world (or of `ids`) as a learner gets them.

        A diverged world observes zeros: its state is meaningless, and no NaN reaches a learner.
        """
        arrays = self.observe(sim) if ids is None else self.observe_worlds(sim, ids)
        diverged = self.diverged if ids is None else self.diverged[ids]
        if diverged.any():
            arrays = {
                name: np.where(actions.world_rows(diverged, value), 0, value)
                for name, value in arrays.items()
            }
        return arrays

    def rewards(self, sim: SimArrays) -> np.ndarray:
        """Returns every world's reward (N,) as a learner gets it: 0 where it diverged."""
        return np.where(self.diverged, 0.0, self.reward(sim))

    def running(self) -> np.ndarray:
        """Returns whether each world's episode is still running (N,)."""
        return self.reason == REASON_INDEX["running"]

    def outcome(self, world: int) -> dict[str, Any]:
        """Returns world's {"success", "reason", metrics...}; metrics that do not apply are None."""
        reason = REASONS[self.reason[world]]
        metrics = {
            name: (None if np.isnan(values[world]) else float(values[world]))
            for name, values in self.values.items()
        }
        return {"success": reason in SUCCESS_REASONS, "reason": reason, **metrics}


def begin_control_step(worlds: Worlds, sim: SimArrays, action: Any) -> None:
    """Checks every world's action against the action contract, then hands them to the domain.

    Worlds whose action is not finite end as "physics_diverged" (check_actions).
    """
    checked, bad = actions.check_actions(worlds.action_spec(), action, worlds.num_worlds)
    if bad.any():
        worlds.diverge(bad)
    worlds.before_control_step(sim, checked)


def physics_steps(
    worlds: Worlds,
    sim: SimArrays,
    advance: Callable[[np.ndarray | None], None],
    count: int,
    after: Callable[[], None] | None = None,
) -> None:
    """Runs up to `count` physics steps of every world: the one loop both runners share.

    `advance(ids)` is the engine's physics step of worlds `ids` (None: all), which calls
    `worlds.before_velocity_stage` where it computes velocity-dependent forces. Worlds the
    domain froze (`stepping`) and diverged worlds are left out; the loop stops once every
    world is. A world whose state MuJoCo had to reset (its instability warnings rose) ends as
    "physics_diverged". `after()` runs after each physics step (video frames).
    """
    warnings = sim.unstable()
    for _ in range(count):
        stepping = worlds.stepping()
        live = ~worlds.diverged if stepping is None else stepping & ~worlds.diverged
        ids = None
        if not live.all():
            if not live.any():
                break  # every world is frozen: its episode ended inside this control step
            ids = np.flatnonzero(live)
        worlds.before_physics_step(sim)
        before, time_before = sim.sensordata.copy(), sim.time().copy()
        advance(ids)
        now = sim.unstable()
        if np.any(now > warnings):
            worlds.diverge(now > warnings)
        warnings = now
        worlds.after_physics_step(sim, before, time_before)
        if after is not None:
            after()


# -- The dm_control side: one world. ------------------------------------------------------------


class WorldsPhysics(engine.Physics):
    """A dm_control Physics running one world of its domain's Worlds through `physics_steps`.

    It owns one mjland.render.Renderer per image size (created on first use, closed by
    `free()`), for domains whose observations or videos render. Domains subclass it with
    accessors that read like the physics (`deck_height()`, `rocket_mass()`).
    """

    worlds: Worlds | None = None
    _sim: SimArrays | None = None
    _layout: SensorLayout | None = None
    _renderers: dict[tuple[int, int], Renderer] | None = None
    _frame_hook: tuple[int, Callable[[], None]] | None = None

    def sim(self) -> SimArrays:
        """Returns this physics as a single world of arrays (views, built once)."""
        if self._sim is None:
            data, model = self.data, self.model
            self._sim = SimArrays(
                data.qpos[None],
                data.qvel[None],
                data.act[None],
                data.ctrl[None],
                data.sensordata[None],
                lambda: np.array([self.data.time]),
                model.opt.wind[None],
                data.mocap_pos[None],
                data.mocap_quat[None],
                lambda: np.array([self.data.ncon]),
                lambda name: getattr(self.model.ptr, name)[None],
                lambda i: (self.model.ptr, self.data.ptr),
                self.renderer,
                lambda: np.array([sum(self.data.ptr.warning[i].number for i in UNSTABLE)]),
            )
        return self._sim

    def sensors(self) -> dict[str, np.ndarray]:
        """Returns every sensor as a (1, dim) array (a fresh copy)."""
        if self._layout is None:
            self._layout = SensorLayout(self.model)
        return self._layout.split(self.data.sensordata[None].copy())

    def after_reset(self) -> None:
        """Computes the first observation as dm_control does, then readies the first step.

        dm_control's forward runs with actuation disabled, which leaves actuator_velocity at
        zero; legacy stepping would start the first mj_step2 from it. mj_step1 with actuation
        on recomputes the position and velocity stages (the sensors it refreshes read the
        same), so the first step is the whole mj_step the batched env takes after its reset.
        """
        super().after_reset()
        mujoco.mj_step1(self.model.ptr, self.data.ptr)

    def set_frame_hook(self, every: int, hook: Callable[[], None] | None) -> None:
        """Calls `hook()` every `every` physics steps (for smooth videos); None removes it."""
        self._frame_hook = None if hook is None else (max(int(every), 1), hook)

    def step(self, nstep: int = 1) -> None:
        """Advances up to nstep physics steps through `physics_steps` (dm_control's legacy
        stepping: mj_step2, then mj_step1, so sensors describe the new state)."""
        worlds, sim = self.worlds, self.sim()
        model, data = self.model.ptr, self.data.ptr

        def advance(ids: np.ndarray | None) -> None:
            mujoco.mj_step2(model, data)
            worlds.before_velocity_stage(sim)  # the next step's fluid forces come from mj_step1
            mujoco.mj_step1(model, data)

        # No check_invalid_state: a blown-up world is an episode ending, not an exception.
        physics_steps(worlds, sim, advance, nstep, self._frame_call())

    def _frame_call(self) -> Callable[[], None] | None:
        if self._frame_hook is None:
            return None
        every, hook = self._frame_hook
        dt = float(self.model.opt.timestep)

        def call() -> None:
            stepping = self.worlds.stepping()
            ended = stepping is not None and not stepping[0]
            if round(self.data.time / dt) % every == 0 or ended:
                hook()

        return call

    def renderer(self, height: int, width: int) -> Renderer:
        """Returns this physics' renderer of that image size (created on first use)."""
        if self._renderers is None:
            self._renderers = {}
        key = (int(height), int(width))
        if key not in self._renderers:
            self._renderers[key] = Renderer(self, *key)
        return self._renderers[key]

    def free(self) -> None:
        """Closes this physics' renderers, then frees the MuJoCo structures."""
        for renderer in (self._renderers or {}).values():
            renderer.close()
        self._renderers = None
        super().free()


class WorldsTask(suite_base.Task):
    """The dm_control task of a variant: one world of its domain's Worlds.

    Episodes end with a reason and metrics (`outcome(physics)`, readable from the last step);
    `metric_names` and `context_names` are declared up front so spec-driven adapters (TorchRL)
    know them before the first episode. `trajectory_key` / `trajectory_index` name the
    observation element reports plot over time, `video_camera` the camera videos use.
    """

    def __init__(self, domain: Domain, variant: Variant, config: Any, random: Any = None) -> None:
        super().__init__(random=random)
        self.domain, self.variant, self.config = domain, variant, config
        self.metric_names = domain.worlds.metric_names
        self.context_names = domain.worlds.context_names
        self.trajectory_key, self.trajectory_index = variant.trajectory or domain.trajectory
        self.video_camera = domain.video_camera
        self.worlds: Worlds | None = None
        self._time_limit = float("inf")
        self._control_timestep = domain.control_timestep
        self._steps = 0  # control steps of the current episode

    @property
    def time_limit(self) -> float:
        """Returns the episode time limit in s (set by the Environment that runs the task)."""
        return self._time_limit

    def _attach(self, physics: WorldsPhysics) -> Worlds:
        # Built on first use: dm_control asks for an observation (for its spec) before any reset.
        if self.worlds is None:
            self.worlds = physics.worlds = self.domain.worlds(self.config, physics.model, 1)
        return self.worlds

    def initialize_episode(self, physics: WorldsPhysics) -> None:
        worlds = self._attach(physics)
        draw = worlds.draw_episode(self.random)
        worlds.randoms[0] = self.random  # noise drawn during the episode continues this RNG
        worlds.reset_worlds(physics.sim(), np.array([0]), [draw])
        self._steps = 0

    def before_step(self, action: Any, physics: WorldsPhysics) -> None:
        begin_control_step(self.worlds, physics.sim(), np.asarray(action)[None])

    def after_step(self, physics: WorldsPhysics) -> None:
        self.worlds.after_control_step(physics.sim())
        self._steps += 1

    def action_spec(self, physics: WorldsPhysics) -> specs.Array:
        return self._attach(physics).action_spec()

    def observation_spec(self, physics: WorldsPhysics) -> collections.OrderedDict:
        declared = self._attach(physics).observation_spec()
        if declared is None:
            return super().observation_spec(physics)
        return collections.OrderedDict(declared)

    def get_observation(self, physics: WorldsPhysics) -> collections.OrderedDict:
        return fresh_observation(self._attach(physics).observations(physics.sim()))

    def get_reward(self, physics: WorldsPhysics) -> float:
        return float(self.worlds.rewards(physics.sim())[0])

    def get_termination(self, physics: WorldsPhysics) -> float | None:
        return 0.0 if self.worlds is not None and not self.worlds.running()[0] else None

    def outcome(self, physics: WorldsPhysics) -> dict[str, Any]:
        """Returns {"success", "reason", metrics...} of the episode so far.

        An episode still running when its control steps have used up the time limit ends as
        "timeout" (counted in steps: an episode's physics may stop at its ending event).
        """
        result = self._attach(physics).outcome(0)
        elapsed = self._steps * self._control_timestep
        if result["reason"] == "running" and elapsed >= self._time_limit - _TIME_TOLERANCE:
            result["reason"] = "timeout"
        return result


def fresh_observation(arrays: Mapping[str, np.ndarray]) -> collections.OrderedDict:
    """Returns the first world of per-world arrays as an OrderedDict of fresh arrays.

    Vectors become float64 (dm_control's convention); images (two or more axes per world)
    keep their dtype (depth float32, RGB uint8).
    """
    return collections.OrderedDict(
        (name, np.array(value[0]) if value.ndim >= 3 else np.array(value[0], dtype=np.float64))
        for name, value in arrays.items()
    )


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

    def close(self) -> None:
        """Frees the physics with its renderers (GL contexts); closing again does nothing.

        dm_env's close is a no-op and dm_control's Environment does not override it, so the
        renderers of an image task would otherwise live until the garbage collector met them.
        """
        if not getattr(self, "_closed", False):
            self._closed = True
            self.physics.free()


# -- Declarations. ------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Variant:
    """One task of a domain, declared once: its settings and the facts the registry serves.

    config: the domain's Config with this task's settings and its kwargs' defaults.
    baseline: the classical controller (a policy class with `name`, `reset`, `__call__`).
    summary: one line on what the task is. exclude: Config kwargs this task does not take.
    trajectory: (observation key, element) reports plot, when not the domain's.
    target: what a shipped policy of this task must reach on its card's episodes.
    """

    name: str
    config: Any
    baseline: type
    summary: str
    exclude: tuple[str, ...] = ()
    trajectory: tuple[str, int] | None = None
    target: Mapping[str, Any] | None = None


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

"""The domain contract: what a domain declares and provides, and the one physics-step loop.

A domain is a package `mjland.tasks.<domain>` with a `DOMAIN` (a `declarations.Domain`): its
Config (every task keyword argument declared once, as a dataclass field: mjland.tasks.options),
its `Worlds` (the task logic over arrays with a leading world axis N), its Physics, its
compiled model and one `Variant` per task. The dm_control task (mjland.tasks.single_world)
runs one world of that logic; the batched worlds (mjland.envs.worlds) run N worlds of the very
same methods, through the same `physics_steps` loop, so world i of a batch seeded S replays
the dm_control env seeded S + i bit for bit.

One control step, in the order the methods run (both runners):

    before_control_step(sim, action)       actions -> commands held for the control step
    repeat for each physics step (physics_steps):
        before_physics_step(sim)           servo references, inner loops, from the state now
        [engine]  before_velocity_stage(sim) where the engine computes velocity-dependent
                  forces (MuJoCo's fluid model reads opt.wind there), then integrates
        after_physics_step(sim, before, t)  contacts and events, with the state before it
    after_control_step(sim)                classify episode ends (reason, metrics)
    reward(sim), observe(sim)              what the agent gets

and at an episode start `draw_world(random)` (the domain's `draw_episode`, then its randomised
dynamics and sensor biases) then `start_worlds(sim, ids, starts)` (the dynamics written into
the models, the domain's `reset_worlds`, fresh sensors). What the worlds observe passes through
their sensors (mjland.tasks.sensing) and their actions through the actuators' delay line.
"""

from __future__ import annotations

import abc
import functools
from collections.abc import Callable, Iterable, Mapping
from typing import Any, ClassVar

import mujoco
import numpy as np
from dm_env import specs

from mjland.render import Renderer
from mjland.tasks import actions, dynamics, sensing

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


def reason_table(names: Iterable[str]) -> np.ndarray:
    """Returns a lookup table over REASONS, True at `names`: `table[reason]` is whether each
    world's reason (indices into REASONS) is one of them, in one indexing step."""
    names = set(names)
    unknown = names - set(REASONS)
    if unknown:
        raise ValueError(f"unknown episode reasons {sorted(unknown)}")
    return np.array([reason in names for reason in REASONS])


SUCCESS_TABLE = reason_table(SUCCESS_REASONS)
TIME_TOLERANCE = 1e-9  # (s) an episode at its time limit within this has reached it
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
        self._splits: list[tuple[np.ndarray, dict[str, np.ndarray]]] = []  # newest last

    def split(self, sensordata: np.ndarray) -> dict[str, np.ndarray]:
        """Returns {name: array (N, dim)} views of a (N, nsensordata) array (do not modify the
        dict).

        The views of the two arrays last split are kept and handed out again for the same
        array object: the runners' sensordata is one persistent array that every step rewrites
        in place, which its views follow, and the task logic splits it several times a step
        (with now and then a snapshot between).
        """
        for array, views in self._splits:
            if array is sensordata:
                return views
        views = {name: sensordata[:, index] for name, index in self.slices.items()}
        self._splits = [*self._splits[-1:], (sensordata, views)]
        return views


def columns(indices: Any) -> slice | np.ndarray:
    """Returns sensordata (or any) column indices as a slice when they are consecutive, so that
    reading them takes a view instead of gathering a copy; as they are otherwise."""
    indices = np.asarray(indices, dtype=np.int64)
    if indices.size and np.array_equal(indices, np.arange(indices[0], indices[0] + indices.size)):
        return slice(int(indices[0]), int(indices[0]) + indices.size)
    return indices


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
    # what describes an episode (its draw, a state at its end): per episode, not summarized
    context_names: ClassVar[tuple[str, ...]] = ()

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
        # Fidelity: the task kwargs `dynamics`, `sensing`, `latency_steps`, `action_delay_steps`
        # over what the domain declares (dynamics_parameters, sensor_channels, sensing_presets).
        self.dynamics = dynamics.Dynamics(
            self.dynamics_parameters(), getattr(config, "dynamics", "nominal"), model, num_worlds
        )
        self.sensing = sensing.Sensing(
            self.sensor_channels(),
            self.sensing_presets().get(getattr(config, "sensing", "ideal"), {}),
            getattr(config, "latency_steps", 0),
            num_worlds,
        )
        delay = getattr(config, "action_delay_steps", 0)
        self.action_delay = sensing.ActionDelay(delay, num_worlds)

    @property
    def control_timestep(self) -> float:
        """The runner's control step (s), which the sensors' timing counts in; the runner sets
        it before any episode or observation."""
        return self.sensing.control_timestep

    @control_timestep.setter
    def control_timestep(self, seconds: float) -> None:
        self.sensing.control_timestep = float(seconds)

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

    @functools.cached_property
    def action_contract(self) -> specs.Array:
        """One world's action spec, built once: every control step checks its actions
        against it (begin_control_step), and the spec depends on the task's kwargs alone."""
        return self.action_spec()

    def observation_spec(self) -> Mapping[str, specs.Array] | None:
        """Returns one world's observation specs, or None to infer them from an observation."""
        return None

    def before_render(self, model: Any, data: Any, world: int = 0) -> None:
        """Poses world `world`'s moving scenery (a sea) in `data` for a rendered frame, writing
        only what the next physics step recomputes (geom poses). Nothing by default."""
        return None

    def dynamics_parameters(self) -> tuple[dynamics.Parameter, ...]:
        """Returns the physical parameters the task's episodes can vary (none by default)."""
        return ()

    def sensor_channels(self) -> tuple[sensing.Channel, ...]:
        """Returns the sensors behind the task's observation that presets degrade (none)."""
        return ()

    def sensing_presets(self) -> Mapping[str, Mapping[str, sensing.Degradation]]:
        """Returns the `sensing` presets: {name: {channel: Degradation}} ("ideal": none)."""
        return {"ideal": {}}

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

    # -- Episodes, as the runners start them. -----------------------------------------------

    def draw_world(self, random: Any) -> tuple[Any, Any, Any]:
        """Returns everything random about one world's next episode: the domain's draw, then
        its physical parameters and sensor biases (nothing drawn for nominal and ideal)."""
        return self.draw_episode(random), self.dynamics.draw(random), self.sensing.draw(random)

    def start_worlds(self, sim: SimArrays, ids: np.ndarray, starts: list[tuple]) -> None:
        """Starts episodes in worlds `ids` from `draw_world`'s draws (before the forward)."""
        if not np.isfinite(self.control_timestep) and self.sensing.active:
            raise RuntimeError("the runner must set Worlds.control_timestep before an episode")
        self.dynamics.apply(sim, ids, [start[1] for start in starts])
        self.reset_worlds(sim, ids, [start[0] for start in starts])
        self.sensing.start(ids, [start[2] for start in starts])
        self.action_delay.start(ids)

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
        if self.sensing.active:
            every = np.arange(self.num_worlds) if ids is None else np.asarray(ids)
            arrays = self.sensing.apply(arrays, every, self.randoms)
        diverged = self.diverged if ids is None else self.diverged[ids]
        if diverged.any():
            arrays = {
                name: np.where(actions.world_rows(diverged, value), 0, value)
                for name, value in arrays.items()
            }
        return arrays

    def rewards(self, sim: SimArrays) -> np.ndarray:
        """Returns every world's reward (N,) as a learner gets it: 0 where it diverged."""
        reward = self.reward(sim)
        return np.where(self.diverged, 0.0, reward) if self.diverged.any() else reward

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
    """Checks every world's action against the action contract, then hands them to the domain
    through the actuators' delay line (`action_delay_steps`).

    Worlds whose action is not finite end as "physics_diverged" (check_actions).
    """
    checked, bad = actions.check_actions(worlds.action_contract, action, worlds.num_worlds)
    if bad.any():
        worlds.diverge(bad)
    worlds.before_control_step(sim, worlds.action_delay.delay(checked))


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
        ids = None
        if stepping is not None or worlds.diverged.any():
            live = ~worlds.diverged if stepping is None else stepping & ~worlds.diverged
            if not live.all():
                if not live.any():
                    break  # every world is frozen: its episode ended inside this control step
                ids = np.flatnonzero(live)
        worlds.before_physics_step(sim)
        before, time_before = sim.sensordata.copy(), sim.time().copy()
        advance(ids)
        now = sim.unstable()
        rose = now > warnings
        if rose.any():
            worlds.diverge(rose)
        warnings = now
        worlds.after_physics_step(sim, before, time_before)
        if after is not None:
            after()

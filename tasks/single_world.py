"""The dm_control side: one world of a domain's Worlds as a dm_control Physics, Task and
Environment.

`WorldsPhysics` steps its one world through mjland.tasks.base.physics_steps, the loop the
batched env runs for N worlds; `WorldsTask` hands dm_control the observations, rewards and
terminations of that world; `Environment` is dm_control's, with terminal steps kept terminal
and a `close()` that frees the renderers.
"""

from __future__ import annotations

import collections
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np
from dm_control.mujoco import engine
from dm_control.rl import control
from dm_control.suite import base as suite_base
from dm_env import specs

from mjland.render import Renderer
from mjland.tasks.base import (
    TIME_TOLERANCE,
    UNSTABLE,
    SensorLayout,
    SimArrays,
    Worlds,
    begin_control_step,
    physics_steps,
)

if TYPE_CHECKING:  # annotations only: the declarations import this module
    from mjland.tasks.declarations import Domain, Variant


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
            # Like the views, the callables read this physics' one MjData (held since built).
            raw = data.ptr
            warnings = raw.warning.number  # (mjNWARNING,) counts, a view of the data
            self._sim = SimArrays(
                data.qpos[None],
                data.qvel[None],
                data.act[None],
                data.ctrl[None],
                data.sensordata[None],
                lambda: np.array([raw.time]),
                model.opt.wind[None],
                data.mocap_pos[None],
                data.mocap_quat[None],
                lambda: np.array([raw.ncon]),
                lambda name: getattr(self.model.ptr, name)[None],
                lambda i: (self.model.ptr, self.data.ptr),
                self.renderer,
                lambda: np.add.reduce(warnings[UNSTABLE], keepdims=True),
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
            self.worlds.control_timestep = self._control_timestep
        return self.worlds

    def initialize_episode(self, physics: WorldsPhysics) -> None:
        worlds = self._attach(physics)
        start = worlds.draw_world(self.random)
        worlds.randoms[0] = self.random  # noise drawn during the episode continues this RNG
        worlds.start_worlds(physics.sim(), np.array([0]), [start])
        self._steps = 0

    def before_step(self, action: Any, physics: WorldsPhysics) -> None:
        begin_control_step(self.worlds, physics.sim(), np.asarray(action)[None])

    def after_step(self, physics: WorldsPhysics) -> None:
        self.worlds.after_control_step(physics.sim())
        self._steps += 1

    def action_spec(self, physics: WorldsPhysics) -> specs.Array:
        return self._attach(physics).action_contract

    def observation_spec(self, physics: WorldsPhysics) -> collections.OrderedDict:
        worlds = self._attach(physics)
        declared = worlds.observation_spec()
        if declared is None:
            return super().observation_spec(physics)
        return collections.OrderedDict(worlds.sensing.extend_spec(declared))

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
        if result["reason"] == "running" and elapsed >= self._time_limit - TIME_TOLERANCE:
            result["reason"] = "timeout"
        return result


def fresh_observation(arrays: Mapping[str, np.ndarray], world: int = 0) -> collections.OrderedDict:
    """Returns one world (the first by default) of per-world arrays as an OrderedDict of fresh
    arrays, as the dm_control env gives it.

    Vectors become float64 (dm_control's convention); images (two or more axes per world)
    keep their dtype (depth float32, RGB uint8).
    """
    return collections.OrderedDict(
        (
            name,
            np.array(value[world]) if value.ndim >= 3 else np.array(value[world], dtype=np.float64),
        )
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

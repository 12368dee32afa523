"""N worlds of a task in one engine batch, stepped through the task's own Worlds logic (numpy).

WorldBatch runs the worlds over arrays bound to one `mujoco.batch.Batch` (or MuJoCo Warp's,
mjland.envs.warp_batch) through the same physics-step loop as a dm_control env of the task
(mjland.tasks.base.physics_steps): observations, rewards, touchdown and outcome come from the
same code as `mjland.load`. It needs no torch: the TorchRL env (mjland.envs.batch.BatchedEnv)
and the Gymnasium vector env (mjland.envs.gymnasium_env) both drive it, and a Gymnasium user's
process does not load torch for it.

    worlds = WorldBatch("ship_landing", "vertical", num_worlds=256, seed=0)
    worlds.reset(np.arange(256))
    reward, terminated, truncated = worlds.step(actions)
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import mujoco
import mujoco.batch
import numpy as np

from mjland import tasks
from mjland.envs import warp_batch
from mjland.render import Renderer
from mjland.tasks import base

_ACTUATION = int(mujoco.mjtDisableBit.mjDSBL_ACTUATION)
# Engines: MuJoCo's C engine through mujoco.batch, or MuJoCo Warp (the `gpu` extra).
BACKENDS = ("mujoco", "warp")


class WorldBatch:
    """N worlds of a task in one mujoco.batch, stepped through the task's Worlds logic (numpy).

    The engine behind BatchedEnv (TorchRL) and mjland.envs.gymnasium_env.MjlandVectorEnv
    (Gymnasium). World i draws its episodes from `RandomState(seed + i)` across resets.
    """

    def __init__(
        self,
        domain: str,
        task: str,
        num_worlds: int,
        seed: int = 0,
        task_kwargs: Mapping[str, Any] | None = None,
        environment_kwargs: Mapping[str, Any] | None = None,
        threads: int = 0,
        backend: str = "mujoco",
        backend_device: str | None = None,
    ) -> None:
        if backend not in BACKENDS:
            raise tasks.TaskError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
        if isinstance(num_worlds, bool) or not isinstance(num_worlds, int | np.integer):
            raise tasks.TaskError(f"num_envs must be an integer >= 1, got {num_worlds!r}")
        if num_worlds < 1:
            raise tasks.TaskError(f"num_envs must be >= 1, got {num_worlds}")
        kwargs = {**(task_kwargs or {}), "random": seed}
        # A dm_control env of the task supplies the compiled model, the specs and the limits.
        reference = tasks.load(domain, task, kwargs, environment_kwargs)
        self.task = reference.task
        self.num_worlds = num_worlds
        self.control_timestep = float(reference.control_timestep())
        self.observation_spec = reference.observation_spec()
        self.action_spec = reference.action_spec()
        model = mujoco.MjModel.__copy__(reference.physics.model.ptr)
        reference.close()
        self.substeps = round(self.control_timestep / model.opt.timestep)
        # dm_control's own rule (steps >= time_limit / control_timestep, in floats).
        self.step_limit = self.task.time_limit / self.control_timestep
        self.backend = backend
        if backend == "warp":  # MuJoCo Warp behind the same calls (mjland.envs.warp_batch)
            device = backend_device or "cpu"
            self.batch = warp_batch.WarpBatch(model, num_worlds, device)
        else:
            self.batch = mujoco.batch.Batch(
                model, nsim=num_worlds, nthread=threads, persistent=True
            )
        self._disable_flags = self.batch.expand("opt.disableflags")
        time, ncon = self.batch.bind("time"), self.batch.bind("ncon")
        warnings = self.batch.warning  # (N, mjNWARNING, 2): last info, count
        self._model_fields: dict[str, np.ndarray] = {}
        self._world: tuple[mujoco.MjModel, mujoco.MjData] | None = None
        self._renderers: dict[tuple[int, int], Renderer] = {}
        self.sim = base.SimArrays(
            self.batch.bind("qpos"),
            self.batch.bind("qvel"),
            self.batch.bind("act"),
            self.batch.bind("ctrl"),
            self.batch.bind("sensordata"),
            lambda: time,
            self.batch.expand("opt.wind"),
            self.batch.bind("mocap_pos"),
            self.batch.bind("mocap_quat"),
            lambda: ncon,
            self._model_field,
            self.world,
            self.renderer,
            lambda: np.add.reduce(warnings[:, base.UNSTABLE, 1], axis=1),
        )
        self.worlds = self.task.domain.worlds(self.task.config, model, num_worlds)
        self.worlds.control_timestep = self.control_timestep
        self.outcome_names = (*self.worlds.metric_names, *self.worlds.context_names)
        self.steps = np.zeros(num_worlds, dtype=np.int64)
        self._started = np.zeros(num_worlds, dtype=bool)  # worlds reset at least once
        # The last observation, and which worlds changed since (a step: all; a reset: its ids).
        self._observed: dict[str, np.ndarray] | None = None
        self._stale = np.ones(num_worlds, dtype=bool)
        self.seed(seed)

    def _model_field(self, name: str) -> np.ndarray:
        # Per-world values of a model field, expanded on first use. The fields the tasks write
        # (intercept: static bodies' body_pos / body_quat, a camera's cam_pos) take effect
        # without set_const(), as with dm_control, which does not run mj_setConst either.
        if name not in self._model_fields:
            self._model_fields[name] = self.batch.expand(name)
        return self._model_fields[name]

    def world(self, index: int) -> tuple[mujoco.MjModel, mujoco.MjData]:
        """Returns world `index`'s (MjModel, MjData), materialized into one cached pair.

        The pair is rewritten by the next call: use it (render, cast rays) before asking for
        another world.
        """
        batch = self.batch
        if self._world is None:
            self._world = (batch.get_model(index), batch.get_data(index))
        else:
            batch.get_model(index, self._world[0])
            batch.get_data(index, self._world[1])
        return self._world

    def renderer(self, height: int, width: int) -> Renderer:
        """Returns the batch's renderer of that image size over the model `world` returns."""
        key = (int(height), int(width))
        if key not in self._renderers:
            model = self._world[0] if self._world is not None else self.world(0)[0]
            self._renderers[key] = Renderer(model, *key)
        return self._renderers[key]

    def close(self) -> None:
        """Closes the renderers (their GL contexts); calling it again is harmless."""
        for renderer in self._renderers.values():
            renderer.close()
        self._renderers.clear()

    def seed(self, seed: int) -> None:
        """Reseeds world i with RandomState(seed + i); takes effect at its next reset."""
        self._randoms = [np.random.RandomState(seed + i) for i in range(self.num_worlds)]

    def reset(self, ids: np.ndarray) -> None:
        """Starts new episodes in worlds `ids`, as dm_control's reset does for one."""
        batch = self.batch
        batch.reset(ids, stage=mujoco.mjtStage.mjSTAGE_NONE)
        starts = [self.worlds.draw_world(self._randoms[i]) for i in ids]
        for i in ids:
            self.worlds.randoms[i] = self._randoms[i]
        self.worlds.start_worlds(self.sim, ids, starts)
        # dm_control computes the first observation with actuation disabled: do the same.
        self._disable_flags[ids] = self._disable_flags[ids].astype(int) | _ACTUATION
        batch.forward(ids)
        self._disable_flags[ids] = self._disable_flags[ids].astype(int) & ~_ACTUATION
        self.steps[ids] = 0
        self._started[ids] = True
        self._stale[ids] = True

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Advances every world one control step; returns (reward, terminated, truncated) (N,)."""
        batch, sim, worlds = self.batch, self.sim, self.worlds
        if not self._started.all():
            missing = np.flatnonzero(~self._started).tolist()
            raise RuntimeError(f"call reset() before step(): worlds {missing} have no episode yet")

        def advance(ids: np.ndarray | None) -> None:
            worlds.before_velocity_stage(sim)  # the batch's step computes the forces from here
            try:
                batch.step(ids, nstep=1, stage=mujoco.mjtStage.mjSTAGE_VEL)
            except mujoco.batch.SimulationError:  # a world MuJoCo could not step has diverged
                worlds.diverge(batch.status != 0)

        base.begin_control_step(worlds, sim, actions)
        base.physics_steps(worlds, sim, advance, self.substeps)
        worlds.after_control_step(sim)
        self.steps += 1
        self._stale[:] = True
        terminated = ~worlds.running()
        truncated = (self.steps >= self.step_limit) & ~terminated
        # float64 as the specs say (Warp's float32 state can make float32 arithmetic)
        return np.asarray(worlds.rewards(sim), dtype=np.float64), terminated, truncated

    def observation(self, worlds: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """Returns every world's observation (fresh arrays: the batch's buffers get reused).

        Only the worlds that changed since the last call (through `step` or `reset`) are
        observed again: after a partial reset, just the reset ones (`Worlds.observe_worlds`),
        so each state is observed once and a world's renders and detector noise follow its
        dm_control env's. `worlds` (indices) observes those alone: the others keep their last
        values and stay due (an evaluation passes the worlds whose episode still runs, which
        spares the renders of the finished ones).
        """
        stale = self._stale.copy()
        if worlds is not None:
            stale &= np.isin(np.arange(self.num_worlds), worlds)
        if self._observed is None:  # the first call observes every world
            observed = self.worlds.observations(self.sim)
            self._observed = self._fresh(observed)
            stale[:] = True
        elif stale.all():
            observed = self.worlds.observations(self.sim)
            self._observed = self._fresh(observed)
        elif stale.any():
            ids = np.flatnonzero(stale)
            for name, value in self.worlds.observations(self.sim, ids).items():
                self._observed[name][ids] = value
        self._stale[stale] = False
        return {name: value.copy() for name, value in self._observed.items()}

    def _fresh(self, observed: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Returns copies of observation arrays in their specs' dtypes (Warp's float32 sensors
        can leave a view of them float32)."""
        specs = self.observation_spec
        return {name: np.array(value, dtype=specs[name].dtype) for name, value in observed.items()}

    def outcome(self, truncated: np.ndarray) -> dict[str, np.ndarray]:
        """Returns success, reason (indices into REASONS, "timeout" where truncated), metrics."""
        reason = self.worlds.reason.copy()
        reason[truncated] = base.REASON_INDEX["timeout"]
        success = base.SUCCESS_TABLE[reason]
        values = {name: self.worlds.values[name].copy() for name in self.outcome_names}
        return {"success": success, "reason": reason, **values}


__all__ = ["BACKENDS", "WorldBatch"]

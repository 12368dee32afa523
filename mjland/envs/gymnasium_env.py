"""Gymnasium adapter: every mjland task as `mjland/<Domain><Task>-v0`, over its dm_control env."""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from dm_env import specs
from gymnasium import spaces
from gymnasium.vector.utils import batch_space

from mjland import tasks
from mjland.envs.worlds import WorldBatch
from mjland.render import Renderer

_NAMESPACE = "mjland"


def gym_id(domain: str, task: str) -> str:
    """Returns the Gymnasium id of a task, e.g. mjland/RocketGimbal3d-v0 for rocket/gimbal_3d."""

    def camel(name: str) -> str:
        return "".join(part[:1].upper() + part[1:] for part in name.split("_"))

    return f"{_NAMESPACE}/{camel(domain)}{camel(task)}-v0"


def _space(spec: Any) -> spaces.Space:
    if isinstance(spec, specs.DiscreteArray):
        return spaces.Discrete(spec.num_values)
    if isinstance(spec, specs.BoundedArray):
        low = np.broadcast_to(spec.minimum, spec.shape).astype(np.float32)
        high = np.broadcast_to(spec.maximum, spec.shape).astype(np.float32)
        return spaces.Box(low, high, shape=spec.shape, dtype=np.float32)
    if spec.dtype == np.uint8:
        return spaces.Box(0, 255, shape=spec.shape, dtype=np.uint8)
    return spaces.Box(-np.inf, np.inf, shape=spec.shape, dtype=spec.dtype)


class MjlandEnv(gymnasium.Env):
    """A dm_control mjland task behind Gymnasium's API.

    Observations are a Dict space with the task's keys; `terminated` means a true terminal
    (landed, crashed, ...), `truncated` the time limit. The final step's info carries
    `outcome` (the task's outcome dict) and `is_success`. `time_limit` and `control_timestep`
    (s) go to the dm_control Environment; a longer control step (a whole multiple of the
    task's) runs more physics steps per action, as training recipes do with
    `env.environment_kwargs`.
    """

    metadata = {"render_modes": ["rgb_array", "depth_array"], "render_fps": 50}

    def __init__(
        self,
        domain: str,
        task: str,
        render_mode: str | None = None,
        camera: str | None = None,
        width: int = 640,
        height: int = 480,
        time_limit: float | None = None,
        control_timestep: float | None = None,
        **task_kwargs: Any,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            modes = ", ".join(self.metadata["render_modes"])
            raise tasks.TaskError(f"unknown render_mode {render_mode!r}; known: {modes}")
        given = {"time_limit": time_limit, "control_timestep": control_timestep}
        environment_kwargs = {k: v for k, v in given.items() if v is not None}
        self._env = tasks.load(domain, task, task_kwargs, environment_kwargs)
        self.observation_space = spaces.Dict(
            {name: _space(spec) for name, spec in self._env.observation_spec().items()}
        )
        self.action_space = _space(self._env.action_spec())
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self._env.control_timestep())}
        self._camera, self._size = camera or self._env.task.video_camera, (height, width)
        self._renderer = None

    @property
    def dm_env(self) -> Any:
        """Returns the wrapped dm_control environment."""
        return self._env

    def _observation(self, observation: dict) -> dict:
        return {
            name: np.asarray(value, dtype=self.observation_space[name].dtype)
            for name, value in observation.items()
        }

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict, dict]:
        super().reset(seed=seed)
        if seed is not None:
            # dm_control draws every episode from task.random: reseeding it reseeds the task.
            self._env.task._random = np.random.RandomState(seed)
        time_step = self._env.reset()
        return self._observation(time_step.observation), {}

    def step(self, action: Any) -> tuple[dict, float, bool, bool, dict]:
        time_step = self._env.step(np.asarray(action))
        terminated = time_step.last() and time_step.discount == 0.0
        truncated = time_step.last() and not terminated
        info: dict[str, Any] = {}
        if time_step.last():
            outcome = self._env.task.outcome(self._env.physics)
            info = {"outcome": outcome, "is_success": bool(outcome["success"])}
        # dm_control restarts after LAST; stepping on (Gymnasium leaves that undefined) gives 0.
        reward = 0.0 if time_step.reward is None else float(time_step.reward)
        return self._observation(time_step.observation), reward, terminated, truncated, info

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            return None
        if self._renderer is None:
            self._renderer = Renderer(self._env.physics, *self._size)
        if self.render_mode == "depth_array":
            return self._renderer.depth(self._env.physics, self._camera)
        return self._renderer.rgb(self._env.physics, self._camera)

    def close(self) -> None:
        """Closes the render() renderer and the dm_control env (its physics and renderers)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        self._env.close()


class MjlandVectorEnv(gymnasium.vector.VectorEnv):
    """N worlds of a task in one mujoco.batch, behind Gymnasium's VectorEnv API.

    `gymnasium.make_vec("mjland/ShipLandingVertical-v0", num_envs=N,
    vectorization_mode="vector_entry_point")` builds it. Worlds autoreset in the same step
    (metadata["autoreset_mode"] is SAME_STEP): a finished world's returned observation is its
    new episode's first; info["final_obs"] holds every world's terminal observation (valid
    where info["_final_obs"]), info["outcome"] the outcome arrays (success, reason index into
    mjland.tasks.base.REASONS, metrics) and info["is_success"] whether it landed / caught.
    `reset(seed=S)` seeds world i with S + i. Observations are float64 like the single env's.
    """

    metadata = {"autoreset_mode": gymnasium.vector.AutoresetMode.SAME_STEP}

    def __init__(
        self,
        domain: str,
        task: str,
        num_envs: int,
        time_limit: float | None = None,
        threads: int = 0,
        **task_kwargs: Any,
    ) -> None:
        environment_kwargs = {} if time_limit is None else {"time_limit": time_limit}
        self.core = WorldBatch(
            domain, task, num_envs, 0, task_kwargs, environment_kwargs, threads=threads
        )
        self.num_envs = num_envs
        self.single_observation_space = spaces.Dict(
            {name: _space(spec) for name, spec in self.core.observation_spec.items()}
        )
        self.single_action_space = _space(self.core.action_spec)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.core.control_timestep)}

    def _observation(self) -> dict[str, np.ndarray]:
        observation = self.core.observation()
        return {
            name: value.astype(self.single_observation_space[name].dtype, copy=False)
            for name, value in observation.items()
        }

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict, dict]:
        if seed is not None:
            self.core.seed(int(seed))
        self.core.reset(np.arange(self.num_envs))
        return self._observation(), {}

    def step(self, actions: Any) -> tuple[dict, np.ndarray, np.ndarray, np.ndarray, dict]:
        reward, terminated, truncated = self.core.step(np.asarray(actions))
        observation = self._observation()
        info: dict[str, Any] = {}
        done = terminated | truncated
        if done.any():
            outcome = self.core.outcome(truncated)
            info = {
                "final_obs": observation,
                "_final_obs": done,
                "outcome": outcome,
                "is_success": outcome["success"] & done,
            }
            self.core.reset(np.flatnonzero(done))
            observation = self._observation()
        return observation, reward, terminated, truncated, info

    def close_extras(self, **kwargs: Any) -> None:
        """Closes the worlds' renderers (GL contexts)."""
        self.core.close()


def register_all() -> None:
    """Registers a Gymnasium id for every task in mjland's registry (idempotent)."""
    for domain, task in tasks.ALL_TASKS:
        name = gym_id(domain, task)
        if name not in gymnasium.registry:
            gymnasium.register(
                id=name,
                entry_point="mjland.envs.gymnasium_env:MjlandEnv",
                vector_entry_point="mjland.envs.gymnasium_env:MjlandVectorEnv",
                kwargs={"domain": domain, "task": task},
            )

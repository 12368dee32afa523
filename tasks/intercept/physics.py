"""intercept: the dm_control Physics (accessors the pursuit reads), the Task and the scene."""

from __future__ import annotations

import functools
from typing import Any

import mujoco
import numpy as np

from mjland.models import scene_path
from mjland.sim import rotations
from mjland.tasks import single_world
from mjland.tasks.intercept import flight, sensing
from mjland.tasks.intercept.arena import EpisodeDraw
from mjland.tasks.intercept.config import CAMERA, WIDE_CAMERA, WIDE_SIZE, Config
from mjland.tasks.intercept.video import VideoDirector
from mjland.tasks.intercept.worlds import Indices, InterceptWorlds


class Physics(single_world.WorldsPhysics):
    """Intercept physics: one world of InterceptWorlds, with the accessors the pursuit reads.

    It owns one `mjland.render.Renderer` per image size (single_world.WorldsPhysics), closed by
    `free()`: evaluation, the CLI and tests free their physics.
    """

    worlds: InterceptWorlds | None = None

    @property
    def index(self) -> Indices:
        """Returns the resolved model addresses of the task's worlds."""
        return self.worlds.index

    def pursuer_position(self) -> np.ndarray:
        """Returns the pursuer's centre of mass (3,) in m, world frame."""
        return self.data.sensordata[self.index.position].copy()

    def pursuer_heading(self) -> float:
        """Returns the pursuer's yaw in rad (its heading frame's x axis from world +x)."""
        return float(rotations.yaw(self.data.sensordata[None, self.index.orientation])[0])

    def target_position(self) -> np.ndarray:
        """Returns the target drone's centre (3,) in m, world frame."""
        return self.worlds.target_position[0].copy()

    def target_velocity(self) -> np.ndarray:
        """Returns the target drone's velocity (3,) in m/s during the current action."""
        return self.worlds.target_velocity[0].copy()

    def commanded_heading(self) -> float:
        """Returns the heading the actions steer, in rad (the frame of `forward`)."""
        return float(self.worlds.reference.heading[0])

    def settle_position(self) -> np.ndarray:
        """Returns where the pursuer comes to rest (3,) in m if the commands stopped now."""
        return flight.settle_position(self.worlds.reference)[0]

    def distance_to_target(self) -> float:
        """Returns the pursuer-target distance in m."""
        return float(np.linalg.norm(self.target_position() - self.pursuer_position()))

    def obstacle_ranges(self, directions: np.ndarray) -> np.ndarray:
        """Returns what rays (R, 3) from the pursuer hit within RAY_RANGE (R,), -1 for nothing.

        Rays see geom group 0 (arena, obstacles, target), not the pursuer or the geofence.
        """
        return sensing.obstacle_ranges(
            self.model.ptr,
            self.data.ptr,
            self.pursuer_position(),
            directions,
            self.index.pursuer_body,
        )


class InterceptTask(single_world.WorldsTask):
    """Catch the target drone: come within 1 m of it without touching anything or leaving."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._director = VideoDirector()

    @property
    def draw(self) -> EpisodeDraw | None:
        """Returns the current episode's draw (spawns, patrol, obstacle layout)."""
        return None if self.worlds is None else self.worlds.draws[0]

    @property
    def steps(self) -> int:
        """Returns how many actions the current episode has taken."""
        return 0 if self.worlds is None else int(self.worlds.steps[0])

    def video_frame(self, physics: Physics, height: int = 360, width: int = 480) -> np.ndarray:
        """Returns a video frame: follow camera | onboard RGB with overlays | the agent's image.

        The middle panel marks the detection box (outline) and the geofence grid on the
        onboard colour image; the right one is the depth image the agent observes (in `state`,
        which observes none, the 84x84 one it would see), noise-free, scaled up.
        """
        return self._director.frame(physics, self, height, width)


@functools.cache
def _compiled() -> mujoco.MjModel:
    spec = mujoco.MjSpec.from_file(str(scene_path("intercept")))
    square = spec.camera(CAMERA)
    # 90 deg horizontal at 16:9, AirSim's default FOV for its 256x144 captures.
    fovy = np.degrees(2.0 * np.arctan(np.tan(np.radians(45.0)) * WIDE_SIZE[0] / WIDE_SIZE[1]))
    spec.body("quadrotor").add_camera(
        name=WIDE_CAMERA, pos=square.pos, xyaxes=square.alt.xyaxes, fovy=fovy
    )
    return spec.compile()


def compiled_model(config: Config) -> mujoco.MjModel:
    """Returns the arena scene with the wide onboard camera added (one for every config).

    Cached; callers copy it.
    """
    return _compiled()

"""rocket: the dm_control Physics (accessors the scripted pilots read) and the compiled scene."""

from __future__ import annotations

import functools

import mujoco
import numpy as np

from mjland.models import scene_path
from mjland.tasks import single_world
from mjland.tasks.rocket.config import (
    GEAR_DEPTH,
    PAD_HEIGHT,
    PAD_SPEED,
    START_ALTITUDE,
    START_OFFSET,
    START_VZ,
    TRACK_END,
    Config,
)
from mjland.tasks.rocket.worlds import Indices, RocketWorlds

_THRUSTERS = ("main_engine", "rcs_left", "rcs_right", "rcs_roll")
_FLAME_LENGTH = 0.36  # (m) flame length at full throttle (rocket.xml)


class Physics(single_world.WorldsPhysics):
    """Rocket physics: one world of RocketWorlds, with the accessors the scripted pilots read."""

    worlds: RocketWorlds | None = None

    @property
    def index(self) -> Indices:
        """Returns the resolved model addresses of the task's worlds."""
        return self.worlds.index

    def rocket_mass(self) -> float:
        """Returns the rocket's total mass (airframe and nozzle) in kg."""
        return float(self.named.model.body_subtreemass["rocket"])

    def gravity(self) -> float:
        """Returns the magnitude of gravity in m/s^2."""
        return float(-self.model.opt.gravity[2])

    def max_thrust(self) -> float:
        """Returns the main engine's full thrust in N."""
        return float(self.named.model.actuator_gainprm["main_engine", 0])

    def rcs_thrust(self) -> float:
        """Returns the thrust of one pitch RCS thruster in N."""
        return float(self.named.model.actuator_gainprm["rcs_left", 0])

    def roll_torque(self) -> float:
        """Returns the roll RCS couple at full command in N m (0 where the model has none)."""
        actuator = mujoco.mj_name2id(self.model.ptr, mujoco.mjtObj.mjOBJ_ACTUATOR, "rcs_roll")
        if actuator < 0:
            return 0.0
        return float(
            self.model.actuator_gainprm[actuator, 0] * self.model.actuator_gear[actuator, 5]
        )

    def gimbal_limit(self) -> float:
        """Returns the gimbal's travel either side of centre in rad."""
        return float(self.named.model.jnt_range["gimbal_y", 1])

    def drag_coefficient(self) -> float:
        """Returns the linear drag coefficient in N per m/s of airspeed."""
        return float(self.named.model.actuator_gainprm["drag_x", 0])

    def rcs_lever(self) -> float:
        """Returns the height of the pitch RCS thrusters above the centre of mass in m."""
        return float(self.named.model.site_pos["rcs_left", 2])

    def gimbal_lever(self) -> float:
        """Returns the distance from the centre of mass down to the gimbal pivot in m."""
        return float(-self.named.model.body_pos["nozzle", 2])

    def rocket_inertia(self) -> np.ndarray:
        """Returns the airframe's principal moments of inertia (3,) in kg m^2."""
        return self.named.model.body_inertia["rocket"].copy()

    def track_end(self) -> float:
        """Returns where the pad centre reverses, in m from the track's middle."""
        return TRACK_END

    def wind(self) -> np.ndarray:
        """Returns the horizontal wind (2,) in m/s."""
        return self.worlds.wind.copy()

    def set_commands(self, command: np.ndarray) -> None:
        """Sets the actuators from one world's commands (6,) (see `worlds.commands`)."""
        self.worlds.set_commands(self.sim(), np.asarray(command, float).reshape(1, 6))
        self.show_thrusters()

    def show_thrusters(self) -> None:
        """Shows the plumes while firing and grows the flame with the throttle (visual only)."""
        index, command = self.index, self.worlds.command[0]
        self.model.geom_rgba[index.flames, 3] = index.flame_alpha * command[[0, 3, 4]]
        half = 0.5 * _FLAME_LENGTH * max(command[0], 0.05)
        self.model.geom_size[index.flames[0], 1] = half
        self.model.geom_pos[index.flames[0], 2] = index.nozzle_exit - half


@functools.cache
def _compiled(planar: bool, mass_scale: float, thrust_scale: float) -> mujoco.MjModel:
    spec = mujoco.MjSpec.from_file(str(scene_path("rocket")))
    for name in ("rocket", "nozzle"):
        body = spec.body(name)
        body.mass *= mass_scale
        body.inertia = [value * mass_scale for value in body.inertia]
    for name in _THRUSTERS:
        spec.actuator(name).gainprm[0] *= thrust_scale
    if planar:
        # Planar: x-z motion and pitch only; the out-of-plane gimbal, roll RCS and drag go.
        for name in ("gimbal_x", "rcs_roll", "drag_y"):
            spec.delete(spec.actuator(name))
        for name in ("gimbal_x_angle", "rcs_roll_force"):
            spec.delete(spec.sensor(name))
        spec.delete(spec.joint("gimbal_x"))
        spec.delete(spec.joint("root"))
        rocket = spec.body("rocket")
        rocket.pos = [0.0, 0.0, 0.0]
        rocket.add_joint(name="x", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1.0, 0.0, 0.0])
        rocket.add_joint(name="z", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0.0, 0.0, 1.0])
        rocket.add_joint(name="pitch", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0.0, 1.0, 0.0])
        home = spec.key("home")
        start_z = START_ALTITUDE + GEAR_DEPTH + PAD_HEIGHT
        home.qpos = [START_OFFSET, start_z, 0.0, 0.0, 0.0]  # x, z, pitch, gimbal_y, pad
        home.qvel = [0.0, START_VZ, 0.0, 0.0, PAD_SPEED]
        home.ctrl = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, PAD_SPEED]  # ..., drag x/z, pad drive
    return spec.compile()


def compiled_model(config: Config) -> mujoco.MjModel:
    """Returns the scene compiled for a config: planar or free, its mass and thrust scalings.

    Cached; callers copy it.
    """
    return _compiled(config.planar, float(config.mass_scale), float(config.thrust_scale))

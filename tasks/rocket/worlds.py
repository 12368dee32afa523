"""rocket: the task logic over N worlds (arrays with a leading world axis) and its Worlds.

Observations, rewards, the pad drive, touchdown classification and thruster commands are
functions over (N, ...) arrays; `RocketWorlds` keeps every episode's state (pad direction,
thruster commands, impulse, touchdown, outcome) for N worlds and runs them: the dm_control task
runs one world of it, the batched env N.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import mujoco
import numpy as np
from dm_env import specs

from mjland.sim import rotations
from mjland.tasks import base, shaping
from mjland.tasks.rocket import config as rocket_config
from mjland.tasks.rocket import fidelity
from mjland.tasks.rocket.config import (
    BOUNDS_HALF_WIDTH,
    BOUNDS_TOP,
    GEAR_DEPTH,
    GIMBAL_LIMIT,
    TRACK_END,
    Config,
    EpisodeDraw,
)

# Touchdown limits (the paper's success test plus a tilt limit; docs/domains.md).
_LANDING_VZ = 1.2  # (m/s) |vertical velocity relative to the pad|
_LANDING_VX = 0.8  # (m/s) |horizontal velocity relative to the pad|
_LANDING_ERROR = 0.5  # (m) horizontal distance from the pad centre
_LANDING_TILT = 10.0  # (deg) between the body axis and the vertical

# Rewards: the paper's Eq. 4.
_LANDED_BONUS = 500.0  # (-) delta on landing
_CRASH_PENALTY = 200.0  # (-) subtracted on a crash or leaving the box
_ERROR_WEIGHT = 1.0  # (1/m) per metre from the pad centre, per step
_VX_WEIGHT = 0.3  # (1/(m/s)) per m/s of horizontal speed
_VY_WEIGHT = 0.5  # (1/(m/s)) per m/s of vertical speed
_ALTITUDE_WEIGHT = 0.1  # (1/m) per metre of altitude
_STEP_PENALTY = 0.05  # (-) per step
_FAILED = base.reason_table(("crashed", "out_of_bounds"))  # endings Eq. 4 penalises
# reward=eq3, the paper's Eq. 3: Eq. 4 plus distance, velocity and stability terms
_EQ3_DISTANCE_WEIGHT = 0.05  # (1/m) per metre of |x - x_t| + |y|
_EQ3_SPEED_WEIGHT = 0.1  # (1/(m/s)) per m/s of |vx| + |vy|
_EQ3_UPRIGHT_WEIGHT = 0.5  # (-) times 1 - (|theta| + |omega|), theta in rad, omega in rad/s
# `potential`: terminal +-1 and potential-based shaping (docs/domains.md). Phi weighs the
# altitude, the distance to the pad, the descent speed's error from a glide profile, the
# horizontal speed relative to the pad and the tilt, each over the scale at which it matters.
_POTENTIAL_SCALES = {"altitude": 15.0, "error": 3.0, "descent": 2.0, "drift": 1.0, "tilt": 20.0}
_POTENTIAL_WEIGHTS = {"altitude": 0.25, "error": 0.25, "descent": 0.2, "drift": 0.15, "tilt": 0.15}
_PROFILE_TOUCHDOWN = 0.6  # (m/s) the glide profile's descent speed at the pad
_PROFILE_SLOPE = 0.3  # (1/s) its rise per metre of altitude
_PROFILE_MAX = 3.0  # (m/s) its cap, high up

_TOUCH = (
    "touch_body",
    "touch_nozzle",
    "touch_plus_x",
    "touch_minus_x",
    "touch_plus_y",
    "touch_minus_y",
)
_THRUSTERS = ("main_engine", "rcs_left", "rcs_right", "rcs_roll")
_RCS_ROLL_THRUSTERS = 2.0  # (-) the roll actuator's force is that of each of its two thrusters
_FLAME_ALPHA = 0.9  # (-) flame opacity at full throttle (visual only)
_PLUME_ALPHA = 0.8  # (-) RCS plume opacity when firing (visual only)


def body_axis(sensors: Mapping[str, np.ndarray]) -> np.ndarray:
    """Returns the world-frame direction (N, 3) of the body axis (towards the nose)."""
    return rotations.z_axis(sensors["orientation"])


def pitch_angle(sensors: Mapping[str, np.ndarray]) -> np.ndarray:
    """Returns theta (N,): the body axis's rotation about +y, positive towards +x."""
    axis = body_axis(sensors)
    return np.arctan2(axis[:, 0], axis[:, 2])


def tilt_deg(sensors: Mapping[str, np.ndarray]) -> np.ndarray:
    """Returns the angle (N,) between the body axis and the vertical, in degrees."""
    return np.degrees(np.arccos(np.clip(body_axis(sensors)[:, 2], -1.0, 1.0)))


def altitude(sensors: Mapping[str, np.ndarray]) -> np.ndarray:
    """Returns the altitude (N,): feet above the pad deck's height when upright, in m."""
    return sensors["position"][:, 2] - GEAR_DEPTH - sensors["pad_position"][:, 2]


def horizontal_error(sensors: Mapping[str, np.ndarray]) -> np.ndarray:
    """Returns the horizontal distance (N,) from the centre of mass to the pad centre, in m."""
    return rotations.norm(sensors["position"][:, :2] - sensors["pad_position"][:, :2], axis=1)


def pad_reference(
    pad_x: np.ndarray, direction: np.ndarray, speed: float
) -> tuple[np.ndarray, np.ndarray]:
    """Returns the pad drive's velocity reference and direction (N,), reversed at the ends."""
    direction = np.where(direction * pad_x >= TRACK_END, -direction, direction)
    return direction * speed, direction


def commands(config: Config, action: np.ndarray) -> np.ndarray:
    """Returns actuator commands (N, 6) from actions: throttle (0-1), gimbal x, gimbal y (rad),
    RCS left, RCS right (0-1) and roll RCS (-1 to 1)."""
    out = np.zeros((len(action), 6))
    if config.control == "thrusters":
        choice = np.asarray(action).reshape(len(action)).astype(int)
        out[:, 0] = choice == 3
        out[:, 3] = choice == 1
        out[:, 4] = choice == 2
        return out
    action = np.clip(np.asarray(action, float), -1.0, 1.0)
    out[:, 0] = (action[:, 0] + 1.0) / 2.0
    if config.planar:
        out[:, 2] = GIMBAL_LIMIT * action[:, 1]
    else:
        out[:, 1:3] = GIMBAL_LIMIT * action[:, 1:3]
        out[:, 5] = action[:, 3]
    return out


def thrust_magnitude(forces: np.ndarray, jets: np.ndarray) -> np.ndarray:
    """Returns the sum of the thrusters' forces (N,) in N from actuator forces (N, k).

    `jets` (k,) counts the thrusters behind each actuator (the roll couple has two).
    """
    scaled = np.abs(forces) * jets
    total = scaled[:, 0]
    for k in range(1, len(jets)):  # left to right, so every world sums in the same order
        total = total + scaled[:, k]
    return total


def observe_planar(sensors: Mapping[str, np.ndarray], gimbal: bool) -> dict[str, np.ndarray]:
    """Returns the planar observation (tables in the module docstring) for N worlds."""
    position, velocity = sensors["position"], sensors["linear_velocity"]
    rocket = np.empty((len(position), 6))
    rocket[:, 0] = position[:, 0]
    rocket[:, 1] = altitude(sensors)
    rocket[:, 2] = velocity[:, 0]
    rocket[:, 3] = velocity[:, 2]
    rocket[:, 4] = pitch_angle(sensors)
    rocket[:, 5] = sensors["gyro"][:, 1]
    observation = {"rocket": rocket, "pad": _pad(sensors)}
    if gimbal:
        observation["gimbal_angle"] = sensors["gimbal_y_angle"]
    return observation


def observe_3d(sensors: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Returns the `gimbal_3d` observation (table in the module docstring) for N worlds."""
    position = sensors["position"].copy()
    position[:, 2] = altitude(sensors)
    rotation = rotations.rotation_matrix(sensors["orientation"])
    return {
        "position": position,
        "velocity": sensors["linear_velocity"],
        "orientation": rotation.reshape(len(position), 9),
        "angular_velocity": sensors["gyro"],
        "gimbal_angle": np.concatenate(
            [sensors["gimbal_x_angle"], sensors["gimbal_y_angle"]], axis=1
        ),
        "pad": _pad(sensors),
    }


def _pad(sensors: Mapping[str, np.ndarray]) -> np.ndarray:
    pad = np.empty((len(sensors["pad_position"]), 2))
    pad[:, 0] = sensors["pad_position"][:, 0]
    pad[:, 1] = sensors["pad_velocity"][:, 0]
    return pad


def touched(touch: np.ndarray) -> np.ndarray:
    """Returns whether the rocket touches anything (N,) from its touch sensors' readings (N, k)."""
    return np.logical_or.reduce(touch > 0, axis=1)


def touchdown_metrics(sensors: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Returns the touchdown classification of N worlds from the state just before contact.

    Keys: success (bool), touchdown_vz_rel_mps, touchdown_vx_rel_mps (the horizontal norm),
    landing_error_m, tilt_deg. Velocities are magnitudes relative to the pad.
    """
    relative = sensors["linear_velocity"] - sensors["pad_velocity"]
    vz = np.abs(relative[:, 2])
    vx = np.linalg.norm(relative[:, :2], axis=1)
    error = horizontal_error(sensors)
    tilt = tilt_deg(sensors)
    success = (
        (vz < _LANDING_VZ) & (vx < _LANDING_VX) & (error < _LANDING_ERROR) & (tilt < _LANDING_TILT)
    )
    return {
        "success": success,
        "touchdown_vz_rel_mps": vz,
        "touchdown_vx_rel_mps": vx,
        "landing_error_m": error,
        "tilt_deg": tilt,
    }


def out_of_bounds(sensors: Mapping[str, np.ndarray]) -> np.ndarray:
    """Returns whether the rocket left the flight box (N,)."""
    horizontal = np.max(np.abs(sensors["position"][:, :2]), axis=1) > BOUNDS_HALF_WIDTH
    return horizontal | (altitude(sensors) > BOUNDS_TOP)


def reward(kind: str, sensors: Mapping[str, np.ndarray], reason: np.ndarray) -> np.ndarray:
    """Returns the reward (N,) of the step that produced `sensors`.

    `reason` holds indices into base.REASONS for the episode's state after this step; delta
    (+500 landed, -200 crashed or out of bounds) is paid on that step only, since the episode
    ends there.
      shaped: the paper's Eq. 4, -|x - x_t| - (0.3 |vx| + 0.5 |vy|) - 0.1 |y| - 0.05 + delta.
      eq3:    the paper's Eq. 3, Eq. 4 plus -0.05 (|x - x_t| + |y|) - 0.1 (|vx| + |vy|)
              + 0.5 (1 - (|theta| + |omega|)), theta the tilt (rad), omega the body rate
              (rad/s); its "bonus" is Eq. 4's delta, paid once (docs/domains.md).
      plain:  delta alone.
    """
    landed = reason == base.REASON_INDEX["landed"]
    failed = _FAILED[reason]
    delta = np.where(landed, _LANDED_BONUS, 0.0) - np.where(failed, _CRASH_PENALTY, 0.0)
    if kind == "plain":
        return delta
    velocity = sensors["linear_velocity"]
    horizontal, vertical = rotations.norm(velocity[:, :2], axis=1), np.abs(velocity[:, 2])
    error, height = horizontal_error(sensors), np.abs(altitude(sensors))
    shaped = (
        -_ERROR_WEIGHT * error
        - (_VX_WEIGHT * horizontal + _VY_WEIGHT * vertical)
        - _ALTITUDE_WEIGHT * height
        - _STEP_PENALTY
        + delta
    )
    if kind == "shaped":
        return shaped
    tilt = np.radians(tilt_deg(sensors))
    rate = rotations.norm(sensors["gyro"], axis=1)
    return (
        shaped
        - _EQ3_DISTANCE_WEIGHT * (error + height)
        - _EQ3_SPEED_WEIGHT * (horizontal + vertical)
        + _EQ3_UPRIGHT_WEIGHT * (1.0 - (tilt + rate))
    )


def landing_excess(values: Mapping[str, np.ndarray]) -> np.ndarray:
    """Returns how far outside the landing limits touchdowns were (N,): the largest of vz,
    vx, the distance and the tilt over its limit, minus 1 (<= 0 inside; NaN: no touchdown)."""
    return shaping.landing_excess(
        values,
        {
            "touchdown_vz_rel_mps": _LANDING_VZ,
            "touchdown_vx_rel_mps": _LANDING_VX,
            "landing_error_m": _LANDING_ERROR,
            "tilt_deg": _LANDING_TILT,
        },
    )


def potential(sensors: Mapping[str, np.ndarray]) -> np.ndarray:
    """Returns the shaping potential Phi (N,) of reward=potential, within (-1, 0]: 0 on the
    pad centre, upright, at the glide profile's descent speed and the pad's velocity.

    The descent speed is compared with a glide profile: 0.6 m/s at the pad, rising 0.3 m/s per
    metre of altitude up to 3 m/s. Each term is a distance over its scale, saturated and
    weighted (shaping.saturated).
    """
    height = np.maximum(altitude(sensors), 0.0)
    relative = sensors["linear_velocity"] - sensors["pad_velocity"]
    profile = np.minimum(_PROFILE_TOUCHDOWN + _PROFILE_SLOPE * height, _PROFILE_MAX)
    distances = {
        "altitude": height,
        "error": horizontal_error(sensors),
        "descent": np.abs(-relative[:, 2] - profile),
        "drift": rotations.norm(relative[:, :2], axis=1),
        "tilt": tilt_deg(sensors),
    }
    terms = {name: value / _POTENTIAL_SCALES[name] for name, value in distances.items()}
    return shaping.saturated(terms, _POTENTIAL_WEIGHTS)


class Indices:
    """Model addresses the hot path uses, resolved once per model (named indexing is slow)."""

    def __init__(self, model: Any, planar: bool) -> None:
        model = getattr(model, "ptr", model)
        self.layout = base.SensorLayout(model)

        def find(kind: Any, name: str) -> int:
            return mujoco.mj_name2id(model, kind, name)

        actuator, geom = mujoco.mjtObj.mjOBJ_ACTUATOR, mujoco.mjtObj.mjOBJ_GEOM
        joint = mujoco.mjtObj.mjOBJ_JOINT
        # Command slots (see `commands`); -1 where the task's model lacks the actuator.
        names = ("main_engine", "gimbal_x", "gimbal_y", "rcs_left", "rcs_right", "rcs_roll")
        ids = np.array([find(actuator, name) for name in names])
        self.command_slots = np.flatnonzero(ids >= 0)
        self.command_actuators = ids[self.command_slots]
        self.pad_drive = find(actuator, "pad_drive")
        drag = np.array([find(actuator, name) for name in ("drag_x", "drag_y")])
        self.drag_axes = np.flatnonzero(drag >= 0)  # wind components the model takes
        self.drag = drag[self.drag_axes]
        self.rocket = find(mujoco.mjtObj.mjOBJ_BODY, "rocket")
        # Rocket state: slide x, slide z and the pitch hinge (planar) or the free joint.
        if planar:
            rocket_joints = [find(joint, name) for name in ("x", "z", "pitch")]
            self.rocket_qpos = model.jnt_qposadr[rocket_joints]
            self.rocket_qvel = model.jnt_dofadr[rocket_joints]
        else:
            root = find(joint, "root")
            self.rocket_qpos = model.jnt_qposadr[root] + np.arange(7)
            self.rocket_qvel = model.jnt_dofadr[root] + np.arange(6)
        pad = find(joint, "pad_slide")
        self.pad_qpos, self.pad_qvel = int(model.jnt_qposadr[pad]), int(model.jnt_dofadr[pad])
        self.pad_x = self.layout.slices["pad_position"].start
        self.touch = base.columns([self.layout.slices[name].start for name in _TOUCH])
        # Thruster force sensors the task's model has, and the jets behind each.
        thrusters = [name for name in _THRUSTERS if f"{name}_force" in self.layout.slices]
        self.thrust = base.columns([self.layout.slices[f"{n}_force"].start for n in thrusters])
        self.jets = np.array([_RCS_ROLL_THRUSTERS if n == "rcs_roll" else 1.0 for n in thrusters])
        # Flame and plumes, in the command slots' order of throttle, left and right.
        self.flames = np.array([find(geom, n) for n in ("flame", "plume_left", "plume_right")])
        self.flame_alpha = np.array([_FLAME_ALPHA, _PLUME_ALPHA, _PLUME_ALPHA])
        flame = self.flames[0]
        self.nozzle_exit = model.geom_pos[flame, 2] + model.geom_size[flame, 1]


class RocketWorlds(base.Worlds):
    """N rocket worlds: their pad drive, thruster commands, impulse and touchdowns.

    Every method works on all N worlds at once through base.SimArrays; the dm_control task
    runs N = 1 and the batched env N, so both step through exactly this code.
    """

    metric_names = (
        "touchdown_vz_rel_mps",
        "touchdown_vx_rel_mps",
        "landing_error_m",
        "tilt_deg",
        "impulse_Ns",
    )
    context_names = ("pad_direction",)
    _TOUCHDOWN_METRICS = metric_names[:4]

    def __init__(self, config: Config, model: Any, num_worlds: int) -> None:
        super().__init__(config, model, num_worlds)
        self.index = Indices(model, config.planar)
        self.timestep = float(getattr(model, "ptr", model).opt.timestep)
        self.pad_speed = np.full(num_worlds, float(config.pad_speed))  # (m/s) each world's
        self.wind = np.asarray(config.wind, float)  # (2,) m/s, the same in every world
        self.pad_direction = np.ones(num_worlds)  # (-) +1 towards +x, -1 towards -x
        self.command = np.zeros((num_worlds, 6))  # see `commands`
        self.impulse = np.zeros(num_worlds)  # (N s) total thrust impulse of the episode
        self.touchdown = np.full((num_worlds, self.index.layout.size), np.nan)
        self.touchdown_time = np.full(num_worlds, np.nan)  # (s) NaN before the first contact
        self.just_ended = np.zeros(num_worlds, dtype=bool)  # episodes this step ended
        self.shaper = (
            shaping.Shaping(num_worlds, config.discount, config.step_cost)
            if config.reward == "potential"
            else None
        )

    def draw_episode(self, random: Any) -> EpisodeDraw:
        """Returns one world's start state: the nominal start jittered by `init_noise`."""
        return rocket_config.draw_episode(random, self.config)

    def dynamics_parameters(self) -> tuple:
        return fidelity.PARAMETERS

    def sensor_channels(self) -> tuple:
        return fidelity.channels(self.config.planar)

    def sensing_presets(self) -> dict:
        return fidelity.presets(self.config.planar)

    def action_spec(self) -> specs.Array:
        """Returns the thrusters' DiscreteArray(4) or the bounded throttle and gimbal axes."""
        if self.config.control == "thrusters":
            return specs.DiscreteArray(4, dtype=np.int64, name="thrusters")
        if self.config.planar:
            return specs.BoundedArray((2,), np.float64, -1.0, 1.0, name="throttle_gimbal")
        return specs.BoundedArray((4,), np.float64, -1.0, 1.0, name="throttle_gimbal_xy_roll")

    def reset_worlds(self, sim: base.SimArrays, ids: np.ndarray, draws: list[EpisodeDraw]) -> None:
        """Starts episodes in worlds `ids`: the rocket and the pad in their drawn start state."""
        index, ids = self.index, np.asarray(ids)
        self.clear(ids)
        position = np.array([draw.position for draw in draws]).reshape(len(ids), 3)
        velocity = np.array([draw.velocity for draw in draws]).reshape(len(ids), 3)
        euler = np.array([draw.euler for draw in draws]).reshape(len(ids), 3)
        rates = np.array([draw.angular_velocity for draw in draws]).reshape(len(ids), 3)
        direction = np.array([draw.pad_direction for draw in draws], float)
        rows = ids[:, None]
        if self.config.planar:
            sim.qpos[rows, index.rocket_qpos] = np.stack(
                [position[:, 0], position[:, 2], euler[:, 1]], axis=1
            )
            sim.qvel[rows, index.rocket_qvel] = np.stack(
                [velocity[:, 0], velocity[:, 2], rates[:, 1]], axis=1
            )
        else:
            sim.qpos[rows, index.rocket_qpos] = np.concatenate(
                [position, rotations.from_euler(euler)], axis=1
            )
            sim.qvel[rows, index.rocket_qvel] = np.concatenate([velocity, rates], axis=1)
        speed = float(self.config.pad_speed) * self.dynamics.values["pad_speed"][ids, 0]
        self.pad_speed[ids] = speed
        pad_velocity = direction * speed
        sim.qpos[ids, index.pad_qpos] = [draw.pad_position for draw in draws]
        sim.qvel[ids, index.pad_qvel] = pad_velocity
        sim.ctrl[ids] = 0.0  # thrusters off, gimbal centred
        sim.ctrl[ids, index.pad_drive] = pad_velocity
        sim.ctrl[rows, index.drag] = self.wind[index.drag_axes]
        self.command[ids] = 0.0
        self.pad_direction[ids] = direction
        self.impulse[ids] = 0.0
        self.touchdown[ids] = np.nan
        self.touchdown_time[ids] = np.nan
        self.just_ended[ids] = False
        self.values["pad_direction"][ids] = direction
        self.values["impulse_Ns"][ids] = 0.0

    def set_commands(self, sim: base.SimArrays, command: np.ndarray) -> None:
        """Sets every world's thruster and gimbal actuators from commands (N, 6) (`commands`)."""
        self.command[:] = command
        sim.ctrl[:, self.index.command_actuators] = command[:, self.index.command_slots]

    def before_control_step(self, sim: base.SimArrays, action: np.ndarray) -> None:
        """Turns every world's action into thruster and gimbal commands, held for the step.

        The thrusters take (N,) integers (or one world's scalar), the others (N, k) in [-1, 1].
        """
        action = np.asarray(action).reshape(self.num_worlds, -1)
        self.set_commands(sim, commands(self.config, action))
        if self.shaper is not None:
            self.shaper.start(potential(self.index.layout.split(sim.sensordata)))

    def before_physics_step(self, sim: base.SimArrays) -> None:
        """Sets every world's pad drive reference for one physics step, reversing at the ends.

        The reference comes from the sensors of the state the step integrates.
        """
        index = self.index
        reference, self.pad_direction = pad_reference(
            sim.sensordata[:, index.pad_x], self.pad_direction, self.pad_speed
        )
        sim.ctrl[:, index.pad_drive] = reference

    def after_physics_step(
        self, sim: base.SimArrays, before: np.ndarray, time_before: np.ndarray
    ) -> None:
        """Integrates the thrust impulse and keeps, for worlds touching anything for the first
        time, the state before the step.

        Touch and actuator-force sensors come from the step's acceleration stage: they describe
        the state before the step, whose snapshot `before` is therefore the touchdown state.
        """
        index, sensordata = self.index, sim.sensordata
        thrust = thrust_magnitude(sensordata[:, index.thrust], index.jets)
        self.impulse += thrust * self.timestep
        first = touched(sensordata[:, index.touch]) & np.isnan(self.touchdown_time)
        if first.any():
            self.touchdown[first] = before[first]
            self.touchdown_time[first] = time_before[first]

    def after_control_step(self, sim: base.SimArrays) -> None:
        """Classifies the running worlds after a control step: landed, crashed, out of bounds."""
        was_running = self.running()
        self.values["impulse_Ns"][:] = self.impulse
        contact = was_running & ~np.isnan(self.touchdown_time)
        if contact.any():
            ids = np.flatnonzero(contact)
            metrics = touchdown_metrics(self.index.layout.split(self.touchdown[ids]))
            self.reason[ids] = np.where(
                metrics["success"], base.REASON_INDEX["landed"], base.REASON_INDEX["crashed"]
            )
            for name in self._TOUCHDOWN_METRICS:
                self.values[name][ids] = metrics[name]
        sensors = self.index.layout.split(sim.sensordata)
        left = was_running & ~contact & out_of_bounds(sensors)
        self.reason[left] = base.REASON_INDEX["out_of_bounds"]
        self.just_ended = was_running & ~self.running()
        if self.shaper is not None:
            self.shaper.finish(potential(sensors), self.running(), was_running)

    def observe(self, sim: base.SimArrays) -> dict[str, np.ndarray]:
        """Returns the task's observation arrays for every world."""
        sensors = self.index.layout.split(sim.sensordata)
        if not self.config.planar:
            return observe_3d(sensors)
        return observe_planar(sensors, gimbal=self.config.control == "gimbal")

    def reward(self, sim: base.SimArrays) -> np.ndarray:
        """Returns every world's reward (N,) for the step just classified.

        The terminal bonus or penalty is paid only in the step that ended the episode.
        """
        sensors = self.index.layout.split(sim.sensordata)
        reason = np.where(self.just_ended, self.reason, base.REASON_INDEX["running"])
        if self.shaper is not None:
            grading = self.config.crash_grading
            excess = landing_excess(self.values) if grading > 0 else None  # only where graded
            terminal = shaping.terminal_reward(reason, excess, grading)
            return terminal + self.shaper.terms
        return reward(self.config.reward, sensors, reason)

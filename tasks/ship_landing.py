"""ship_landing: a quadrotor landing on a ship's heaving helideck (seed: the shipboard DDPG paper).

The deck rides on heave (and, in `full`, pitch and roll) joints whose servo references come from
a JONSWAP sea drawn per episode (`mjland.waves`); the references are refreshed every physics
step. An episode ends at the first contact between the vehicle and anything: a touchdown is
"landed" when it is gentle, level and on the deck, otherwise "crashed".

Task logic (deck references, observations, rewards, touchdown classification, episode draws) is
written as functions over arrays with a leading world axis: the dm_control task below calls them
for one world, a batched env calls the same functions for N.

Task `vertical` (the paper's setup: the vehicle moves along z only)

Action (1,), in [-1, 1]:

| index | name | meaning |
|---|---|---|
| 0 | collective | thrust of each rotor, 0 N at -1 to 13 N at +1 (hover about -0.5) |

Observation:

| key | shape | unit | meaning |
|---|---|---|---|
| relative_height | (1,) | m | gear clearance above the deck, from the LiDAR altimeter |
| relative_velocity | (1,) | m/s | vehicle vertical velocity minus the deck's |
| acceleration | (1,) | m/s^2 | accelerometer, body z (specific force) |
| deck_heave | (2,) | m, m/s | deck heave position (from its mean) and heave rate |
| rotor_thrust | (1,) | - | mean rotor thrust / 13 N (the motors lag their command) |

Task `full` (6-DoF vehicle, deck heaving, pitching and rolling, wind with gusts)

Action (4,), in [-1, 1], through an inner body-rate loop run every physics step:

| index | name | meaning |
|---|---|---|
| 0 | collective | mean rotor thrust, 0 N at -1 to 13 N at +1 (hover about -0.5) |
| 1 | roll_rate | body roll rate command, +-3 rad/s (about body +x: left side up) |
| 2 | pitch_rate | body pitch rate command, +-3 rad/s (about body +y: nose down) |
| 3 | yaw_rate | body yaw rate command, +-1.5 rad/s (positive: counter-clockwise seen from above) |

Rate loop: torque = inertia x gain x (command - gyro), gains 15 /s (roll, pitch) and 8 /s
(yaw), mixed onto the four rotors with the X-frame geometry and clipped to 0-13 N per rotor.
With the 0.03 s motor lag a roll/pitch step rises (10-90 %) in 0.08 s with about 4 %
overshoot and yaw in 0.2 s without overshoot (tests/test_ship_landing.py checks 0.2 s and
15 %). The loop is proportional only: aerodynamic moments at large tilt and speed (MuJoCo's
ellipsoid fluid model) leave a tracking error that grows beyond about 45 deg of bank.

Observation (a GNSS/INS + LiDAR pilot's view; deck state from the ship's motion sensor):

| key | shape | unit | meaning |
|---|---|---|---|
| relative_position | (3,) | m | vehicle centre of mass minus deck centre, world axes (ENU) |
| relative_velocity | (3,) | m/s | vehicle velocity minus the deck point's under it, world axes |
| relative_height | (1,) | m | gear clearance from the altimeter (over the sea when off the deck) |
| attitude | (3,) | rad | vehicle roll, pitch, yaw (Z-Y-X Euler angles) |
| angular_velocity | (3,) | rad/s | gyro, body axes |
| acceleration | (3,) | m/s^2 | accelerometer, body axes (specific force) |
| deck_attitude | (2,) | rad | deck roll, pitch |
| deck_heave | (2,) | m, m/s | deck heave position and rate |
| rotor_thrust | (4,) | - | each rotor's thrust / 13 N (front-left, then clockwise from above) |

Wind (`full`): a mean of `wind` m/s (None: uniform 0-6 m/s per episode) from a uniform
direction plus Dryden gusts (mjland.wind), applied through MuJoCo's fluid model every physics
step. Start: 15 m above the mean deck, up to 5 m horizontal offset (uniform over the disc),
yaw within +-0.25 rad.
"""

from __future__ import annotations

import collections
import dataclasses
import functools
import math
from collections.abc import Mapping
from typing import Any

import mujoco
import numpy as np
from dm_control.mujoco import engine, wrapper
from dm_control.rl import control
from dm_control.utils import containers
from dm_env import specs

from mjland import waves, wind
from mjland.models import scene_path
from mjland.tasks import common

SUITE = containers.TaggedTasks()

_CONTROL_TIMESTEP = 0.02  # (Seconds) two 0.01 s physics steps
_TIME_LIMIT = 60.0  # (Seconds)
_MAX_ROTOR_THRUST = 13.0  # (N) per rotor, actuator ctrlrange
_START_CLEARANCE = 15.0  # (m) gear above the mean deck at the start
_START_CLEARANCE_NOISE = 0.5  # (m) +- uniform
_MEAN_DECK_HEIGHT = 5.0  # (m) helideck above sea level at mean draught (ship body pos)
_DECK_RADIUS = 3.0  # (m) helideck landing circle
_GEAR_DEPTH = 0.115  # (m) centre of mass to the bottom of the feet
_ALTIMETER_TO_GEAR = 0.085  # (m) altimeter site to the bottom of the feet
_ALTIMETER_CUTOFF = 40.0  # (m) altimeter range; no return reads -1
_BOUNDS_HALF_WIDTH = 25.0  # (m) the 50 m box around the deck, horizontally
_BOUNDS_TOP = 45.0  # (m) above the mean deck
_BELOW_HEIGHT = 5.0  # (m) clearance from which `time_to_land_below_5m_s` counts (the paper's 5 m)
_WAVE_COMPONENTS = 128  # (-) cosines per wave series
_WAVE_RAMP = 5.0  # (Seconds) cosine start-up ramp of the deck motion
_START_OFFSET = 5.0  # (m) largest horizontal start offset from the deck centre (`full`)
_START_YAW = 0.25  # (rad) largest start yaw magnitude (`full`)
_MAX_MEAN_WIND = 6.0  # (m/s) mean wind drawn uniformly up to this when `wind` is None

# Inner body-rate loop of `full` (gains in 1/s: torque = inertia * gain * rate error).
_MAX_RATES = np.array([3.0, 3.0, 1.5])  # (rad/s) roll, pitch, yaw rate at a command of 1
_RATE_GAINS = np.array([15.0, 15.0, 8.0])  # (1/s) roll, pitch, yaw
_ARM = 0.156  # (m) rotor offset along x and along y (rotors at (+-0.156, +-0.156))
_YAW_TORQUE_PER_NEWTON = 0.0201  # (m) reaction torque per newton of thrust (actuator gear[5])

# Touchdown limits (DESIGN.md 3.1).
_LANDING_VZ = 1.0  # (m/s) |vertical velocity relative to the deck|
_LANDING_VXY = 0.5  # (m/s) |horizontal velocity relative to the deck|
_LANDING_TILT = 10.0  # (deg) between the vehicle's z axis and the deck normal

# Rewards. Terminal values dominate the shaping so that no descent pays for a crash.
REWARDS = ("sparse", "distance", "scaled")
_LANDED_BONUS = 100.0  # (-) reward at a landing
_CRASH_PENALTY = 100.0  # (-) subtracted at a crash or leaving the box
_CRASH_SPEED_PENALTY = 50.0  # (1/(m/s)) extra "strict" penalty per m/s above the landing limit
_HEIGHT_WEIGHT = 0.01  # (1/m) shaping per metre of clearance, per step
_SPEED_WEIGHT = 0.005  # (1/(m/s)) shaping per m/s of approach speed beyond the glide slope
_GLIDE_SLOPE = 0.5  # (1/s) approach speed the shaping tolerates per metre of clearance
_SCALE = 100.0  # (-) `scaled` divides the `distance` reward by this, so returns are O(1)

# Sensors a rotor-count-agnostic reader needs, in the order the feet are listed in the model.
_FEET = ("front_left", "front_right", "rear_right", "rear_left")
_ROTORS = tuple(f"thrust_{foot}" for foot in _FEET)
_DECK_JOINTS = ("deck_heave", "deck_pitch", "deck_roll")
_DECK_SERVOS = (
    ("heave_position", "heave_velocity"),
    ("pitch_position", "pitch_velocity"),
    ("roll_position", "roll_velocity"),
)


@dataclasses.dataclass(frozen=True)
class Config:
    """Task keyword arguments, validated once."""

    sea_state: int | None = None
    hs: float | None = None
    tp: float | None = None
    gamma: float | str = 3.3
    reward: str = "distance"
    deck_axes: tuple[float, float, float] = (1.0, 0.0, 0.0)  # heave, pitch, roll on/off
    free_flight: bool = False  # `full`: 6-DoF vehicle, rate commands, offsets and wind
    wind: float | None = None  # (m/s) mean wind of `full`; None draws 0-6 m/s per episode
    gusts: bool = True

    def __post_init__(self) -> None:
        for name in ("hs", "tp", "wind"):
            value = getattr(self, name)
            if value is not None and (
                isinstance(value, bool) or not isinstance(value, int | float)
            ):
                raise ValueError(f"{name} must be a number or None, got {value!r}")
        if self.reward not in REWARDS:
            raise ValueError(f"unknown reward {self.reward!r}; known: {', '.join(REWARDS)}")
        if self.sea_state is not None:
            waves.draw_sea_state(np.random.RandomState(0), self.sea_state)  # validates the code
        if not (isinstance(self.gamma, int | float) or self.gamma == "dnv"):
            raise ValueError(f"gamma must be a number >= 1 or 'dnv', got {self.gamma!r}")
        if self.wind is not None and self.wind < 0:
            raise ValueError(f"wind is a mean speed in m/s and must be >= 0, got {self.wind}")
        if not isinstance(self.gusts, bool):
            raise ValueError(f"gusts must be true or false, got {self.gusts!r}")


@dataclasses.dataclass(frozen=True)
class EpisodeDraw:
    """Everything random about one episode, drawn at its start from the task RNG."""

    sea_state: int
    hs: float  # (m)
    tp: float  # (s)
    deck: waves.WaveProfile  # heave (m), pitch (rad), roll (rad): amplitudes (3, K)
    deck_axes: np.ndarray  # (3,) gains that switch deck axes on or off
    start_clearance: float  # (m)
    start_offset: np.ndarray  # (m) (2,) horizontal start position relative to the deck
    start_yaw: float  # (rad)
    mean_wind: np.ndarray  # (m/s) (3,)
    gusts: waves.WaveProfile  # (m/s) x, y, z gust velocity: amplitudes (3, K)


# Still air, for tasks without wind: zero gust amplitudes (the draws come from a fixed RNG).
_NO_GUSTS = wind.draw_wind(np.random.RandomState(0), 0.0, gusts=False)[1]


# -- Array functions: every argument and result has a leading world axis N. ------------------


def draw_episode(random: Any, config: Config) -> EpisodeDraw:
    """Returns one world's episode: sea state, deck motion and start height."""
    code, hs, tp = waves.draw_sea_state(random, config.sea_state, config.hs, config.tp)
    motion = waves.deck_motion(
        random, code, hs, tp, gamma=config.gamma, n_components=_WAVE_COMPONENTS, ramp_s=_WAVE_RAMP
    )
    deck = waves.WaveProfile.stack([motion[axis] for axis in ("heave", "pitch", "roll")])
    clearance = _START_CLEARANCE + random.uniform(-_START_CLEARANCE_NOISE, _START_CLEARANCE_NOISE)
    offset, yaw, mean_wind, gusts = np.zeros(2), 0.0, np.zeros(3), _NO_GUSTS
    if config.free_flight:
        radius = _START_OFFSET * math.sqrt(random.uniform())  # uniform over the disc
        bearing = random.uniform(0.0, 2.0 * math.pi)
        offset = radius * np.array([math.cos(bearing), math.sin(bearing)])
        yaw = random.uniform(-_START_YAW, _START_YAW)
        speed = random.uniform(0.0, _MAX_MEAN_WIND) if config.wind is None else config.wind
        mean_wind, gusts = wind.draw_wind(random, speed, gusts=config.gusts)
    return EpisodeDraw(
        code,
        hs,
        tp,
        deck,
        np.asarray(config.deck_axes, float),
        float(clearance),
        offset,
        float(yaw),
        mean_wind,
        gusts,
    )


def wind_velocity(mean: np.ndarray, gusts: waves.WaveProfile, time: np.ndarray) -> np.ndarray:
    """Returns the wind velocity (N, 3) in m/s at times (N,): mean (N, 3) plus gusts (N, 3, K)."""
    return mean + gusts.position(np.asarray(time, float)[:, None])


def rotor_thrusts(
    collective: np.ndarray, rates: np.ndarray, gyro: np.ndarray, inertia: np.ndarray
) -> np.ndarray:
    """Returns the four rotor thrusts (N, 4) in N of the body-rate loop.

    collective (N,): mean rotor thrust in N; rates (N, 3): roll/pitch/yaw rate commands in
    rad/s; gyro (N, 3): measured body rates; inertia (3,) principal moments (kg m^2). The
    torque demand is mixed with the X-frame geometry (rotor order front-left, front-right,
    rear-right, rear-left) and each rotor clipped to its 0-13 N range.
    """
    torque = inertia * _RATE_GAINS * (rates - gyro)
    roll = torque[:, 0] / (4 * _ARM)
    pitch = torque[:, 1] / (4 * _ARM)
    yaw = torque[:, 2] / (4 * _YAW_TORQUE_PER_NEWTON)
    c = collective
    thrust = np.stack(
        [
            c + roll - pitch + yaw,
            c - roll - pitch - yaw,
            c - roll + pitch + yaw,
            c + roll + pitch - yaw,
        ],
        axis=1,
    )
    return np.clip(thrust, 0.0, _MAX_ROTOR_THRUST)


def euler_angles(quat: np.ndarray) -> np.ndarray:
    """Returns Z-Y-X Euler angles (roll, pitch, yaw) (N, 3) of quaternions (N, 4) (w, x, y, z)."""
    w, x, y, z = quat[:, 0], quat[:, 1], quat[:, 2], quat[:, 3]
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.stack([roll, pitch, yaw], axis=1)


def deck_reference(
    deck: waves.WaveProfile, axes: np.ndarray, time: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Returns the deck joints' reference positions and velocities (N, 3) at times (N,)."""
    position, velocity = deck.position_and_velocity(np.asarray(time, float)[:, None])
    return position * axes, velocity * axes


def _z_axis(quat: np.ndarray) -> np.ndarray:
    """Returns the world-frame z axis (N, 3) of orientations given as quaternions (N, 4)."""
    w, x, y, z = quat[:, 0], quat[:, 1], quat[:, 2], quat[:, 3]
    return np.stack([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)], axis=1)


def deck_point_velocity(sensors: Mapping[str, np.ndarray]) -> np.ndarray:
    """Returns the velocity (N, 3) of the deck point under the vehicle (rotation included)."""
    lever = sensors["position"] - sensors["deck_position"]
    w = sensors["deck_angular_velocity"]
    rotation = np.stack(
        [
            w[:, 1] * lever[:, 2] - w[:, 2] * lever[:, 1],
            w[:, 2] * lever[:, 0] - w[:, 0] * lever[:, 2],
            w[:, 0] * lever[:, 1] - w[:, 1] * lever[:, 0],
        ],
        axis=1,
    )
    return sensors["deck_velocity"] + rotation


def relative_height(sensors: Mapping[str, np.ndarray]) -> np.ndarray:
    """Returns the gear clearance (N,) from the altimeter; no return reads as the cutoff."""
    reading = sensors["altimeter"][:, 0]
    reading = np.where(reading < 0, _ALTIMETER_CUTOFF, reading)
    return reading - _ALTIMETER_TO_GEAR


def observe_vertical(sensors: Mapping[str, np.ndarray], thrust: np.ndarray) -> dict:
    """Returns the `vertical` observation (table in the module docstring) for N worlds."""
    relative_velocity = sensors["linear_velocity"][:, 2] - deck_point_velocity(sensors)[:, 2]
    return {
        "relative_height": relative_height(sensors)[:, None],
        "relative_velocity": relative_velocity[:, None],
        "acceleration": sensors["accelerometer"][:, 2:3],
        "deck_heave": np.concatenate([sensors["deck_heave"], sensors["deck_heave_rate"]], axis=1),
        "rotor_thrust": thrust.mean(axis=1, keepdims=True) / _MAX_ROTOR_THRUST,
    }


def observe_full(sensors: Mapping[str, np.ndarray], thrust: np.ndarray) -> dict:
    """Returns the `full` observation (table in the module docstring) for N worlds."""
    return {
        "relative_position": sensors["position"] - sensors["deck_position"],
        "relative_velocity": sensors["linear_velocity"] - deck_point_velocity(sensors),
        "relative_height": relative_height(sensors)[:, None],
        "attitude": euler_angles(sensors["orientation"]),
        "angular_velocity": sensors["gyro"],
        "acceleration": sensors["accelerometer"],
        "deck_attitude": np.concatenate([sensors["deck_roll"], sensors["deck_pitch"]], axis=1),
        "deck_heave": np.concatenate([sensors["deck_heave"], sensors["deck_heave_rate"]], axis=1),
        "rotor_thrust": thrust / _MAX_ROTOR_THRUST,
    }


def touched(sensors: Mapping[str, np.ndarray]) -> np.ndarray:
    """Returns whether the vehicle touches anything (N,) from its touch sensors."""
    names = [f"touch_{foot}" for foot in _FEET] + ["touch_frame"]
    return np.any(np.concatenate([sensors[name] for name in names], axis=1) > 0, axis=1)


def touchdown_metrics(sensors: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Returns the touchdown classification of N worlds from the state just before contact.

    Keys: success (bool), touchdown_vz_rel_mps, touchdown_vxy_rel_mps, tilt_deg,
    landing_error_m, gear_on_deck (bool). Velocities are magnitudes relative to the deck point
    under the vehicle; tilt is measured from the deck normal.
    """
    relative = sensors["linear_velocity"] - deck_point_velocity(sensors)
    vz = np.abs(relative[:, 2])
    vxy = np.linalg.norm(relative[:, :2], axis=1)
    normal = _z_axis(sensors["deck_orientation"])
    body_z = _z_axis(sensors["orientation"])
    cos_tilt = np.clip(np.sum(normal * body_z, axis=1), -1.0, 1.0)
    tilt = np.degrees(np.arccos(cos_tilt))
    offset = sensors["position"] - sensors["deck_position"]
    in_plane = offset - np.sum(offset * normal, axis=1, keepdims=True) * normal
    error = np.linalg.norm(in_plane, axis=1)
    feet = np.stack([sensors[f"foot_{foot}"] for foot in _FEET], axis=1)  # (N, 4, 3)
    feet_offset = feet - sensors["deck_position"][:, None, :]
    feet_in_plane = feet_offset - (
        np.sum(feet_offset * normal[:, None, :], axis=2, keepdims=True) * normal[:, None, :]
    )
    on_deck = np.all(np.linalg.norm(feet_in_plane, axis=2) <= _DECK_RADIUS, axis=1)
    success = (vz <= _LANDING_VZ) & (vxy <= _LANDING_VXY) & (tilt <= _LANDING_TILT) & on_deck
    return {
        "success": success,
        "touchdown_vz_rel_mps": vz,
        "touchdown_vxy_rel_mps": vxy,
        "tilt_deg": tilt,
        "landing_error_m": error,
        "gear_on_deck": on_deck,
    }


def out_of_bounds(sensors: Mapping[str, np.ndarray]) -> np.ndarray:
    """Returns whether the vehicle left the 50 m box around the deck (N,)."""
    position = sensors["position"]
    horizontal = np.max(np.abs(position[:, :2]), axis=1) > _BOUNDS_HALF_WIDTH
    return horizontal | (position[:, 2] > _MEAN_DECK_HEIGHT + _BOUNDS_TOP)


def ditched(sensors: Mapping[str, np.ndarray]) -> np.ndarray:
    """Returns whether the vehicle reached the sea surface (N,): a crash, not a landing."""
    return sensors["position"][:, 2] - _GEAR_DEPTH <= 0.0


def reward(
    kind: str,
    sensors: Mapping[str, np.ndarray],
    reason: np.ndarray,
    touchdown_vz: np.ndarray,
) -> np.ndarray:
    """Returns the reward (N,) of the step that produced `sensors`.

    `reason` holds indices into common.REASONS for the episode's state after this step (running,
    landed, crashed, out_of_bounds); `touchdown_vz` the touchdown speed where it applies (NaN
    elsewhere).
      sparse:   +100 landed, -100 crashed or out of bounds, 0 otherwise.
      distance: the paper's proposal, distance-based shaping and a strict terminal penalty:
                -0.01 per metre of clearance, -0.005 per m/s of approach faster than a glide
                slope of 0.5 m/s per metre, +100 landed, -100 - 50 per m/s above the 1 m/s
                landing limit on a crash.
      scaled:   `distance` divided by 100, so a whole episode's return is of order one.
    """
    landed = reason == common.REASON_INDEX["landed"]
    failed = np.isin(reason, [common.REASON_INDEX["crashed"], common.REASON_INDEX["out_of_bounds"]])
    terminal = np.where(landed, _LANDED_BONUS, 0.0) - np.where(failed, _CRASH_PENALTY, 0.0)
    if kind == "sparse":
        return terminal
    clearance = np.maximum(relative_height(sensors), 0.0)
    approach = deck_point_velocity(sensors)[:, 2] - sensors["linear_velocity"][:, 2]
    excess_approach = np.maximum(approach - _GLIDE_SLOPE * clearance, 0.0)
    overspeed = np.nan_to_num(np.maximum(touchdown_vz - _LANDING_VZ, 0.0))
    shaped = (
        terminal
        - _HEIGHT_WEIGHT * clearance
        - _SPEED_WEIGHT * excess_approach
        - np.where(failed, _CRASH_SPEED_PENALTY * overspeed, 0.0)
    )
    return shaped / _SCALE if kind == "scaled" else shaped


# -- dm_control pieces. -----------------------------------------------------------------------


class _Indices:
    """Model addresses the hot path uses, resolved once per physics (named indexing is slow)."""

    def __init__(self, model: Any) -> None:
        self.layout = common.SensorLayout(model)
        actuator = mujoco.mjtObj.mjOBJ_ACTUATOR
        self.rotors = np.array([mujoco.mj_name2id(model.ptr, actuator, n) for n in _ROTORS])
        self.rotor_act = model.actuator_actadr[self.rotors]
        servos = [
            [mujoco.mj_name2id(model.ptr, actuator, n) for n in pair] for pair in _DECK_SERVOS
        ]
        self.position_servos, self.velocity_servos = np.array(servos).T
        self.vehicle = mujoco.mj_name2id(model.ptr, mujoco.mjtObj.mjOBJ_BODY, "quadrotor")


class Physics(engine.Physics):
    """Ship-landing physics: deck servos driven every physics step, touchdown detected per step."""

    _deck: waves.WaveProfile | None = None
    _deck_axes: np.ndarray = np.zeros(3)
    _mean_wind: np.ndarray = np.zeros(3)
    _gusts: waves.WaveProfile | None = None
    _rate_command: np.ndarray | None = None  # (4,) collective N, roll/pitch/yaw rate rad/s
    _index: _Indices | None = None
    _touchdown: dict[str, np.ndarray] | None = None
    _touchdown_time: float | None = None

    @property
    def index(self) -> _Indices:
        """Returns the resolved model addresses (built once per physics)."""
        if self._index is None:
            self._index = _Indices(self.model)
        return self._index

    def sensor_layout(self) -> common.SensorLayout:
        """Returns the sensordata slices by name."""
        return self.index.layout

    def sensors(self) -> dict[str, np.ndarray]:
        """Returns every sensor as a (1, dim) array (a fresh copy)."""
        return self.index.layout.split(self.data.sensordata[None].copy())

    def rotor_thrust(self) -> np.ndarray:
        """Returns the four rotors' current thrust (1, 4) in N (motor-lag states)."""
        return self.data.act[self.index.rotor_act][None].copy()

    def set_rotor_thrust_command(self, thrust: np.ndarray) -> None:
        """Sets the four rotors' thrust commands in N (order: front-left, clockwise)."""
        self.data.ctrl[self.index.rotors] = thrust

    def vehicle_position(self) -> np.ndarray:
        """Returns the vehicle's centre of mass position (3,) in m, world frame."""
        return self.named.data.sensordata["position"].copy()

    def deck_height(self) -> float:
        """Returns the deck centre's height above sea level in m."""
        return float(self.named.data.sensordata["deck_position"][2])

    def begin_episode(self, draw: EpisodeDraw, free_flight: bool) -> None:
        """Puts the deck on its wave references and the vehicle at rest above it."""
        self._deck, self._deck_axes = draw.deck, draw.deck_axes
        self._mean_wind, self._gusts = draw.mean_wind, draw.gusts if free_flight else None
        self._rate_command = None
        self._touchdown = self._touchdown_time = None
        data = self.named.data
        data.qpos[list(_DECK_JOINTS)] = 0.0
        height = _MEAN_DECK_HEIGHT + draw.start_clearance + _GEAR_DEPTH
        if free_flight:
            data.qpos["root"][:3] = (*draw.start_offset, height)
            half = draw.start_yaw / 2.0
            data.qpos["root"][3:] = (math.cos(half), 0.0, 0.0, math.sin(half))
        else:
            data.qpos["vertical"] = height
        hover = self.hover_thrust()
        data.act[list(_ROTORS)] = hover
        data.ctrl[list(_ROTORS)] = hover
        self._drive_deck()
        self._drive_wind()

    def set_rate_command(self, command: np.ndarray) -> None:
        """Sets the rate loop's command: collective thrust (N per rotor), body rates (rad/s)."""
        self._rate_command = np.asarray(command, float)

    def inertia(self) -> np.ndarray:
        """Returns the vehicle's principal moments of inertia (3,) in kg m^2."""
        return self.model.body_inertia[self.index.vehicle].copy()

    def hover_thrust(self) -> float:
        """Returns the per-rotor thrust in N that balances the vehicle's weight."""
        mass = self.named.model.body_subtreemass["quadrotor"]
        return float(mass * -self.model.opt.gravity[2] / len(_ROTORS))

    def touchdown(self) -> tuple[dict[str, np.ndarray], float] | None:
        """Returns (sensors just before the first contact, its time) or None before contact."""
        if self._touchdown is None:
            return None
        return self._touchdown, self._touchdown_time

    def _drive_wind(self) -> None:
        if self._gusts is None:
            return
        velocity = wind_velocity(self._mean_wind[None], self._gusts, np.array([self.time()]))
        self.model.opt.wind[:] = velocity[0]

    def _drive_rotors(self) -> None:
        if self._rate_command is None:
            return
        command = self._rate_command[None]
        gyro = self.data.sensordata[self.index.layout.slices["gyro"]][None]
        thrust = rotor_thrusts(command[:, 0], command[:, 1:], gyro, self.inertia())
        self.data.ctrl[self.index.rotors] = thrust[0]

    def _drive_deck(self) -> None:
        if self._deck is None:
            return
        position, velocity = deck_reference(self._deck, self._deck_axes, np.array([self.time()]))
        self.data.ctrl[self.index.position_servos] = position[0]
        self.data.ctrl[self.index.velocity_servos] = velocity[0]

    def step(self, nstep: int = 1) -> None:
        """Advances nstep physics steps, refreshing deck references and watching for contact.

        Each step follows dm_control's legacy stepping (mj_step2 then mj_step1), so sensors stay
        in sync with the state. Touch sensors computed in a step's mj_step2 see the contacts of
        the state before it, so the snapshot taken before that step is the touchdown state.
        """
        with self.check_invalid_state():
            for _ in range(nstep):
                self._drive_deck()
                self._drive_wind()
                self._drive_rotors()
                before = self.data.sensordata.copy() if self._touchdown is None else None
                time_before = self.data.time
                mujoco.mj_step2(self.model.ptr, self.data.ptr)
                mujoco.mj_step1(self.model.ptr, self.data.ptr)
                if (
                    before is not None
                    and touched(self.index.layout.split(self.data.sensordata[None]))[0]
                ):
                    self._touchdown = self.sensor_layout().split(before[None])
                    self._touchdown_time = time_before


class ShipLanding(common.OutcomeTask):
    """Land on the deck: gently, level and on the helideck, before the time limit."""

    metric_names = (
        "time_to_land_s",
        "time_to_land_below_5m_s",
        "touchdown_vz_rel_mps",
        "touchdown_vxy_rel_mps",
        "landing_error_m",
        "tilt_deg",
    )
    context_names = ("sea_state", "hs_m", "tp_s", "wind_mps")
    trajectory_key = "relative_height"

    def __init__(self, config: Config, random: Any = None) -> None:
        super().__init__(random=random)
        self._config = config
        self._below_since: float | None = None
        self._last_reason = np.array([common.REASON_INDEX["running"]])
        self._touchdown_vz = np.array([np.nan])
        self._sensors: dict[str, np.ndarray] | None = None

    def initialize_episode(self, physics: Physics) -> None:
        self.reset_outcome()
        draw = draw_episode(self.random, self._config)
        physics.begin_episode(draw, self._config.free_flight)
        self._metrics["sea_state"] = float(draw.sea_state)
        self._metrics["hs_m"] = draw.hs
        self._metrics["tp_s"] = draw.tp
        self._metrics["wind_mps"] = float(np.linalg.norm(draw.mean_wind))
        self._below_since = None
        self._last_reason = np.array([common.REASON_INDEX["running"]])
        self._touchdown_vz = np.array([np.nan])
        self._sensors = None

    def action_spec(self, physics: Physics) -> specs.BoundedArray:
        if self._config.free_flight:
            names = "collective\troll_rate\tpitch_rate\tyaw_rate"
            return specs.BoundedArray((4,), np.float64, -1.0, 1.0, name=names)
        return specs.BoundedArray((1,), np.float64, -1.0, 1.0, name="collective")

    def before_step(self, action: np.ndarray, physics: Physics) -> None:
        action = np.clip(np.asarray(action, float).reshape(-1), -1.0, 1.0)
        collective = _MAX_ROTOR_THRUST * (action[0] + 1.0) / 2.0
        if self._config.free_flight:
            physics.set_rate_command(np.concatenate([[collective], action[1:4] * _MAX_RATES]))
        else:
            physics.set_rotor_thrust_command(collective)

    def _step_sensors(self, physics: Physics) -> dict[str, np.ndarray]:
        # after_step reads the sensors once; the reward and observation of that step reuse them.
        return self._sensors if self._sensors is not None else physics.sensors()

    def after_step(self, physics: Physics) -> None:
        sensors = self._sensors = physics.sensors()
        if self._below_since is None and relative_height(sensors)[0] <= _BELOW_HEIGHT:
            self._below_since = physics.time()
        if self._reason != "running":
            return
        contact = physics.touchdown()
        if contact is not None:
            at_contact, time = contact
            metrics = touchdown_metrics(at_contact)
            self._reason = "landed" if metrics["success"][0] else "crashed"
            self._touchdown_vz = metrics["touchdown_vz_rel_mps"]
            for name in ("touchdown_vz_rel_mps", "touchdown_vxy_rel_mps", "landing_error_m"):
                self._metrics[name] = float(metrics[name][0])
            self._metrics["tilt_deg"] = float(metrics["tilt_deg"][0])
            self._metrics["time_to_land_s"] = time
            below = self._below_since if self._below_since is not None else time
            self._metrics["time_to_land_below_5m_s"] = time - min(below, time)
        elif ditched(sensors)[0]:
            self._reason = "crashed"
        elif out_of_bounds(sensors)[0]:
            self._reason = "out_of_bounds"
        self._last_reason = np.array([common.REASON_INDEX[self._reason]])

    def outcome(self, physics: Physics) -> dict[str, Any]:
        result = super().outcome(physics)
        if result["reason"] != "landed":
            result["time_to_land_s"] = result["time_to_land_below_5m_s"] = None
        return result

    def get_observation(self, physics: Physics) -> collections.OrderedDict:
        sensors = self._step_sensors(physics)
        observe = observe_full if self._config.free_flight else observe_vertical
        return common.fresh_observation(observe(sensors, physics.rotor_thrust()))

    def get_reward(self, physics: Physics) -> float:
        kind = self._config.reward
        sensors = self._step_sensors(physics)
        return float(reward(kind, sensors, self._last_reason, self._touchdown_vz)[0])


@functools.cache
def _compiled_model(task: str) -> mujoco.MjModel:
    """Returns the scene compiled for a task (cached; callers copy it)."""
    spec = mujoco.MjSpec.from_file(str(scene_path("ship_landing")))
    if task == "vertical":
        # The paper's simplified vertical dynamics: the free joint becomes a vertical slide.
        spec.delete(spec.joint("root"))
        spec.body("quadrotor").pos = [0.0, 0.0, 0.0]
        spec.body("quadrotor").add_joint(
            name="vertical", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0.0, 0.0, 1.0]
        )
        home = spec.key("home")
        home.qpos = [0.0, 0.0, 0.0, _MEAN_DECK_HEIGHT + _START_CLEARANCE + _GEAR_DEPTH]
    return spec.compile()


def _make(
    task: str,
    config: Config,
    random: Any,
    environment_kwargs: Mapping[str, Any] | None,
) -> control.Environment:
    model = _compiled_model(task)
    physics = Physics.from_model(wrapper.MjModel(mujoco.MjModel.__copy__(model)))
    return common.make_environment(
        physics,
        ShipLanding(config, random=random),
        control_timestep=_CONTROL_TIMESTEP,
        time_limit=_TIME_LIMIT,
        environment_kwargs=environment_kwargs,
    )


@SUITE.add("benchmarking")
def vertical(
    sea_state: int | None = None,
    hs: float | None = None,
    tp: float | None = None,
    gamma: float | str = 3.3,
    reward: str = "distance",
    random: Any = None,
    environment_kwargs: Mapping[str, Any] | None = None,
) -> control.Environment:
    """Returns the vertical landing task: the vehicle descends along z onto a heaving deck.

    sea_state: WMO code 0-9, or None to draw 0-6 per episode. hs, tp: override the code's
    significant wave height (m) and peak period (s). gamma: JONSWAP peak shape or "dnv".
    reward: "sparse" | "distance" | "scaled".
    """
    config = Config(sea_state=sea_state, hs=hs, tp=tp, gamma=gamma, reward=reward)
    return _make("vertical", config, random, environment_kwargs)


@SUITE.add("benchmarking")
def full(
    sea_state: int | None = None,
    hs: float | None = None,
    tp: float | None = None,
    gamma: float | str = 3.3,
    reward: str = "distance",
    wind: float | None = None,
    gusts: bool = True,
    random: Any = None,
    environment_kwargs: Mapping[str, Any] | None = None,
) -> control.Environment:
    """Returns the 6-DoF landing task: rate commands, a pitching and rolling deck, wind.

    sea_state, hs, tp, gamma, reward: as `vertical`. wind: mean wind speed in m/s (None draws
    0-6 m/s per episode); gusts: add Dryden gusts to it.
    """
    config = Config(
        sea_state=sea_state,
        hs=hs,
        tp=tp,
        gamma=gamma,
        reward=reward,
        deck_axes=(1.0, 1.0, 1.0),
        free_flight=True,
        wind=wind,
        gusts=gusts,
    )
    return _make("full", config, random, environment_kwargs)

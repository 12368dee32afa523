"""rocket: a thrust-vectored rocket landing on a moving pad (seed: the DQN rocket paper).

A 1.5 kg slender rocket (`models/rocket/rocket.xml`) with a gimballed 30 N engine, left/right
RCS thrusters on the nose and four landing legs descends onto a 2 m pad that slides along a
rail at 0.6 m/s, reversing at the ends of its track. The paper's linear drag, 0.15 N per m/s of
airspeed, acts at the airframe's centre of mass through three world-axis actuators of the model
(force 0.15 (wind - v) per axis; their ctrl is the wind, which the `wind` kwarg sets). An
episode ends at the first contact between the rocket and anything: a touchdown is "landed"
when, in the state just before contact, |vz - vz_pad| < 1.2 m/s, |vx - vx_pad| < 0.8 m/s (the
horizontal norm in 3-D), the horizontal distance to the pad centre is < 0.5 m and the tilt
< 10 deg; otherwise "crashed". Leaving the box |x|, |y| <= 20 m, altitude <= 30 m is
"out_of_bounds"; the 20 s limit (the paper's 1000 steps) is "timeout".

Task logic (observations, rewards, touchdown classification, pad drive, episode draws) is
written as functions over arrays with a leading world axis, run by `RocketWorlds`, which keeps
every episode's state (pad direction, thruster commands, impulse, touchdown, outcome) for N
worlds: the dm_control task below runs one world of it, the batched env (mjland.batch) N.

Frames and signs (ENU, z up). The planar tasks move in the x-z plane (slide x, slide z and a
hinge about +y replace the free joint). `theta` is the rotation about +y: positive tilts the nose
towards +x (clockwise in the `chase` and `fixed` views, which look along +y). `y` in the paper's
vector is the altitude: the gap between the bottom of the feet and the pad deck's height when
the rocket is upright (0 standing on the pad).

Task `discrete` (the paper's setup), action DiscreteArray(4):

| value | name | effect |
|---|---|---|
| 0 | none | all thrusters off |
| 1 | left RCS | 1 N from the nose's left (-x) side, pushing it to +x: theta increases |
| 2 | right RCS | 1 N from the nose's right (+x) side, pushing it to -x: theta decreases |
| 3 | main | full main thrust (30 N) along the body axis, gimbal centred |

Task `gimbal` (planar), action (2,) in [-1, 1]:

| index | name | meaning |
|---|---|---|
| 0 | throttle | main thrust T = T_max (a + 1) / 2 |
| 1 | gimbal | nozzle angle 15 deg x a about +y: a > 0 pushes the tail to +x, so theta decreases |

Task `gimbal_3d` (free body), action (4,) in [-1, 1]:

| index | name | meaning |
|---|---|---|
| 0 | throttle | main thrust T = T_max (a + 1) / 2 |
| 1 | gimbal_x | nozzle 15 deg x a about body +x: tail pushed to body -y, torque about +x < 0 |
| 2 | gimbal_y | nozzle 15 deg x a about body +y: tail pushed to body +x, torque about +y < 0 |
| 3 | roll | roll RCS couple, 0.024 N m x a about the body axis (+z, towards the nose) |

Observations of the planar tasks (`gimbal` adds `gimbal_angle`):

| key | shape | unit | meaning |
|---|---|---|---|
| rocket | (6,) | m, m/s, rad, rad/s | the paper's [x, y, vx, vy, theta, omega], y the altitude |
| pad | (2,) | m, m/s | pad centre position x_t and velocity along the track |
| gimbal_angle | (1,) | rad | the nozzle's actual angle (the servo lags its command) |

Observation of `gimbal_3d`:

| key | shape | unit | meaning |
|---|---|---|---|
| position | (3,) | m | x, y and altitude |
| velocity | (3,) | m/s | world-frame velocity of the centre of mass |
| orientation | (9,) | - | body-to-world rotation matrix, row-major (column 3: the body axis) |
| angular_velocity | (3,) | rad/s | body frame (gyro) |
| gimbal_angle | (2,) | rad | actual nozzle angles about body x and y |
| pad | (2,) | m, m/s | pad centre position x_t and velocity along the track (pad y is 0) |

Rewards: `shaped` is the paper's Eq. 4, R = -|x - x_t| - (0.3 |vx| + 0.5 |vy|) - 0.1 |y| - 0.05
+ delta, with delta = +500 on landing and -200 on a crash or leaving the box, paid once on the
terminal step (a timeout pays none). In 3-D |x - x_t| is the horizontal distance to the pad
centre, |vx| the horizontal speed and |vy| the vertical one. `plain` is delta alone. The shaping
uses the rocket's own velocities, as the paper writes them (the landing test uses velocities
relative to the pad).

Episode start (DESIGN.md 3.2): altitude 15 m, x 3 m, vz -2 m/s, upright and at rest otherwise;
`init_noise` (default 0.1) draws each quantity uniformly within +-init_noise of its nominal
value, and of a floor scale for the zero-valued ones: vx, vy 2 m/s; y 3 m; pitch and roll
10 deg; yaw 180 deg; angular rates 1 rad/s; the pad's start 3 m. The pad's direction is
+x or -x with equal odds.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Mapping, Sequence
from typing import Any

import mujoco
import numpy as np
from dm_control.mujoco import engine, wrapper
from dm_control.rl import control
from dm_control.utils import containers
from dm_env import specs

from mjland.models import scene_path
from mjland.tasks import common

SUITE = containers.TaggedTasks()

_CONTROL_TIMESTEP = 0.02  # (Seconds) two 0.01 s physics steps
_TIME_LIMIT = 20.0  # (Seconds) the paper's 1000 steps of 0.02 s
_GIMBAL_LIMIT = np.radians(15.0)  # (rad) DESIGN.md 3.2
_PAD_SPEED = 0.6  # (m/s) the paper's target speed
_TRACK_END = 5.0  # (m) the pad centre reverses at +-5 m (the rail in landing_pad.xml)
_GEAR_DEPTH = 0.64  # (m) centre of mass to the bottom of the feet (rocket.xml)
_PAD_HEIGHT = 0.2  # (m) pad deck above the ground (landing_pad.xml)
_BOUNDS_HALF_WIDTH = 20.0  # (m) |x| and |y| limit of the flight box
_BOUNDS_TOP = 30.0  # (m) altitude limit of the flight box (twice the start)

# Nominal start (DESIGN.md 3.2) and the floors that scale `init_noise` for zero-valued entries.
_START_ALTITUDE = 15.0  # (m)
_START_OFFSET = 3.0  # (m) x of the rocket; the pad starts near 0
_START_VZ = -2.0  # (m/s)
_FLOOR_SPEED = 2.0  # (m/s) for vx, vy: the nominal speed
_FLOOR_OFFSET = 3.0  # (m) for y and the pad's start: the nominal offset
_FLOOR_TILT = np.radians(10.0)  # (rad) for pitch and roll: the landing tilt limit
_FLOOR_YAW = np.pi  # (rad) for yaw
_FLOOR_RATE = 1.0  # (rad/s) for angular rates

# Touchdown limits (DESIGN.md 3.2, the paper's success test plus a tilt limit).
_LANDING_VZ = 1.2  # (m/s) |vertical velocity relative to the pad|
_LANDING_VX = 0.8  # (m/s) |horizontal velocity relative to the pad|
_LANDING_ERROR = 0.5  # (m) horizontal distance from the pad centre
_LANDING_TILT = 10.0  # (deg) between the body axis and the vertical

# Rewards: the paper's Eq. 4.
REWARDS = ("shaped", "plain")
_LANDED_BONUS = 500.0  # (-) delta on landing
_CRASH_PENALTY = 200.0  # (-) subtracted on a crash or leaving the box
_ERROR_WEIGHT = 1.0  # (1/m) per metre from the pad centre, per step
_VX_WEIGHT = 0.3  # (1/(m/s)) per m/s of horizontal speed
_VY_WEIGHT = 0.5  # (1/(m/s)) per m/s of vertical speed
_ALTITUDE_WEIGHT = 0.1  # (1/m) per metre of altitude
_STEP_PENALTY = 0.05  # (-) per step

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
_FLAME_LENGTH = 0.36  # (m) flame length at full throttle (rocket.xml)
_PLUME_ALPHA = 0.8  # (-) RCS plume opacity when firing (visual only)


@dataclasses.dataclass(frozen=True)
class Config:
    """Task keyword arguments, validated once."""

    reward: str = "shaped"
    init_noise: float = 0.1
    mass_scale: float = 1.0
    thrust_scale: float = 1.0
    pad_speed: float = _PAD_SPEED
    wind: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        if self.reward not in REWARDS:
            raise ValueError(f"unknown reward {self.reward!r}; known: {', '.join(REWARDS)}")
        for name, low, high in (
            ("init_noise", 0.0, 1.0),
            ("mass_scale", 1e-3, 100.0),
            ("thrust_scale", 0.0, 100.0),
            ("pad_speed", 0.0, 5.0),
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ValueError(f"{name} must be a number, got {value!r}")
            if not low <= value <= high:
                raise ValueError(f"{name} must be in [{low:g}, {high:g}], got {value!r}")


def _wind(value: float | Sequence[float], planar: bool) -> tuple[float, float]:
    """Returns the horizontal wind (wx, wy) in m/s from a number (along x) or a pair."""
    if isinstance(value, int | float) and not isinstance(value, bool):
        return (float(value), 0.0)
    pair = isinstance(value, Sequence) and not isinstance(value, str) and len(value) == 2
    if pair and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value):
        if planar and value[1] != 0:
            raise ValueError(f"the planar tasks take wind along x only, got {value!r}")
        return (float(value[0]), float(value[1]))
    raise ValueError(f"wind must be a speed along x (m/s) or a pair [wx, wy], got {value!r}")


@dataclasses.dataclass(frozen=True)
class EpisodeDraw:
    """Everything random about one episode, drawn at its start from the task RNG."""

    position: np.ndarray  # (3,) centre of mass, m
    velocity: np.ndarray  # (3,) m/s
    euler: np.ndarray  # (3,) roll, pitch, yaw in rad (intrinsic z-y-x)
    angular_velocity: np.ndarray  # (3,) body frame, rad/s
    pad_position: float  # (m) pad centre along the track
    pad_direction: float  # (-) +1 or -1


# -- Array functions: every argument and result has a leading world axis N. ------------------


def draw_episode(random: Any, config: Config) -> EpisodeDraw:
    """Returns one world's start state: the nominal start jittered by `init_noise`."""
    noise = config.init_noise

    def jitter(nominal: float, floor: float, size: int = 1) -> np.ndarray:
        scale = abs(nominal) if nominal else floor
        return nominal + noise * scale * random.uniform(-1.0, 1.0, size)

    x = jitter(_START_OFFSET, 0.0)
    y = jitter(0.0, _FLOOR_OFFSET)
    altitude = jitter(_START_ALTITUDE, 0.0)
    vx, vy = jitter(0.0, _FLOOR_SPEED, 2)
    vz = jitter(_START_VZ, 0.0)
    roll, pitch = jitter(0.0, _FLOOR_TILT, 2)
    yaw = jitter(0.0, _FLOOR_YAW)
    rates = jitter(0.0, _FLOOR_RATE, 3)
    pad = jitter(0.0, _FLOOR_OFFSET)
    direction = 1.0 if random.randint(2) else -1.0
    return EpisodeDraw(
        position=np.array([x[0], y[0], altitude[0] + _GEAR_DEPTH + _PAD_HEIGHT]),
        velocity=np.array([vx, vy, vz[0]]),
        euler=np.array([roll, pitch, yaw[0]]),
        angular_velocity=rates,
        pad_position=float(pad[0]),
        pad_direction=direction,
    )


def euler_to_quat(euler: np.ndarray) -> np.ndarray:
    """Returns quaternions (N, 4) of intrinsic z-y-x rotations (roll, pitch, yaw) (N, 3)."""
    half = 0.5 * np.asarray(euler, float)
    cr, cp, cy = np.cos(half).T
    sr, sp, sy = np.sin(half).T
    return np.stack(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ],
        axis=1,
    )


def rotation_matrix(quat: np.ndarray) -> np.ndarray:
    """Returns body-to-world rotation matrices (N, 3, 3) of quaternions (N, 4)."""
    w, x, y, z = np.asarray(quat, float).T
    matrix = np.empty((len(w), 3, 3))
    matrix[:, 0, 0] = 1 - 2 * (y * y + z * z)
    matrix[:, 0, 1] = 2 * (x * y - w * z)
    matrix[:, 0, 2] = 2 * (x * z + w * y)
    matrix[:, 1, 0] = 2 * (x * y + w * z)
    matrix[:, 1, 1] = 1 - 2 * (x * x + z * z)
    matrix[:, 1, 2] = 2 * (y * z - w * x)
    matrix[:, 2, 0] = 2 * (x * z - w * y)
    matrix[:, 2, 1] = 2 * (y * z + w * x)
    matrix[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return matrix


def body_axis(sensors: Mapping[str, np.ndarray]) -> np.ndarray:
    """Returns the world-frame direction (N, 3) of the body axis (towards the nose)."""
    w, x, y, z = sensors["orientation"].T
    return np.stack([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)], axis=1)


def pitch_angle(sensors: Mapping[str, np.ndarray]) -> np.ndarray:
    """Returns theta (N,): the body axis's rotation about +y, positive towards +x."""
    axis = body_axis(sensors)
    return np.arctan2(axis[:, 0], axis[:, 2])


def tilt_deg(sensors: Mapping[str, np.ndarray]) -> np.ndarray:
    """Returns the angle (N,) between the body axis and the vertical, in degrees."""
    return np.degrees(np.arccos(np.clip(body_axis(sensors)[:, 2], -1.0, 1.0)))


def altitude(sensors: Mapping[str, np.ndarray]) -> np.ndarray:
    """Returns the altitude (N,): feet above the pad deck's height when upright, in m."""
    return sensors["position"][:, 2] - _GEAR_DEPTH - sensors["pad_position"][:, 2]


def horizontal_error(sensors: Mapping[str, np.ndarray]) -> np.ndarray:
    """Returns the horizontal distance (N,) from the centre of mass to the pad centre, in m."""
    return np.linalg.norm(sensors["position"][:, :2] - sensors["pad_position"][:, :2], axis=1)


def pad_reference(
    pad_x: np.ndarray, direction: np.ndarray, speed: float
) -> tuple[np.ndarray, np.ndarray]:
    """Returns the pad drive's velocity reference and direction (N,), reversed at the ends."""
    direction = np.where(direction * pad_x >= _TRACK_END, -direction, direction)
    return direction * speed, direction


def commands(task: str, action: np.ndarray) -> np.ndarray:
    """Returns actuator commands (N, 6) from actions: throttle (0-1), gimbal x, gimbal y (rad),
    RCS left, RCS right (0-1) and roll RCS (-1 to 1)."""
    out = np.zeros((len(action), 6))
    if task == "discrete":
        choice = np.asarray(action).reshape(len(action)).astype(int)
        out[:, 0] = choice == 3
        out[:, 3] = choice == 1
        out[:, 4] = choice == 2
        return out
    action = np.clip(np.asarray(action, float), -1.0, 1.0)
    out[:, 0] = (action[:, 0] + 1.0) / 2.0
    if task == "gimbal":
        out[:, 2] = _GIMBAL_LIMIT * action[:, 1]
    else:
        out[:, 1:3] = _GIMBAL_LIMIT * action[:, 1:3]
        out[:, 5] = action[:, 3]
    return out


def thrust_magnitude(forces: np.ndarray, jets: np.ndarray) -> np.ndarray:
    """Returns the sum of the thrusters' forces (N,) in N from actuator forces (N, k).

    `jets` (k,) counts the thrusters behind each actuator (the roll couple has two).
    """
    total = np.abs(forces[:, 0]) * jets[0]
    for k in range(1, len(jets)):  # left to right, so every world sums in the same order
        total = total + np.abs(forces[:, k]) * jets[k]
    return total


def observe_planar(sensors: Mapping[str, np.ndarray], gimbal: bool) -> dict[str, np.ndarray]:
    """Returns the planar observation (tables in the module docstring) for N worlds."""
    position, velocity = sensors["position"], sensors["linear_velocity"]
    rocket = np.stack(
        [
            position[:, 0],
            altitude(sensors),
            velocity[:, 0],
            velocity[:, 2],
            pitch_angle(sensors),
            sensors["gyro"][:, 1],
        ],
        axis=1,
    )
    observation = {"rocket": rocket, "pad": _pad(sensors)}
    if gimbal:
        observation["gimbal_angle"] = sensors["gimbal_y_angle"]
    return observation


def observe_3d(sensors: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Returns the `gimbal_3d` observation (table in the module docstring) for N worlds."""
    position = sensors["position"].copy()
    position[:, 2] = altitude(sensors)
    rotation = rotation_matrix(sensors["orientation"])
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
    return np.stack([sensors["pad_position"][:, 0], sensors["pad_velocity"][:, 0]], axis=1)


def touched(touch: np.ndarray) -> np.ndarray:
    """Returns whether the rocket touches anything (N,) from its touch sensors' readings (N, k)."""
    return np.any(touch > 0, axis=1)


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
    horizontal = np.max(np.abs(sensors["position"][:, :2]), axis=1) > _BOUNDS_HALF_WIDTH
    return horizontal | (altitude(sensors) > _BOUNDS_TOP)


def reward(kind: str, sensors: Mapping[str, np.ndarray], reason: np.ndarray) -> np.ndarray:
    """Returns the reward (N,) of the step that produced `sensors`.

    `reason` holds indices into common.REASONS for the episode's state after this step; delta
    (+500 landed, -200 crashed or out of bounds) is paid on that step only, since the episode
    ends there.
      shaped: the paper's Eq. 4, -|x - x_t| - (0.3 |vx| + 0.5 |vy|) - 0.1 |y| - 0.05 + delta.
      plain:  delta alone.
    """
    landed = reason == common.REASON_INDEX["landed"]
    failed = (reason == common.REASON_INDEX["crashed"]) | (
        reason == common.REASON_INDEX["out_of_bounds"]
    )
    delta = np.where(landed, _LANDED_BONUS, 0.0) - np.where(failed, _CRASH_PENALTY, 0.0)
    if kind == "plain":
        return delta
    velocity = sensors["linear_velocity"]
    return (
        -_ERROR_WEIGHT * horizontal_error(sensors)
        - (
            _VX_WEIGHT * np.linalg.norm(velocity[:, :2], axis=1)
            + _VY_WEIGHT * np.abs(velocity[:, 2])
        )
        - _ALTITUDE_WEIGHT * np.abs(altitude(sensors))
        - _STEP_PENALTY
        + delta
    )


# -- dm_control pieces. -----------------------------------------------------------------------


class _Indices:
    """Model addresses the hot path uses, resolved once per model (named indexing is slow)."""

    def __init__(self, model: Any) -> None:
        model = getattr(model, "ptr", model)
        self.layout = common.SensorLayout(model)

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
        self.planar = find(joint, "pitch") >= 0
        if self.planar:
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
        self.touch = np.array([self.layout.slices[name].start for name in _TOUCH])
        # Thruster force sensors the task's model has, and the jets behind each.
        thrusters = [name for name in _THRUSTERS if f"{name}_force" in self.layout.slices]
        self.thrust = np.array([self.layout.slices[f"{n}_force"].start for n in thrusters])
        self.jets = np.array([_RCS_ROLL_THRUSTERS if n == "rcs_roll" else 1.0 for n in thrusters])
        # Flame and plumes, in the command slots' order of throttle, left and right.
        self.flames = np.array([find(geom, n) for n in ("flame", "plume_left", "plume_right")])
        self.flame_alpha = np.array([_FLAME_ALPHA, _PLUME_ALPHA, _PLUME_ALPHA])
        flame = self.flames[0]
        self.nozzle_exit = model.geom_pos[flame, 2] + model.geom_size[flame, 1]


class RocketWorlds(common.Worlds):
    """N rocket worlds: their pad drive, thruster commands, impulse and touchdowns.

    Every method works on all N worlds at once through common.SimArrays; the dm_control task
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

    def __init__(self, task: str, config: Config, model: Any, num_worlds: int) -> None:
        super().__init__(num_worlds)
        self.task, self.config = task, config
        self.index = _Indices(model)
        self.timestep = float(getattr(model, "ptr", model).opt.timestep)
        self.pad_speed = float(config.pad_speed)
        self.wind = np.asarray(config.wind, float)  # (2,) m/s, the same in every world
        self.pad_direction = np.ones(num_worlds)  # (-) +1 towards +x, -1 towards -x
        self.command = np.zeros((num_worlds, 6))  # see `commands`
        self.impulse = np.zeros(num_worlds)  # (N s) total thrust impulse of the episode
        self.touchdown = np.full((num_worlds, self.index.layout.size), np.nan)
        self.touchdown_time = np.full(num_worlds, np.nan)  # (s) NaN before the first contact
        self.just_ended = np.zeros(num_worlds, dtype=bool)  # episodes this step ended

    def begin(self, sim: common.SimArrays, ids: np.ndarray, draws: list[EpisodeDraw]) -> None:
        """Starts episodes in worlds `ids`: the rocket and the pad in their drawn start state."""
        index, ids = self.index, np.asarray(ids)
        self.clear(ids)
        position = np.array([draw.position for draw in draws]).reshape(len(ids), 3)
        velocity = np.array([draw.velocity for draw in draws]).reshape(len(ids), 3)
        euler = np.array([draw.euler for draw in draws]).reshape(len(ids), 3)
        rates = np.array([draw.angular_velocity for draw in draws]).reshape(len(ids), 3)
        direction = np.array([draw.pad_direction for draw in draws], float)
        rows = ids[:, None]
        if index.planar:
            sim.qpos[rows, index.rocket_qpos] = np.stack(
                [position[:, 0], position[:, 2], euler[:, 1]], axis=1
            )
            sim.qvel[rows, index.rocket_qvel] = np.stack(
                [velocity[:, 0], velocity[:, 2], rates[:, 1]], axis=1
            )
        else:
            sim.qpos[rows, index.rocket_qpos] = np.concatenate(
                [position, euler_to_quat(euler)], axis=1
            )
            sim.qvel[rows, index.rocket_qvel] = np.concatenate([velocity, rates], axis=1)
        pad_velocity = direction * self.pad_speed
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

    def set_commands(self, sim: common.SimArrays, command: np.ndarray) -> None:
        """Sets every world's thruster and gimbal actuators from commands (N, 6) (see
        `commands`)."""
        self.command[:] = command
        sim.ctrl[:, self.index.command_actuators] = command[:, self.index.command_slots]

    def apply_action(self, sim: common.SimArrays, action: np.ndarray) -> None:
        """Turns every world's action into thruster and gimbal commands.

        `discrete` takes (N,) integers (or one world's scalar), the others (N, k) in [-1, 1].
        The commands hold for the whole control step.
        """
        action = np.asarray(action).reshape(self.num_worlds, -1)
        self.set_commands(sim, commands(self.task, action))

    def drive(self, sim: common.SimArrays) -> None:
        """Sets every world's pad drive reference for one physics step, reversing at the ends.

        The reference comes from the sensors of the state the step integrates (those read
        before mj_step2, or before the batch's step).
        """
        index = self.index
        reference, self.pad_direction = pad_reference(
            sim.sensordata[:, index.pad_x], self.pad_direction, self.pad_speed
        )
        sim.ctrl[:, index.pad_drive] = reference

    def blow(self, sim: common.SimArrays) -> None:
        """Nothing to do: the rocket's wind is its drag actuators' ctrl, constant per episode.

        (MuJoCo's fluid model, which reads `opt.wind` in the velocity stage, is off here.)
        """

    def watch(self, sim: common.SimArrays, before: np.ndarray, time_before: np.ndarray) -> None:
        """Integrates the thrust impulse and keeps, for worlds touching anything for the first
        time, the state before the step.

        Touch and actuator-force sensors come from the step's mj_step2: they describe the
        state before the step, whose snapshot `before` is therefore the touchdown state.
        """
        index, sensordata = self.index, sim.sensordata
        thrust = thrust_magnitude(sensordata[:, index.thrust], index.jets)
        self.impulse += thrust * self.timestep
        first = touched(sensordata[:, index.touch]) & np.isnan(self.touchdown_time)
        if first.any():
            self.touchdown[first] = before[first]
            self.touchdown_time[first] = time_before[first]

    def judge(self, sim: common.SimArrays) -> None:
        """Classifies the running worlds after a control step: landed, crashed, out of bounds."""
        was_running = self.running()
        self.values["impulse_Ns"][:] = self.impulse
        contact = was_running & ~np.isnan(self.touchdown_time)
        if contact.any():
            ids = np.flatnonzero(contact)
            metrics = touchdown_metrics(self.index.layout.split(self.touchdown[ids]))
            self.reason[ids] = np.where(
                metrics["success"], common.REASON_INDEX["landed"], common.REASON_INDEX["crashed"]
            )
            for name in self._TOUCHDOWN_METRICS:
                self.values[name][ids] = metrics[name]
        sensors = self.index.layout.split(sim.sensordata)
        left = was_running & ~contact & out_of_bounds(sensors)
        self.reason[left] = common.REASON_INDEX["out_of_bounds"]
        self.just_ended = was_running & ~self.running()

    def observe(self, sim: common.SimArrays) -> dict[str, np.ndarray]:
        """Returns the task's observation arrays for every world."""
        sensors = self.index.layout.split(sim.sensordata)
        if self.task == "gimbal_3d":
            return observe_3d(sensors)
        return observe_planar(sensors, gimbal=self.task == "gimbal")

    def reward(self, sim: common.SimArrays) -> np.ndarray:
        """Returns every world's reward (N,) for the step just judged.

        The terminal bonus or penalty is paid only in the step that ended the episode.
        """
        sensors = self.index.layout.split(sim.sensordata)
        reason = np.where(self.just_ended, self.reason, common.REASON_INDEX["running"])
        return reward(self.config.reward, sensors, reason)


class Physics(engine.Physics):
    """Rocket physics: one world of RocketWorlds, its pad driven every physics step."""

    worlds: RocketWorlds | None = None
    _sim: common.SimArrays | None = None
    _index: _Indices | None = None

    def sim(self) -> common.SimArrays:
        """Returns this physics as a single world of arrays (views, built once)."""
        if self._sim is None:
            self._sim = common.SimArrays.of_physics(self)
        return self._sim

    @property
    def index(self) -> _Indices:
        """Returns the resolved model addresses (built once per physics)."""
        if self.worlds is not None:
            return self.worlds.index
        if self._index is None:
            self._index = _Indices(self.model)
        return self._index

    def sensors(self) -> dict[str, np.ndarray]:
        """Returns every sensor as a (1, dim) array (a fresh copy)."""
        return self.index.layout.split(self.data.sensordata[None].copy())

    def rocket_mass(self) -> float:
        """Returns the rocket's total mass (airframe and nozzle) in kg."""
        return float(self.model.body_subtreemass[self.index.rocket])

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
        return self.model.body_inertia[self.index.rocket].copy()

    def track_end(self) -> float:
        """Returns where the pad centre reverses, in m from the track's middle."""
        return _TRACK_END

    def pad_speed(self) -> float:
        """Returns the pad's speed along its track in m/s."""
        return _PAD_SPEED if self.worlds is None else self.worlds.pad_speed

    def pad_direction(self) -> float:
        """Returns the pad's current direction of travel (+1 towards +x, -1 towards -x)."""
        return 1.0 if self.worlds is None else float(self.worlds.pad_direction[0])

    def wind(self) -> np.ndarray:
        """Returns the horizontal wind (2,) in m/s."""
        return np.zeros(2) if self.worlds is None else self.worlds.wind.copy()

    def impulse(self) -> float:
        """Returns the total thrust impulse of the episode so far in N s."""
        return 0.0 if self.worlds is None else float(self.worlds.impulse[0])

    def set_commands(self, command: np.ndarray) -> None:
        """Sets the actuators from one world's commands (6,) (see `commands`)."""
        self.worlds.set_commands(self.sim(), np.asarray(command, float).reshape(1, 6))
        self.show_thrusters()

    def show_thrusters(self) -> None:
        """Shows the plumes while firing and grows the flame with the throttle (visual only)."""
        index, command = self.index, self.worlds.command[0]
        self.model.geom_rgba[index.flames, 3] = index.flame_alpha * command[[0, 3, 4]]
        half = 0.5 * _FLAME_LENGTH * max(command[0], 0.05)
        self.model.geom_size[index.flames[0], 1] = half
        self.model.geom_pos[index.flames[0], 2] = index.nozzle_exit - half

    def touchdown(self) -> dict[str, np.ndarray] | None:
        """Returns the sensors just before the first contact, or None before contact."""
        if self.worlds is None or np.isnan(self.worlds.touchdown_time[0]):
            return None
        return self.index.layout.split(self.worlds.touchdown[:1].copy())

    def after_reset(self) -> None:
        """Computes the first observation as dm_control does, then readies the first step.

        dm_control's forward runs with actuation disabled, which leaves actuator_velocity at
        zero; legacy stepping would start the first mj_step2 from it (no drag, and a pad drive
        kick, in the first physics step). mj_step1 with actuation on recomputes the position
        and velocity stages (the sensors it refreshes read the same), so the first step is the
        whole mj_step the batched env takes after its reset.
        """
        super().after_reset()
        mujoco.mj_step1(self.model.ptr, self.data.ptr)

    def step(self, nstep: int = 1) -> None:
        """Advances nstep physics steps, driving the pad and watching for contact.

        Each step follows dm_control's legacy stepping (mj_step2 then mj_step1), so the
        sensors read before mj_step2 describe the state being integrated: the pad's reference
        is computed from them. Touch sensors computed in a step's mj_step2 see the contacts of
        the state before it, so the snapshot taken before that step is the touchdown state;
        the thrusters' forces it reports are those of that step. The batched env runs the same
        drive / blow / watch around its steps.
        """
        sim, worlds = self.sim(), self.worlds
        model, data = self.model.ptr, self.data.ptr
        with self.check_invalid_state():
            for _ in range(nstep):
                worlds.drive(sim)
                before, time_before = sim.sensordata.copy(), sim.time()
                mujoco.mj_step2(model, data)
                worlds.blow(sim)
                mujoco.mj_step1(model, data)
                worlds.watch(sim, before, time_before)


class RocketLanding(common.WorldsTask):
    """Land on the moving pad: slowly, upright and near its centre, before the time limit."""

    metric_names = RocketWorlds.metric_names
    context_names = RocketWorlds.context_names
    video_camera = "chase"

    def __init__(self, task: str, config: Config, random: Any = None) -> None:
        super().__init__(random=random)
        self._task = task
        self.config = config
        self.trajectory_key = "position" if task == "gimbal_3d" else "rocket"

    def make_worlds(self, model: Any, num_worlds: int) -> RocketWorlds:
        """Returns the task's logic for N worlds of `model` (the batched env's entry point)."""
        return RocketWorlds(self._task, self.config, model, num_worlds)

    def draw_episode(self, random: Any) -> EpisodeDraw:
        """Returns one episode's draw from `random` (the batched env's entry point)."""
        return draw_episode(random, self.config)

    def action_spec(self, physics: Physics) -> specs.Array:
        if self._task == "discrete":
            return specs.DiscreteArray(4, dtype=np.int64, name="thrusters")
        if self._task == "gimbal":
            return specs.BoundedArray((2,), np.float64, -1.0, 1.0, name="throttle_gimbal")
        return specs.BoundedArray((4,), np.float64, -1.0, 1.0, name="throttle_gimbal_xy_roll")


@functools.cache
def _compiled_model(task: str, mass_scale: float, thrust_scale: float) -> mujoco.MjModel:
    """Returns the scene compiled for a task and its scalings (cached; callers copy it)."""
    spec = mujoco.MjSpec.from_file(str(scene_path("rocket")))
    for name in ("rocket", "nozzle"):
        body = spec.body(name)
        body.mass *= mass_scale
        body.inertia = [value * mass_scale for value in body.inertia]
    for name in _THRUSTERS:
        spec.actuator(name).gainprm[0] *= thrust_scale
    if task != "gimbal_3d":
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
        start_z = _START_ALTITUDE + _GEAR_DEPTH + _PAD_HEIGHT
        home.qpos = [_START_OFFSET, start_z, 0.0, 0.0, 0.0]  # x, z, pitch, gimbal_y, pad
        home.qvel = [0.0, _START_VZ, 0.0, 0.0, _PAD_SPEED]
        home.ctrl = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, _PAD_SPEED]  # ..., drag x/z, pad drive
    return spec.compile()


def _make(
    task: str,
    config: Config,
    random: Any,
    environment_kwargs: Mapping[str, Any] | None,
) -> control.Environment:
    model = _compiled_model(task, float(config.mass_scale), float(config.thrust_scale))
    physics = Physics.from_model(wrapper.MjModel(mujoco.MjModel.__copy__(model)))
    return common.make_environment(
        physics,
        RocketLanding(task, config, random=random),
        control_timestep=_CONTROL_TIMESTEP,
        time_limit=_TIME_LIMIT,
        environment_kwargs=environment_kwargs,
    )


def _config(task: str, wind: float | Sequence[float], **kwargs: Any) -> Config:
    return Config(wind=_wind(wind, planar=task != "gimbal_3d"), **kwargs)


@SUITE.add("benchmarking")
def discrete(
    reward: str = "shaped",
    init_noise: float = 0.1,
    mass_scale: float = 1.0,
    thrust_scale: float = 1.0,
    pad_speed: float = _PAD_SPEED,
    wind: float = 0.0,
    random: Any = None,
    environment_kwargs: Mapping[str, Any] | None = None,
) -> control.Environment:
    """Returns the paper's task: planar flight with four discrete thruster actions.

    reward: "shaped" (Eq. 4) | "plain". init_noise: start jitter as a fraction. mass_scale,
    thrust_scale: multiply the rocket's mass and inertia / every thruster's force. pad_speed:
    m/s along the track. wind: air speed along x in m/s (acts through the linear drag).
    """
    config = _config(
        "discrete",
        wind,
        reward=reward,
        init_noise=init_noise,
        mass_scale=mass_scale,
        thrust_scale=thrust_scale,
        pad_speed=pad_speed,
    )
    return _make("discrete", config, random, environment_kwargs)


@SUITE.add("benchmarking")
def gimbal(
    reward: str = "shaped",
    init_noise: float = 0.1,
    mass_scale: float = 1.0,
    thrust_scale: float = 1.0,
    pad_speed: float = _PAD_SPEED,
    wind: float = 0.0,
    random: Any = None,
    environment_kwargs: Mapping[str, Any] | None = None,
) -> control.Environment:
    """Returns planar flight with a continuous throttle and the engine gimbal.

    Keyword arguments as for `discrete`.
    """
    config = _config(
        "gimbal",
        wind,
        reward=reward,
        init_noise=init_noise,
        mass_scale=mass_scale,
        thrust_scale=thrust_scale,
        pad_speed=pad_speed,
    )
    return _make("gimbal", config, random, environment_kwargs)


@SUITE.add("benchmarking")
def gimbal_3d(
    reward: str = "shaped",
    init_noise: float = 0.1,
    mass_scale: float = 1.0,
    thrust_scale: float = 1.0,
    pad_speed: float = _PAD_SPEED,
    wind: float | Sequence[float] = 0.0,
    random: Any = None,
    environment_kwargs: Mapping[str, Any] | None = None,
) -> control.Environment:
    """Returns free flight with throttle, a two-axis gimbal and the roll RCS.

    Keyword arguments as for `discrete`; wind may also be a pair [wx, wy] in m/s.
    """
    config = _config(
        "gimbal_3d",
        wind,
        reward=reward,
        init_noise=init_noise,
        mass_scale=mass_scale,
        thrust_scale=thrust_scale,
        pad_speed=pad_speed,
    )
    return _make("gimbal_3d", config, random, environment_kwargs)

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
    """Model addresses the hot path uses, resolved once per model (named indexing is slow)."""

    def __init__(self, model: Any) -> None:
        model = getattr(model, "ptr", model)
        self.layout = common.SensorLayout(model)

        def find(kind: Any, name: str) -> int:
            return mujoco.mj_name2id(model, kind, name)

        actuator, joint = mujoco.mjtObj.mjOBJ_ACTUATOR, mujoco.mjtObj.mjOBJ_JOINT
        self.rotors = np.array([find(actuator, name) for name in _ROTORS])
        self.rotor_act = model.actuator_actadr[self.rotors]
        servos = [[find(actuator, name) for name in pair] for pair in _DECK_SERVOS]
        self.position_servos, self.velocity_servos = np.array(servos).T
        self.deck_qpos = model.jnt_qposadr[[find(joint, name) for name in _DECK_JOINTS]]
        self.vertical = find(joint, "vertical") >= 0
        root = find(joint, "vertical" if self.vertical else "root")
        self.vehicle_qpos = model.jnt_qposadr[root]
        vehicle = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "quadrotor")
        self.inertia = model.body_inertia[vehicle].copy()
        self.hover = float(model.body_subtreemass[vehicle] * -model.opt.gravity[2] / len(_ROTORS))


class ShipLandingWorlds(common.Worlds):
    """N ship-landing worlds: their deck motion, wind, rate commands and touchdowns.

    Every method works on all N worlds at once through common.SimArrays; the dm_control task
    runs N = 1 and the batched env N, so both step through exactly this code.
    """

    metric_names = (
        "time_to_land_s",
        "time_to_land_below_5m_s",
        "touchdown_vz_rel_mps",
        "touchdown_vxy_rel_mps",
        "landing_error_m",
        "tilt_deg",
    )
    context_names = ("sea_state", "hs_m", "tp_s", "wind_mps")

    def __init__(self, config: Config, model: Any, num_worlds: int) -> None:
        super().__init__(num_worlds)
        self.config = config
        self.index = _Indices(model)
        self.draws: list[EpisodeDraw | None] = [None] * num_worlds
        # Deck references and gusts are evaluated by phasor rotation, one step at a time, and
        # only for the deck axes the task moves.
        self.deck_series = np.flatnonzero(config.deck_axes)
        timestep = model.opt.timestep
        self.deck_waves = waves.RunningWaves(
            num_worlds, len(self.deck_series), _WAVE_COMPONENTS, timestep
        )
        self.gust_waves = waves.RunningWaves(num_worlds, 3, wind.COMPONENTS, timestep)
        self.deck_axes = np.zeros((num_worlds, 3))
        self.mean_wind = np.zeros((num_worlds, 3))
        self.rate_command = np.zeros((num_worlds, 4))  # collective N, body rates rad/s
        self.touchdown = np.full((num_worlds, self.index.layout.size), np.nan)
        self.touchdown_time = np.full(num_worlds, np.nan)
        self.below_since = np.full(num_worlds, np.nan)
        self.touchdown_vz = np.full(num_worlds, np.nan)  # of this step's classification
        self.just_ended = np.zeros(num_worlds, dtype=bool)  # episodes this step ended

    def begin(self, sim: common.SimArrays, ids: np.ndarray, draws: list[EpisodeDraw]) -> None:
        """Starts episodes in worlds `ids`: deck level on its references, vehicle at rest."""
        index = self.index
        self.clear(ids)
        for world, draw in zip(ids, draws, strict=True):
            self.draws[world] = draw
            active = self.deck_series
            self.deck_waves.set(
                world,
                waves.WaveProfile(
                    draw.deck.amplitudes[active],
                    draw.deck.omegas[active],
                    draw.deck.phases[active],
                    draw.deck.ramp_s,
                ),
            )
            self.gust_waves.set(world, draw.gusts)
            sim.qpos[world, index.deck_qpos] = 0.0
            height = _MEAN_DECK_HEIGHT + draw.start_clearance + _GEAR_DEPTH
            start = index.vehicle_qpos
            if index.vertical:
                sim.qpos[world, start] = height
            else:
                half = draw.start_yaw / 2.0
                pose = (*draw.start_offset, height, math.cos(half), 0.0, 0.0, math.sin(half))
                sim.qpos[world, start : start + 7] = pose
            sim.act[world, index.rotor_act] = index.hover
            sim.ctrl[world, index.rotors] = index.hover
            self.rate_command[world] = (index.hover, 0.0, 0.0, 0.0)
            self.deck_axes[world] = draw.deck_axes
            self.mean_wind[world] = draw.mean_wind
            self.values["sea_state"][world] = draw.sea_state
            self.values["hs_m"][world] = draw.hs
            self.values["tp_s"][world] = draw.tp
            self.values["wind_mps"][world] = float(np.linalg.norm(draw.mean_wind))
        self.touchdown[ids] = np.nan
        self.touchdown_time[ids] = self.below_since[ids] = self.touchdown_vz[ids] = np.nan
        self.just_ended[ids] = False
        if all(draw is not None for draw in self.draws):
            self.drive(sim)
            self.blow(sim)

    def apply_action(self, sim: common.SimArrays, action: np.ndarray) -> None:
        """Turns actions (N, 1) or (N, 4) in [-1, 1] into rotor or rate-loop commands."""
        action = np.clip(np.asarray(action, float).reshape(self.num_worlds, -1), -1.0, 1.0)
        collective = _MAX_ROTOR_THRUST * (action[:, 0] + 1.0) / 2.0
        if self.config.free_flight:
            self.rate_command[:, 0] = collective
            self.rate_command[:, 1:] = action[:, 1:4] * _MAX_RATES
        else:
            sim.ctrl[:, self.index.rotors] = collective[:, None]

    def drive(self, sim: common.SimArrays) -> None:
        """Sets every world's deck servo references and rate-loop thrusts for one step."""
        index, active = self.index, self.deck_series
        position, velocity = self.deck_waves.position_and_velocity(sim.time())
        axes = self.deck_axes[:, active]
        sim.ctrl[:, index.position_servos[active]] = position * axes
        sim.ctrl[:, index.velocity_servos[active]] = velocity * axes
        if self.config.free_flight:
            gyro = sim.sensordata[:, index.layout.slices["gyro"]]
            command = self.rate_command
            thrust = rotor_thrusts(command[:, 0], command[:, 1:], gyro, index.inertia)
            sim.ctrl[:, index.rotors] = thrust

    def blow(self, sim: common.SimArrays) -> None:
        """Sets every world's wind for its current time.

        MuJoCo applies wind through the fluid forces of the velocity stage, so the wind must be
        set before the stage that computes a step's forces: before mj_step1 (dm_control's
        legacy stepping) or before the batch's step.
        """
        if self.config.free_flight:
            gusts, _ = self.gust_waves.position_and_velocity(sim.time())
            sim.wind[:] = self.mean_wind + gusts

    def watch(self, sim: common.SimArrays, before: np.ndarray, time_before: np.ndarray) -> None:
        """Keeps, for worlds touching anything for the first time, the state before the step."""
        first = touched(self.index.layout.split(sim.sensordata)) & np.isnan(self.touchdown_time)
        self.touchdown[first] = before[first]
        self.touchdown_time[first] = time_before[first]

    def judge(self, sim: common.SimArrays) -> None:
        """Classifies the running worlds after a control step: landed, crashed, out of bounds."""
        sensors = self.index.layout.split(sim.sensordata)
        time = sim.time()
        newly_below = np.isnan(self.below_since) & (relative_height(sensors) <= _BELOW_HEIGHT)
        self.below_since[newly_below] = time[newly_below]
        running = was_running = self.running()
        self.touchdown_vz[:] = np.nan
        contact = running & ~np.isnan(self.touchdown_time)
        if contact.any():
            metrics = touchdown_metrics(self.index.layout.split(self.touchdown[contact]))
            ids = np.flatnonzero(contact)
            landed = metrics["success"]
            self.reason[ids] = np.where(
                landed, common.REASON_INDEX["landed"], common.REASON_INDEX["crashed"]
            )
            for name in ("touchdown_vz_rel_mps", "touchdown_vxy_rel_mps", "landing_error_m"):
                self.values[name][ids] = metrics[name]
            self.values["tilt_deg"][ids] = metrics["tilt_deg"]
            self.touchdown_vz[ids] = metrics["touchdown_vz_rel_mps"]
            touchdown = self.touchdown_time[ids]
            below = np.fmin(self.below_since[ids], touchdown)
            self.values["time_to_land_s"][ids] = np.where(landed, touchdown, np.nan)
            self.values["time_to_land_below_5m_s"][ids] = np.where(
                landed, touchdown - below, np.nan
            )
        undecided = running & ~contact
        self.reason[undecided & ditched(sensors)] = common.REASON_INDEX["crashed"]
        undecided &= self.running()
        self.reason[undecided & out_of_bounds(sensors)] = common.REASON_INDEX["out_of_bounds"]
        self.just_ended = was_running & ~self.running()

    def observe(self, sim: common.SimArrays) -> dict[str, np.ndarray]:
        """Returns the task's observation arrays for every world."""
        sensors = self.index.layout.split(sim.sensordata)
        thrust = sim.act[:, self.index.rotor_act]
        return (observe_full if self.config.free_flight else observe_vertical)(sensors, thrust)

    def reward(self, sim: common.SimArrays) -> np.ndarray:
        """Returns every world's reward (N,) for the step just judged.

        The terminal bonus or penalty is paid only in the step that ended the episode.
        """
        sensors = self.index.layout.split(sim.sensordata)
        reason = np.where(self.just_ended, self.reason, common.REASON_INDEX["running"])
        return reward(self.config.reward, sensors, reason, self.touchdown_vz)


class Physics(engine.Physics):
    """Ship-landing physics: one world of ShipLandingWorlds, driven every physics step."""

    worlds: ShipLandingWorlds | None = None
    _sim: common.SimArrays | None = None

    def sim(self) -> common.SimArrays:
        """Returns this physics as a single world of arrays (views, built once)."""
        if self._sim is None:
            self._sim = common.SimArrays.of_physics(self)
        return self._sim

    def sensors(self) -> dict[str, np.ndarray]:
        """Returns every sensor as a (1, dim) array (a fresh copy)."""
        return self.worlds.index.layout.split(self.data.sensordata[None].copy())

    def vehicle_position(self) -> np.ndarray:
        """Returns the vehicle's centre of mass position (3,) in m, world frame."""
        return self.named.data.sensordata["position"].copy()

    def deck_height(self) -> float:
        """Returns the deck centre's height above sea level in m."""
        return float(self.named.data.sensordata["deck_position"][2])

    def hover_thrust(self) -> float:
        """Returns the per-rotor thrust in N that balances the vehicle's weight."""
        return _Indices(self.model).hover

    def step(self, nstep: int = 1) -> None:
        """Advances nstep physics steps, refreshing deck, wind and rotors and watching contact.

        Each step follows dm_control's legacy stepping (mj_step2 then mj_step1), so sensors stay
        in sync with the state. Touch sensors computed in a step's mj_step2 see the contacts of
        the state before it, so the snapshot taken before that step is the touchdown state.
        """
        sim = self.sim()
        with self.check_invalid_state():
            for _ in range(nstep):
                self.worlds.drive(sim)
                before, time_before = sim.sensordata.copy(), sim.time()
                mujoco.mj_step2(self.model.ptr, self.data.ptr)
                self.worlds.blow(sim)  # the next step's fluid forces come from this mj_step1
                mujoco.mj_step1(self.model.ptr, self.data.ptr)
                self.worlds.watch(sim, before, time_before)


class ShipLanding(common.WorldsTask):
    """Land on the deck: gently, level and on the helideck, before the time limit."""

    metric_names = ShipLandingWorlds.metric_names
    context_names = ShipLandingWorlds.context_names
    trajectory_key = "relative_height"

    def __init__(self, config: Config, random: Any = None) -> None:
        super().__init__(random=random)
        self.config = config

    def make_worlds(self, model: Any, num_worlds: int) -> ShipLandingWorlds:
        """Returns the task's logic for N worlds of `model` (the batched env's entry point)."""
        return ShipLandingWorlds(self.config, model, num_worlds)

    def draw_episode(self, random: Any) -> EpisodeDraw:
        """Returns one episode's draw from `random` (the batched env's entry point)."""
        return draw_episode(random, self.config)

    def action_spec(self, physics: Physics) -> specs.BoundedArray:
        if self.config.free_flight:
            names = "collective\troll_rate\tpitch_rate\tyaw_rate"
            return specs.BoundedArray((4,), np.float64, -1.0, 1.0, name=names)
        return specs.BoundedArray((1,), np.float64, -1.0, 1.0, name="collective")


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

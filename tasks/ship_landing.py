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
"""

from __future__ import annotations

import collections
import dataclasses
import functools
from collections.abc import Mapping
from typing import Any

import mujoco
import numpy as np
from dm_control.mujoco import engine, wrapper
from dm_control.rl import control
from dm_control.utils import containers
from dm_env import specs

from mjland import waves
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

    def __post_init__(self) -> None:
        for name in ("hs", "tp"):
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


@dataclasses.dataclass(frozen=True)
class EpisodeDraw:
    """Everything random about one episode, drawn at its start from the task RNG."""

    sea_state: int
    hs: float  # (m)
    tp: float  # (s)
    deck: waves.WaveProfile  # heave (m), pitch (rad), roll (rad): amplitudes (3, K)
    deck_axes: np.ndarray  # (3,) gains that switch deck axes on or off
    start_clearance: float  # (m)


# -- Array functions: every argument and result has a leading world axis N. ------------------


def draw_episode(random: Any, config: Config) -> EpisodeDraw:
    """Returns one world's episode: sea state, deck motion and start height."""
    code, hs, tp = waves.draw_sea_state(random, config.sea_state, config.hs, config.tp)
    motion = waves.deck_motion(
        random, code, hs, tp, gamma=config.gamma, n_components=_WAVE_COMPONENTS, ramp_s=_WAVE_RAMP
    )
    deck = waves.WaveProfile.stack([motion[axis] for axis in ("heave", "pitch", "roll")])
    clearance = _START_CLEARANCE + random.uniform(-_START_CLEARANCE_NOISE, _START_CLEARANCE_NOISE)
    return EpisodeDraw(code, hs, tp, deck, np.asarray(config.deck_axes, float), float(clearance))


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


class Physics(engine.Physics):
    """Ship-landing physics: deck servos driven every physics step, touchdown detected per step."""

    _deck: waves.WaveProfile | None = None
    _deck_axes: np.ndarray = np.zeros(3)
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

    def begin_episode(self, draw: EpisodeDraw) -> None:
        """Puts the deck on its wave references and the vehicle at rest above it."""
        self._deck, self._deck_axes = draw.deck, draw.deck_axes
        self._touchdown = self._touchdown_time = None
        data = self.named.data
        data.qpos[list(_DECK_JOINTS)] = 0.0
        height = _MEAN_DECK_HEIGHT + draw.start_clearance + _GEAR_DEPTH
        if mujoco.mj_name2id(self.model.ptr, mujoco.mjtObj.mjOBJ_JOINT, "vertical") >= 0:
            data.qpos["vertical"] = height
        else:
            data.qpos["root"][:3] = (0.0, 0.0, height)
            data.qpos["root"][3:] = (1.0, 0.0, 0.0, 0.0)
        hover = self.hover_thrust()
        data.act[list(_ROTORS)] = hover
        data.ctrl[list(_ROTORS)] = hover
        self._drive_deck()

    def hover_thrust(self) -> float:
        """Returns the per-rotor thrust in N that balances the vehicle's weight."""
        mass = self.named.model.body_subtreemass["quadrotor"]
        return float(mass * -self.model.opt.gravity[2] / len(_ROTORS))

    def touchdown(self) -> tuple[dict[str, np.ndarray], float] | None:
        """Returns (sensors just before the first contact, its time) or None before contact."""
        if self._touchdown is None:
            return None
        return self._touchdown, self._touchdown_time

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
    context_names = ("sea_state", "hs_m", "tp_s")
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
        physics.begin_episode(draw)
        self._metrics["sea_state"] = float(draw.sea_state)
        self._metrics["hs_m"] = draw.hs
        self._metrics["tp_s"] = draw.tp
        self._below_since = None
        self._last_reason = np.array([common.REASON_INDEX["running"]])
        self._touchdown_vz = np.array([np.nan])
        self._sensors = None

    def action_spec(self, physics: Physics) -> specs.BoundedArray:
        return specs.BoundedArray((1,), np.float64, -1.0, 1.0, name="collective")

    def before_step(self, action: np.ndarray, physics: Physics) -> None:
        collective = float(np.clip(np.asarray(action, float).reshape(-1)[0], -1.0, 1.0))
        physics.set_rotor_thrust_command(_MAX_ROTOR_THRUST * (collective + 1.0) / 2.0)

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
        return common.fresh_observation(observe_vertical(sensors, physics.rotor_thrust()))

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

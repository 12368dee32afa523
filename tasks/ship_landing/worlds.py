"""ship_landing: the task logic over N worlds (arrays with a leading world axis) and its Worlds.

Deck references, the body-rate loop, observations, rewards, touchdown classification are
functions over (N, ...) arrays; `ShipLandingWorlds` keeps every episode's state (deck motion,
wind, rate commands, touchdown, outcome) for N worlds and runs them: the dm_control task runs
one world of it, the batched env N.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import mujoco
import numpy as np
from dm_env import specs

from mjland.sim import airwake, rotations, waves, wind
from mjland.sim.airframe import Airframe
from mjland.tasks import base, shaping
from mjland.tasks.ship_landing import config as ship_config
from mjland.tasks.ship_landing import fidelity
from mjland.tasks.ship_landing.config import (
    GEAR_DEPTH,
    MEAN_DECK_HEIGHT,
    VISION_CAMERA,
    VISION_FAR,
    VISION_PERIOD,
    VISION_SIZE,
    WAVE_COMPONENTS,
    Config,
    EpisodeDraw,
)
from mjland.tasks.ship_landing.scenery import Scenery, hangar_block

_DECK_RADIUS = 3.0  # (m) helideck landing circle
_ALTIMETER_TO_GEAR = 0.085  # (m) altimeter site to the bottom of the feet
_ALTIMETER_CUTOFF = 40.0  # (m) altimeter range; no return reads -1
_BOUNDS_HALF_WIDTH = 25.0  # (m) the 50 m box around the deck, horizontally
_BOUNDS_TOP = 45.0  # (m) above the mean deck
_BELOW_HEIGHT = 5.0  # (m) clearance from which `time_to_land_below_5m_s` counts (the paper's 5 m)

# Inner body-rate loop of `full` (gains in 1/s: torque = inertia * gain * rate error).
MAX_RATES = np.array([3.0, 3.0, 1.5])  # (rad/s) roll, pitch, yaw rate at a command of 1
_RATE_GAINS = np.array([15.0, 15.0, 8.0])  # (1/s) roll, pitch, yaw

# Touchdown limits (docs/domains.md).
_LANDING_VZ = 1.0  # (m/s) |vertical velocity relative to the deck|
_LANDING_VXY = 0.5  # (m/s) |horizontal velocity relative to the deck|
_LANDING_TILT = 10.0  # (deg) between the vehicle's z axis and the deck normal
# crash_grading: each touchdown value's limit (the offset's: the deck's radius)
_LANDING_LIMITS = {
    "touchdown_vz_rel_mps": _LANDING_VZ,
    "touchdown_vxy_rel_mps": _LANDING_VXY,
    "tilt_deg": _LANDING_TILT,
    "landing_error_m": _DECK_RADIUS,
}

# Rewards. Terminal values dominate the shaping so that no descent pays for a crash.
_LANDED_BONUS = 100.0  # (-) reward at a landing
_CRASH_PENALTY = 100.0  # (-) subtracted at a crash or leaving the box
_CRASH_SPEED_PENALTY = 50.0  # (1/(m/s)) extra "strict" penalty per m/s above the landing limit
_HEIGHT_WEIGHT = 0.01  # (1/m) shaping per metre of clearance, per step
_SPEED_WEIGHT = 0.005  # (1/(m/s)) shaping per m/s of approach speed beyond the glide slope
_GLIDE_SLOPE = 0.5  # (1/s) approach speed the shaping tolerates per metre of clearance
_SCALE = 100.0  # (-) `scaled` divides the `distance` reward by this, so returns are O(1)
_FAILED = base.reason_table(("crashed", "out_of_bounds"))  # endings the rewards penalise
# `potential`: terminal +-1 and potential-based shaping (docs/domains.md). Phi weighs the
# clearance, the approach speed's error from a glide profile and (`full`) the horizontal
# offset, horizontal speed and tilt, each over the scale at which it matters.
_POTENTIAL_HEIGHT = 15.0  # (m) the start clearance
_POTENTIAL_SPEED = 2.0  # (m/s)
_POTENTIAL_OFFSET = 5.0  # (m) the largest start offset
_POTENTIAL_TILT = 30.0  # (deg)
_PROFILE_TOUCHDOWN = 0.5  # (m/s) the glide profile's approach speed at the deck
_PROFILE_SLOPE = 0.6  # (1/s) its rise per metre of clearance
_PROFILE_MAX = 3.5  # (m/s) its cap, high up
# touchdown_shaping h: below clearance h the free-flight terms blend, linearly in clearance,
# from the scales above to the landing limits', reaching the limits at the deck.
_TOUCHDOWN_OFFSET = 1.5  # (m) half the deck's radius: the feet stay on the deck past it
_POTENTIAL_WEIGHTS = {  # (-) each sums to 1, so Phi lies within (-1, 0]
    "vertical": {"height": 0.5, "speed": 0.5},
    "full": {"height": 0.3, "speed": 0.3, "offset": 0.2, "drift": 0.1, "tilt": 0.1},
}

# Sensors a rotor-count-agnostic reader needs, in the order the feet are listed in the model.
_FEET = ("front_left", "front_right", "rear_right", "rear_left")
_DECK_JOINTS = ("deck_heave", "deck_pitch", "deck_roll")
_DECK_SERVOS = (
    ("heave_position", "heave_velocity"),
    ("pitch_position", "pitch_velocity"),
    ("roll_position", "roll_velocity"),
)


def rotor_thrusts(
    airframe: Airframe, collective: np.ndarray, rates: np.ndarray, gyro: np.ndarray
) -> np.ndarray:
    """Returns the four rotor thrusts (N, 4) in N of the body-rate loop.

    collective (N,): mean rotor thrust in N; rates (N, 3): roll/pitch/yaw rate commands in
    rad/s; gyro (N, 3): measured body rates. The torque demand, inertia x gain x rate error, is
    mixed onto the X frame (Airframe.thrusts_from_torque) and each rotor clipped to its range.
    """
    torque = airframe.inertia * _RATE_GAINS * (rates - gyro)
    return airframe.thrusts_from_torque(collective, torque)


def deck_point_velocity(sensors: Mapping[str, np.ndarray]) -> np.ndarray:
    """Returns the velocity (N, 3) of the deck point under the vehicle (rotation included)."""
    lever = sensors["position"] - sensors["deck_position"]
    w = sensors["deck_angular_velocity"]
    rotation = np.empty_like(lever)  # w x lever
    rotation[:, 0] = w[:, 1] * lever[:, 2] - w[:, 2] * lever[:, 1]
    rotation[:, 1] = w[:, 2] * lever[:, 0] - w[:, 0] * lever[:, 2]
    rotation[:, 2] = w[:, 0] * lever[:, 1] - w[:, 1] * lever[:, 0]
    return sensors["deck_velocity"] + rotation


def relative_height(sensors: Mapping[str, np.ndarray]) -> np.ndarray:
    """Returns the gear clearance (N,) from the altimeter; no return reads as the cutoff."""
    reading = sensors["altimeter"][:, 0]
    reading = np.where(reading < 0, _ALTIMETER_CUTOFF, reading)
    return reading - _ALTIMETER_TO_GEAR


def observe_vertical(
    sensors: Mapping[str, np.ndarray], thrust: np.ndarray, max_thrust: float
) -> dict[str, np.ndarray]:
    """Returns the `vertical` observation (table in the package docstring) for N worlds.

    thrust (N, 4): each rotor's actual thrust in N; max_thrust: a rotor's full thrust.
    """
    relative_velocity = sensors["linear_velocity"][:, 2] - deck_point_velocity(sensors)[:, 2]
    return {
        "relative_height": relative_height(sensors)[:, None],
        "relative_velocity": relative_velocity[:, None],
        "acceleration": sensors["accelerometer"][:, 2:3],
        "deck_heave": np.concatenate([sensors["deck_heave"], sensors["deck_heave_rate"]], axis=1),
        # the mean's arithmetic (sum, then over the count) without np.mean's wrapper
        "rotor_thrust": np.add.reduce(thrust, axis=1, keepdims=True) / thrust.shape[1] / max_thrust,
    }


def observe_full(
    sensors: Mapping[str, np.ndarray], thrust: np.ndarray, max_thrust: float
) -> dict[str, np.ndarray]:
    """Returns the `full` observation (table in the package docstring) for N worlds."""
    return {
        "relative_position": sensors["position"] - sensors["deck_position"],
        "relative_velocity": sensors["linear_velocity"] - deck_point_velocity(sensors),
        "relative_height": relative_height(sensors)[:, None],
        "attitude": rotations.euler_angles(sensors["orientation"]),
        "angular_velocity": sensors["gyro"],
        "acceleration": sensors["accelerometer"],
        "deck_attitude": np.concatenate([sensors["deck_roll"], sensors["deck_pitch"]], axis=1),
        "deck_heave": np.concatenate([sensors["deck_heave"], sensors["deck_heave_rate"]], axis=1),
        "rotor_thrust": thrust / max_thrust,
    }


TOUCH_SENSORS = (*(f"touch_{foot}" for foot in _FEET), "touch_frame")


def touched(touch: np.ndarray) -> np.ndarray:
    """Returns whether the vehicle touches anything (N,) from its touch sensors' readings
    (N, k), TOUCH_SENSORS in order."""
    return np.logical_or.reduce(touch > 0, axis=1)


def touchdown_metrics(sensors: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Returns the touchdown classification of N worlds from the state just before contact.

    Keys: success (bool), touchdown_vz_rel_mps, touchdown_vxy_rel_mps, tilt_deg,
    landing_error_m, gear_on_deck (bool), and the signed world-frame vertical velocities of the
    vehicle and of the deck point under it, touchdown_vz_mps and touchdown_deck_vz_mps.
    The relative velocities are magnitudes; tilt is measured from the deck normal.
    """
    deck = deck_point_velocity(sensors)
    relative = sensors["linear_velocity"] - deck
    vz = np.abs(relative[:, 2])
    vxy = np.linalg.norm(relative[:, :2], axis=1)
    normal = rotations.z_axis(sensors["deck_orientation"])
    body_z = rotations.z_axis(sensors["orientation"])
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
        "touchdown_vz_mps": sensors["linear_velocity"][:, 2],
        "touchdown_deck_vz_mps": deck[:, 2],
    }


def landing_excess(values: Mapping[str, np.ndarray]) -> np.ndarray:
    """Returns how far outside the landing limits touchdowns were (N,): the largest of vz, vxy,
    the tilt and the offset from the deck centre over its limit (the deck's radius), minus 1
    (<= 0 inside; NaN: no touchdown)."""
    return shaping.landing_excess(values, _LANDING_LIMITS)


def out_of_bounds(sensors: Mapping[str, np.ndarray]) -> np.ndarray:
    """Returns whether the vehicle left the 50 m box around the deck (N,)."""
    position = sensors["position"]
    horizontal = np.max(np.abs(position[:, :2]), axis=1) > _BOUNDS_HALF_WIDTH
    return horizontal | (position[:, 2] > MEAN_DECK_HEIGHT + _BOUNDS_TOP)


def ditched(sensors: Mapping[str, np.ndarray]) -> np.ndarray:
    """Returns whether the vehicle reached the sea surface (N,): a crash, not a landing."""
    return sensors["position"][:, 2] - GEAR_DEPTH <= 0.0


def reward(
    kind: str,
    sensors: Mapping[str, np.ndarray],
    reason: np.ndarray,
    touchdown_vz: np.ndarray,
) -> np.ndarray:
    """Returns the reward (N,) of the step that produced `sensors`.

    `reason` holds indices into base.REASONS for the episode's state after this step (running,
    landed, crashed, out_of_bounds); `touchdown_vz` the touchdown speed where it applies (NaN
    elsewhere).
      sparse:   +100 landed, -100 crashed or out of bounds, 0 otherwise.
      distance: the paper's proposal, distance-based shaping and a strict terminal penalty:
                -0.01 per metre of clearance, -0.005 per m/s of approach faster than a glide
                slope of 0.5 m/s per metre, +100 landed, -100 - 50 per m/s above the 1 m/s
                landing limit on a crash.
      scaled:   `distance` divided by 100, so a whole episode's return is of order one.
    (`potential`, for learners, is the Worlds' own: terminal_reward plus its shaping.)
    """
    landed = reason == base.REASON_INDEX["landed"]
    failed = _FAILED[reason]
    terminal = np.where(landed, _LANDED_BONUS, 0.0) - np.where(failed, _CRASH_PENALTY, 0.0)
    if kind == "sparse":
        return terminal
    clearance = np.maximum(relative_height(sensors), 0.0)
    approach = deck_point_velocity(sensors)[:, 2] - sensors["linear_velocity"][:, 2]
    excess_approach = np.maximum(approach - _GLIDE_SLOPE * clearance, 0.0)
    overspeed = np.fmax(touchdown_vz - _LANDING_VZ, 0.0)  # 0 where NaN (no touchdown)
    shaped = (
        terminal
        - _HEIGHT_WEIGHT * clearance
        - _SPEED_WEIGHT * excess_approach
        - np.where(failed, _CRASH_SPEED_PENALTY * overspeed, 0.0)
    )
    return shaped / _SCALE if kind == "scaled" else shaped


def potential(
    sensors: Mapping[str, np.ndarray], free_flight: bool, touchdown: float = 0.0
) -> np.ndarray:
    """Returns the shaping potential Phi (N,) of reward=potential, within (-1, 0]: 0 on the
    deck at the glide profile's speed, nearer -1 the farther the state is from a landing.

    Each term is a distance over its scale, saturated and weighted (shaping.saturated).
    The approach speed is compared with a glide profile: 0.5 m/s at the deck, rising 0.6 m/s
    per metre of clearance up to 3.5 m/s (about 6 s down from 15 m; the PID takes 8.9 s).
    With `touchdown` h > 0 (touchdown_shaping), below h metres the drift, offset and tilt
    terms blend into the same quantities over the landing limits (drift over 0.5 m/s, offset
    over 1.5 m, tilt from the deck's normal over 10 deg), which they reach at the deck.
    """
    clearance = np.maximum(relative_height(sensors), 0.0)
    relative = sensors["linear_velocity"] - deck_point_velocity(sensors)
    profile = np.minimum(_PROFILE_TOUCHDOWN + _PROFILE_SLOPE * clearance, _PROFILE_MAX)
    terms = {
        "height": clearance / _POTENTIAL_HEIGHT,
        "speed": np.abs(-relative[:, 2] - profile) / _POTENTIAL_SPEED,
    }
    if free_flight:
        offset = rotations.norm(
            sensors["position"][:, :2] - sensors["deck_position"][:, :2], axis=1
        )
        drift = rotations.norm(relative[:, :2], axis=1)
        body_z = rotations.z_axis(sensors["orientation"])
        tilt = np.degrees(np.arccos(np.clip(body_z[:, 2], -1.0, 1.0)))
        terms["offset"] = offset / _POTENTIAL_OFFSET
        terms["drift"] = drift / _POTENTIAL_SPEED
        terms["tilt"] = tilt / _POTENTIAL_TILT
        if touchdown > 0.0:
            normal = rotations.z_axis(sensors["deck_orientation"])
            cos_deck = np.clip(np.sum(normal * body_z, axis=1), -1.0, 1.0)
            near = {
                "offset": offset / _TOUCHDOWN_OFFSET,
                "drift": drift / _LANDING_VXY,
                "tilt": np.degrees(np.arccos(cos_deck)) / _LANDING_TILT,
            }
            high = np.clip(clearance / touchdown, 0.0, 1.0)
            for name, value in near.items():
                terms[name] = high * terms[name] + (1.0 - high) * value
    return shaping.saturated(terms, _POTENTIAL_WEIGHTS["full" if free_flight else "vertical"])


class Indices:
    """Model addresses the hot path uses, resolved once per model (named indexing is slow)."""

    def __init__(self, model: Any, free_flight: bool) -> None:
        model = getattr(model, "ptr", model)
        self.layout = base.SensorLayout(model)

        def find(kind: Any, name: str) -> int:
            return mujoco.mj_name2id(model, kind, name)

        actuator, joint = mujoco.mjtObj.mjOBJ_ACTUATOR, mujoco.mjtObj.mjOBJ_JOINT
        servos = [[find(actuator, name) for name in pair] for pair in _DECK_SERVOS]
        self.position_servos, self.velocity_servos = np.array(servos).T
        self.deck_qpos = model.jnt_qposadr[[find(joint, name) for name in _DECK_JOINTS]]
        self.vehicle_qpos = model.jnt_qposadr[find(joint, "root" if free_flight else "vertical")]
        self.gyro = self.layout.slices["gyro"]
        self.touch = base.columns([self.layout.slices[name].start for name in TOUCH_SENSORS])


AIRWAKE_PERIOD = 0.02  # (s) how often the airwake is evaluated at the vehicle
# `vision`: the onboard keys it keeps of `full`'s observation, beside the depth image
VISION_KEYS = ("relative_height", "attitude", "angular_velocity", "acceleration", "rotor_thrust")


class ShipLandingWorlds(base.Worlds):
    """N ship-landing worlds: their deck motion, wind, rate commands and touchdowns.

    Every method works on all N worlds at once through base.SimArrays; the dm_control task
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
    # the draw, and the vehicle's and deck's own vertical velocity at touchdown (signed)
    context_names = (
        "sea_state",
        "hs_m",
        "tp_s",
        "wind_mps",
        "touchdown_vz_mps",
        "touchdown_deck_vz_mps",
    )

    def __init__(self, config: Config, model: Any, num_worlds: int) -> None:
        super().__init__(config, model, num_worlds)
        self.index = Indices(model, config.free_flight)
        self.airframe = Airframe.from_model(model)
        self.scenery = Scenery(model)
        self.draws: list[EpisodeDraw | None] = [None] * num_worlds
        # Deck references and gusts are evaluated by phasor rotation, one step at a time, and
        # only for the deck axes the task moves.
        self.deck_series = np.flatnonzero(config.deck_axes)
        timestep = model.opt.timestep
        self.deck_waves = waves.RunningWaves(
            num_worlds, len(self.deck_series), WAVE_COMPONENTS, timestep
        )
        self.gust_waves = waves.RunningWaves(num_worlds, 3, wind.COMPONENTS, timestep)
        self.deck_axes = np.zeros((num_worlds, 3))
        self.mean_wind = np.zeros((num_worlds, 3))
        # The airwake (`full`): the hangar's wake, evaluated at the vehicle every AIRWAKE_PERIOD;
        # between evaluations the wind is wake_flow + wake_gain * gusts.
        self.timestep = float(model.opt.timestep)
        self.airwake_steps = max(1, round(AIRWAKE_PERIOD / self.timestep))
        # `vision`: each world's last camera frame
        self.vision_steps = max(1, round(VISION_PERIOD / self.timestep))
        vision = num_worlds if config.vision else 0
        self.frames = np.zeros((vision, *VISION_SIZE), np.float32)
        self.colours = np.zeros((vision, *VISION_SIZE, 3), np.uint8)
        self.airwake = None
        if config.free_flight and config.airwake:
            ambient = [wind.GUST_INTENSITY] * 2 + [wind.GUST_INTENSITY * wind.VERTICAL_RATIO]
            self.airwake = airwake.Airwake(hangar_block(model), num_worlds, ambient)
        self.gust_sigma = np.zeros((num_worlds, 3))  # (m/s) each world's ambient gust sigma
        self.wake_flow = np.zeros((num_worlds, 3))
        self.wake_gain = np.ones((num_worlds, 3))
        self.rate_command = np.zeros((num_worlds, 4))  # collective N, body rates rad/s
        self.touchdown = np.full((num_worlds, self.index.layout.size), np.nan)
        self.touchdown_time = np.full(num_worlds, np.nan)
        self.below_since = np.full(num_worlds, np.nan)
        self.touchdown_vz = np.full(num_worlds, np.nan)  # of this step's classification
        self.just_ended = np.zeros(num_worlds, dtype=bool)  # episodes this step ended
        self.shaper = (
            shaping.Shaping(num_worlds, config.discount, config.step_cost)
            if config.reward == "potential"
            else None
        )

    def draw_episode(self, random: Any) -> EpisodeDraw:
        """Returns one world's episode: sea state, deck motion, start and wind."""
        return ship_config.draw_episode(random, self.config)

    def dynamics_parameters(self) -> tuple:
        return fidelity.parameters()

    def before_render(self, model: Any, data: Any, world: int = 0) -> None:
        """Poses a world's rendered frame's scenery: the frigate on the ship, the sea on its
        episode's waves (scenery.py)."""
        draw, heave = self.draws[world], None
        if draw is not None:
            deck = draw.deck
            heave = waves.WaveProfile(
                deck.amplitudes[0], deck.omegas[0], deck.phases[0], deck.ramp_s
            )
        self.scenery.pose(data, heave)

    def sensor_channels(self) -> tuple:
        return fidelity.channels(self.config.free_flight, self.config.vision)

    def sensing_presets(self) -> dict:
        return fidelity.presets(self.config.free_flight, self.config.vision)

    def action_spec(self) -> specs.BoundedArray:
        """Returns the collective (vertical) or collective and body rates (full), in [-1, 1]."""
        if self.config.free_flight:
            names = "collective\troll_rate\tpitch_rate\tyaw_rate"
            return specs.BoundedArray((4,), np.float64, -1.0, 1.0, name=names)
        return specs.BoundedArray((1,), np.float64, -1.0, 1.0, name="collective")

    def reset_worlds(self, sim: base.SimArrays, ids: np.ndarray, draws: list[EpisodeDraw]) -> None:
        """Starts episodes in worlds `ids`: deck level on its references, vehicle at rest."""
        index, hover = self.index, self.airframe.hover_thrust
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
            height = MEAN_DECK_HEIGHT + draw.start_clearance + GEAR_DEPTH
            start = index.vehicle_qpos
            if self.config.free_flight:
                half = draw.start_yaw / 2.0
                pose = (*draw.start_offset, height, math.cos(half), 0.0, 0.0, math.sin(half))
                sim.qpos[world, start : start + 7] = pose
            else:
                sim.qpos[world, start] = height
            sim.act[world, self.airframe.rotor_act] = hover
            sim.ctrl[world, self.airframe.rotors] = hover
            self.rate_command[world] = (hover, 0.0, 0.0, 0.0)
            self.deck_axes[world] = draw.deck_axes * self.dynamics.values["deck_response"][world]
            self.mean_wind[world] = draw.mean_wind
            self.values["sea_state"][world] = draw.sea_state
            self.values["hs_m"][world] = draw.hs
            self.values["tp_s"][world] = draw.tp
            self.values["wind_mps"][world] = float(np.linalg.norm(draw.mean_wind))
        # Over all the worlds at once (elementwise, so each world's values are its own).
        gusts = np.array([draw.gusts.amplitudes for draw in draws]).reshape(len(ids), 3, -1)
        self.gust_sigma[ids] = np.sqrt(np.sum(gusts**2, axis=-1) / 2.0)
        if self.airwake is not None:  # the ship's frame is level at the start
            winds = np.array([draw.mean_wind for draw in draws]).reshape(len(ids), -1)
            self.airwake.set_wind(np.asarray(ids), winds)
        self.touchdown[ids] = np.nan
        self.touchdown_time[ids] = self.below_since[ids] = self.touchdown_vz[ids] = np.nan
        self.just_ended[ids] = False
        if all(draw is not None for draw in self.draws):
            # The runner's forward after a reset sees the deck references and the wind.
            self.before_physics_step(sim)
            self.before_velocity_stage(sim)

    def on_period(self, time: np.ndarray, steps: int) -> np.ndarray:
        """Returns which worlds' times (N,) fall on a multiple of `steps` physics steps."""
        return np.rint(time / self.timestep).astype(int) % steps == 0

    def update_airwake(self, sim: base.SimArrays) -> None:
        """Evaluates the hangar's airwake at the vehicles of the worlds whose time is a
        multiple of AIRWAKE_PERIOD (`full` with `airwake`): the mean flow, and the factor by
        which the wake's turbulence intensity raises each axis's gusts (1 outside the wake and
        in worlds without gusts). The ship's pose and the vehicle's position come from the
        joints, which both runners have advanced to the same instant here."""
        due = self.on_period(sim.time(), self.airwake_steps)
        if not due.any():
            return
        index = self.index
        heave, pitch, roll = sim.qpos[:, index.deck_qpos].T
        attitude = np.stack([roll, pitch, np.zeros_like(roll)], axis=1)
        frame = rotations.euler_matrix(attitude)  # ship to world (N, 3, 3): pitch, then roll
        origin = np.zeros((self.num_worlds, 3))
        origin[:, 2] = MEAN_DECK_HEIGHT + heave
        start = index.vehicle_qpos
        offset = sim.qpos[:, start : start + 3] - origin
        flow, intensity = self.airwake.evaluate(np.einsum("nji,nj->ni", frame, offset))
        has_gusts = self.gust_sigma > 0.0
        sigma = np.where(has_gusts, self.gust_sigma, 1.0)
        gain = np.where(
            has_gusts, np.maximum(intensity * self.airwake.speed[:, None] / sigma, 1.0), 1.0
        )
        # the wake's departure from the free stream turns with the ship; the stream does not
        flow[:, :2] -= self.airwake.speed[:, None] * self.airwake.direction
        self.wake_flow[due] = (self.mean_wind + np.einsum("nij,nj->ni", frame, flow))[due]
        self.wake_gain[due] = gain[due]

    def before_control_step(self, sim: base.SimArrays, action: np.ndarray) -> None:
        """Turns actions (N, 1) or (N, 4) in [-1, 1] into rotor or rate-loop commands."""
        if self.shaper is not None:
            sensors = self.index.layout.split(sim.sensordata)
            self.shaper.start(
                potential(sensors, self.config.free_flight, self.config.touchdown_shaping)
            )
        action = np.clip(np.asarray(action, float).reshape(self.num_worlds, -1), -1.0, 1.0)
        collective = self.airframe.max_thrust * (action[:, 0] + 1.0) / 2.0
        if self.config.free_flight:
            self.rate_command[:, 0] = collective
            self.rate_command[:, 1:] = action[:, 1:4] * MAX_RATES
        else:
            sim.ctrl[:, self.airframe.rotors] = collective[:, None]

    def before_physics_step(self, sim: base.SimArrays) -> None:
        """Sets every world's deck servo references and rate-loop thrusts for one step."""
        index, active = self.index, self.deck_series
        position, velocity = self.deck_waves.position_and_velocity(sim.time())
        axes = self.deck_axes[:, active]
        sim.ctrl[:, index.position_servos[active]] = position * axes
        sim.ctrl[:, index.velocity_servos[active]] = velocity * axes
        if self.config.free_flight:
            command = self.rate_command
            thrust = rotor_thrusts(
                self.airframe, command[:, 0], command[:, 1:], sim.sensordata[:, index.gyro]
            )
            sim.ctrl[:, self.airframe.rotors] = thrust

    def before_velocity_stage(self, sim: base.SimArrays) -> None:
        """Sets every world's wind for its current time: the mean plus the gusts (`full`)."""
        if self.config.free_flight:
            gusts = self.gust_waves.position(sim.time())
            if self.airwake is None:
                sim.wind[:] = self.mean_wind + gusts
            else:
                self.update_airwake(sim)
                sim.wind[:] = self.wake_flow + self.wake_gain * gusts

    def after_physics_step(
        self, sim: base.SimArrays, before: np.ndarray, time_before: np.ndarray
    ) -> None:
        """Keeps, for worlds touching anything for the first time, the state before the step."""
        first = touched(sim.sensordata[:, self.index.touch]) & np.isnan(self.touchdown_time)
        if first.any():
            self.touchdown[first] = before[first]
            self.touchdown_time[first] = time_before[first]

    def after_control_step(self, sim: base.SimArrays) -> None:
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
                landed, base.REASON_INDEX["landed"], base.REASON_INDEX["crashed"]
            )
            for name in ("touchdown_vz_rel_mps", "touchdown_vxy_rel_mps", "landing_error_m"):
                self.values[name][ids] = metrics[name]
            self.values["tilt_deg"][ids] = metrics["tilt_deg"]
            for name in ("touchdown_vz_mps", "touchdown_deck_vz_mps"):
                self.values[name][ids] = metrics[name]
            self.touchdown_vz[ids] = metrics["touchdown_vz_rel_mps"]
            touchdown = self.touchdown_time[ids]
            below = np.fmin(self.below_since[ids], touchdown)
            self.values["time_to_land_s"][ids] = np.where(landed, touchdown, np.nan)
            self.values["time_to_land_below_5m_s"][ids] = np.where(
                landed, touchdown - below, np.nan
            )
        undecided = running & ~contact
        self.reason[undecided & ditched(sensors)] = base.REASON_INDEX["crashed"]
        undecided &= self.running()
        self.reason[undecided & out_of_bounds(sensors)] = base.REASON_INDEX["out_of_bounds"]
        self.just_ended = was_running & ~self.running()
        if self.shaper is not None:
            phi = potential(sensors, self.config.free_flight, self.config.touchdown_shaping)
            self.shaper.finish(phi, self.running(), was_running)

    def observe(self, sim: base.SimArrays) -> dict[str, np.ndarray]:
        """Returns the task's observation arrays for every world."""
        sensors = self.index.layout.split(sim.sensordata)  # the runner's arrays, no gathering
        thrust = sim.act[:, self.airframe.rotor_act]
        return self._observe(sim, sensors, thrust, np.arange(self.num_worlds))

    def observe_worlds(self, sim: base.SimArrays, ids: np.ndarray) -> dict[str, np.ndarray]:
        """Returns the observation arrays of worlds `ids` (`vision` renders only theirs)."""
        sensors = self.index.layout.split(sim.sensordata[ids])
        thrust = sim.act[ids][:, self.airframe.rotor_act]
        return self._observe(sim, sensors, thrust, ids)

    def _observe(
        self,
        sim: base.SimArrays,
        sensors: Mapping[str, np.ndarray],
        thrust: np.ndarray,
        ids: np.ndarray,
    ) -> dict[str, np.ndarray]:
        observe = observe_full if self.config.free_flight else observe_vertical
        arrays = observe(sensors, thrust, self.airframe.max_thrust)
        if not self.config.vision:
            return arrays
        arrays = {key: arrays[key] for key in VISION_KEYS}
        arrays["depth"], arrays["rgb"] = self.camera_frames(sim, ids)
        return arrays

    def camera_frames(self, sim: base.SimArrays, ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Returns worlds `ids`' depth (len(ids), H, W) and colour (len(ids), H, W, 3) images:
        a new frame from the belly camera where the world's time is a multiple of
        VISION_PERIOD, else the last one."""
        for world in ids[self.on_period(sim.time()[ids], self.vision_steps)]:
            model, data = sim.world(int(world))
            self.before_render(model, data, int(world))
            renderer = sim.renderer(*VISION_SIZE)
            depth = renderer.depth(data, VISION_CAMERA)
            self.frames[world] = np.minimum(depth, VISION_FAR)
            self.colours[world] = renderer.rgb(data, VISION_CAMERA)
        return self.frames[ids].copy(), self.colours[ids].copy()

    def reward(self, sim: base.SimArrays) -> np.ndarray:
        """Returns every world's reward (N,) for the step just judged.

        The terminal bonus or penalty is paid only in the step that ended the episode.
        """
        sensors = self.index.layout.split(sim.sensordata)
        reason = np.where(self.just_ended, self.reason, base.REASON_INDEX["running"])
        if self.shaper is not None:
            grading = self.config.crash_grading
            excess = landing_excess(self.values) if grading > 0 else None  # only where graded
            terminal = shaping.terminal_reward(reason, excess, grading)
            return terminal + self.shaper.terms
        return reward(self.config.reward, sensors, reason, self.touchdown_vz)

"""ship_landing: the constants, task keyword arguments (Config) and episode draws."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from mjland.sim import waves, wind
from mjland.tasks import options, shaping
from mjland.tasks.dynamics import option as dynamics_option
from mjland.tasks.sensing import action_delay_option, latency_option
from mjland.tasks.sensing import option as sensing_option

CONTROL_TIMESTEP = 0.02  # (Seconds) two 0.01 s physics steps
TIME_LIMIT = 60.0  # (Seconds)
START_CLEARANCE = 15.0  # (m) gear above the mean deck at the start
_START_CLEARANCE_NOISE = 0.5  # (m) +- uniform
MEAN_DECK_HEIGHT = 5.0  # (m) helideck above sea level at mean draught (ship body pos)
GEAR_DEPTH = 0.115  # (m) centre of mass to the bottom of the feet
WAVE_COMPONENTS = 128  # (-) cosines per wave series
_WAVE_RAMP = 5.0  # (Seconds) cosine start-up ramp of the deck motion
_START_OFFSET = 5.0  # (m) largest horizontal start offset from the deck centre (`full`)
_START_YAW = 0.25  # (rad) largest start yaw magnitude (`full`)
_MAX_MEAN_WIND = 6.0  # (m/s) mean wind drawn uniformly up to this when `wind` is None

# `vision`: the belly camera's depth image, refreshed at the camera's frame rate.
VISION_CAMERA = "belly"  # models/quadrotor: 90 deg field of view, looking straight down
VISION_SIZE = (64, 64)  # (pixels) height, width
VISION_FAR = 40.0  # (m) depth clip: the sea from the start height is about 20 m away
VISION_PERIOD = 0.1  # (s) between frames (a 10 Hz camera); observations between hold the last

REWARDS = ("sparse", "distance", "scaled", "potential")
SENSING = ("ideal", "degraded")  # presets: tasks/ship_landing/fidelity.py


@dataclasses.dataclass(frozen=True)
class Config:
    """A ship-landing task: its settings (a variant's) and keyword arguments, validated once."""

    sea_state: int | None = options.option(
        None,
        "WMO code 0-9, or None to draw 0-6 per episode",
        options.Values(int, 0, 9, nullable=True),
    )
    hs: float | None = options.option(
        None,
        "significant wave height in m (overrides the code's)",
        options.Values(float, 0.0, 30.0, nullable=True),
    )
    tp: float | None = options.option(
        None,
        "peak period in s (overrides the code's)",
        options.Values(float, 1.0, 40.0, nullable=True),
    )
    gamma: float | str = options.option(
        3.3,
        'JONSWAP peak shape (>= 1), or "dnv" for DNV\'s rule',
        options.Values(float, 1.0, 20.0, choices=("dnv",)),
    )
    reward: str = options.option(
        "distance",
        '"sparse" | "distance" (the paper\'s) | "scaled" | "potential" (shaping for learners)',
        options.Values(str, choices=REWARDS),
    )
    discount: float = shaping.discount_option()
    step_cost: float = shaping.step_cost_option()
    crash_grading: float = shaping.crash_grading_option()
    touchdown_shaping: float = options.option(
        0.0,
        "reward=potential (free flight): below this clearance in m, measure drift, offset and "
        "tilt more and more against the landing limits (tilt from the deck's normal), fully at "
        "the deck, so the shaping asks for a clean touchdown (0: off; 3: from the PID's hold)",
        options.Values(float, 0.0, 30.0),
    )
    wind: float | None = options.option(
        None,
        "mean wind in m/s; None draws 0-6 m/s per episode",
        options.Values(float, 0.0, 30.0, nullable=True),
    )
    gusts: bool = options.option(True, "add Dryden gusts to the mean wind", options.Values(bool))
    airwake: bool = options.option(
        True,
        "the hangar's airwake over the deck: speed deficit, downdraft, turbulence (with wind)",
        options.Values(bool),
    )
    dynamics: str = dynamics_option()
    sensing: str = sensing_option(SENSING)
    latency_steps: int = latency_option()
    action_delay_steps: int = action_delay_option()
    deck_axes: tuple[float, float, float] = options.setting(
        (1.0, 0.0, 0.0), "heave, pitch, roll of the deck on (1) or off (0)"
    )
    free_flight: bool = options.setting(
        False, "6-DoF vehicle with rate commands, offsets and wind (else a vertical slide)"
    )
    vision: bool = options.setting(
        False, "observe the belly camera's depth image and the IMU, not the relative fix"
    )

    def __post_init__(self) -> None:
        options.check_options(self)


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


def draw_episode(random: Any, config: Config) -> EpisodeDraw:
    """Returns one world's episode: sea state, deck motion and start height."""
    code, hs, tp = waves.draw_sea_state(random, config.sea_state, config.hs, config.tp)
    motion = waves.deck_motion(
        random, code, hs, tp, gamma=config.gamma, n_components=WAVE_COMPONENTS, ramp_s=_WAVE_RAMP
    )
    deck = waves.WaveProfile.stack([motion[axis] for axis in ("heave", "pitch", "roll")])
    clearance = START_CLEARANCE + random.uniform(-_START_CLEARANCE_NOISE, _START_CLEARANCE_NOISE)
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

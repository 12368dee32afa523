"""intercept: a quadrotor catching a drone in an obstacle arena (seed: the counter-drone paper).

The pursuer is models/quadrotor under an inner velocity / heading controller that drives its
four rotor actuators every physics step; each of the five discrete actions is a velocity (or
heading-rate) command held for 1.0 s, like AirSim's `moveByVelocity`. The target drone is
flown kinematically (`target`: hover, waypoints, evade). The arena's box and column obstacles
are laid out anew every episode, away from both spawns. An episode ends when the pursuer comes
within 1 m of the target ("caught", at any physics step), touches anything ("collision"),
leaves the geofence ("geofence"), or after 200 actions ("timeout").

Frames: world ENU (x east, y north, z up); the pursuer's heading frame is the world frame
turned by its yaw (x forward, y left, z up). The paper works in AirSim's NED frame (+z down):
its target "Z = -5" is 5 m up here, and its actions 3 / 4 (+z / -z) are the vertical moves,
which mjland orders up (3), down (4) (DESIGN.md 3.3).

Actions, `DiscreteArray(5)`, each held 1.0 s:

| action | command (heading frame) |
|---|---|
| 0 | forward at 2 m/s |
| 1 | turn left: heading +30 deg over the second (hovering) |
| 2 | turn right: heading -25 deg over the second (hovering) |
| 3 | climb at 1 m/s |
| 4 | descend at 1 m/s |

Observations (every task):

| key | shape | dtype | unit | meaning |
|---|---|---|---|---|
| target_offset | (3,) | float64 | m | dx, dy, dz: target minus pursuer, heading frame |
| distance | (1,) | float64 | m | pursuer to target |
| time_fraction | (1,) | float64 | - | actions taken / 200 (the step penalty grows with it) |

plus, by task (`depth` and `random_heading` alike):

| task | key | shape | dtype | unit | meaning |
|---|---|---|---|---|---|
| depth | depth | (84, 84) | float32 | m, 0-20 | onboard, 90 deg FOV; box, rings, grid |
| depth_wide | depth | (144, 256) | float32 | m, 0-20 | onboard, 90 deg horizontal; grid |
| state | ranges | (8,) | float64 | m, 0-10 | rays from forward, every 45 deg leftwards |
| state | vertical_clearance | (2,) | float64 | m, 0-10 | to the geofence floor and ceiling |
| `rgb=True` | rgb | (144, 256, 3) | uint8 | - | onboard colour, 90 deg horizontal; grid |

Images are (height, width), row 0 at the top. Depth is clipped at `FAR` = 20 m (the box fill);
the detection box comes from a segmentation render of the target drone (optionally with
detector noise: `miss_rate`, `box_jitter`), filled with 20 m, with dart-board rings at 0 m
(the paper's white box and black circles). When the pursuer is within 1 m of a geofence
limit, that face is drawn into the images as a grid (at its true depth), thicker as the
pursuer gets closer. Range rays see obstacles, walls, the target and the geofence.

Rewards: -1 per action for actions 1-50, -2 for 51-100, -3 for 101-150, -4 for 151-200; +100
on the action that catches the target; -100 on a collision or a geofence exit.

Gymnasium (`mjland/InterceptDepth-v0`, ...): actions are Discrete(5); depth becomes
Box(0, 20, (H, W), float32) in metres, rgb Box(0, 255, (144, 256, 3), uint8), the other keys
float Boxes. Each env's Physics owns its renderers (one per image size, created on first use)
and closes them in `physics.free()`; only the images a task observes are rendered.

Task logic (commands, the inner controller, target motion, observations, rewards, episode
ends, episode draws) is written as functions over arrays with a leading world axis N, run by
`InterceptWorlds` through common.SimArrays: the dm_control task runs it for one world, the
batched env (mjland.batch) for N, to the bit. Images and range rays are computed world by
world from that world's MjModel and MjData (`render_images`, `obstacle_ranges`); the batched
env owns one renderer per image size for all its worlds and closes them in `close()`.
"""

from __future__ import annotations

import collections
import dataclasses
import functools
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import mujoco
import numpy as np
from dm_control.mujoco import engine, wrapper
from dm_control.rl import control
from dm_control.utils import containers
from dm_env import specs

from mjland import render
from mjland.models import scene_path
from mjland.tasks import common

SUITE = containers.TaggedTasks()

# Episode timing (the paper: 1 s moveByVelocity commands, 200 steps).
_CONTROL_TIMESTEP = 1.0  # (Seconds) one action, 100 physics steps of 0.01 s
MAX_STEPS = 200  # (-) actions per episode
_TIME_LIMIT = MAX_STEPS * _CONTROL_TIMESTEP  # (Seconds)

# Actions (DESIGN.md 3.3; the paper's action table).
ACTION_NAMES = ("forward", "left", "right", "up", "down")
FORWARD_SPEED = 2.0  # (m/s) action 0, along the heading
CLIMB_SPEED = 1.0  # (m/s) actions 3 (up) and 4 (down)
TURN_LEFT = np.radians(30.0)  # (rad) action 1, spread over its second
TURN_RIGHT = np.radians(25.0)  # (rad) action 2

# Episode ends and rewards.
CATCH_RADIUS = 1.0  # (m) pursuer centre to target centre
_CATCH_BONUS = 100.0  # (-) on the catching action
_FAILURE_PENALTY = 100.0  # (-) on a collision or geofence exit
_PENALTY_BRACKET = 50  # (actions) the step penalty grows by 1 every 50 actions
_RUNNING, _CAUGHT, _COLLISION, _GEOFENCE = (
    common.REASON_INDEX[r] for r in ("running", "caught", "collision", "geofence")
)

# Arena (models/arena/README.md). The geofence is the box GEOFENCE_LOW-GEOFENCE_HIGH.
GEOFENCE_LOW = np.array([-15.0, -15.0, 1.0])  # (m)
GEOFENCE_HIGH = np.array([15.0, 15.0, 12.0])  # (m)
_GRID_REACH = 1.0  # (m) the paper draws the geofence grid within 1 m of a limit
_OBSTACLE_REGION = 14.0  # (m) obstacle centres lie within +-14 m in x and y
_SPAWN_CLEARANCE = 2.5  # (m) horizontal gap from any obstacle to either spawn and the target path
_OBSTACLE_GAP = 1.5  # (m) least gap between the footprints of two obstacles
_HIDDEN_OBSTACLE = np.array([0.0, 0.0, -100.0])  # (m) where unused obstacles wait, under the floor

# Spawns. Nominal: the paper's Model-1 (target 8 m ahead, 5 m up), with small noise.
_NOMINAL_PURSUER = np.array([-4.0, 0.0, 2.5])  # (m) above the start pad
_PURSUER_NOISE = np.array([0.5, 0.5, 0.25])  # (m) +- uniform
_TARGET_NOISE = 0.5  # (m) +- uniform on each axis
_TELEPORT_MARGIN = 3.0  # (m) teleported pursuer from the geofence's sides
_TELEPORT_HEIGHT = (2.0, 6.0)  # (m) teleported pursuer's height range
_TELEPORT_DISTANCE = (5.0, 12.0)  # (m) teleported target's horizontal distance
_TARGET_HEIGHT_RANGE = (2.5, 10.0)  # (m) teleported target / waypoints
_TARGET_MARGIN = 2.0  # (m) teleported target and waypoints from the geofence's sides

# Target motion.
TARGETS = ("hover", "waypoints", "evade")
SPAWNS = ("nominal", "teleport")
_WAYPOINTS = 4  # (-) waypoints of a `waypoints` patrol (a closed loop)
_WAYPOINT_LEG = (4.0, 9.0)  # (m) length of each leg
_EVADE_RADIUS = 6.0  # (m) an evading target flees once the pursuer is this close
_TARGET_FENCE_MARGIN = 1.0  # (m) an evading target keeps this far inside the geofence
_TARGET_OBSTACLE_MARGIN = 1.0  # (m) ... and this far from obstacles
_EVADE_TURNS = np.radians([0.0, 45.0, -45.0, 90.0, -90.0, 135.0, -135.0])  # (rad) escape options

# Images (the paper's AirSim captures; 90 deg horizontal FOV, AirSim's default).
FAR = 20.0  # (m) depth clip and the detection box fill
DEPTH_SIZE = (84, 84)  # (pixels) height, width: `depth`, `random_heading`
WIDE_SIZE = (144, 256)  # (pixels) `depth_wide` and RGB
_CAMERA = "fpv"  # the quadrotor's forward camera, 90 deg FOV (square images)
_WIDE_CAMERA = "fpv_wide"  # added beside it: 90 deg horizontal at 16:9 (58.7 deg vertical)
_ONBOARD_HIDDEN = (1, 2)  # geom groups onboard cameras leave out: geofence, own airframe
_MIN_BOX = 5  # (pixels) least detection box side, so a distant target still gets its mark
_TARGET_RADIUS = 0.35  # (m) bounding sphere of the target drone (frustum test)
_GRID_RGB = (255, 140, 25)  # geofence grid colour in RGB images (the arena's fence orange)
_BOX_RGB = (40, 255, 60)  # detection box outline in video frames
_FOLLOW_BACK = 7.0  # (m) the `follow` camera stands this far behind the pursuer's spawn ...
_FOLLOW_SIDE = 2.5  # (m) ... this far to its right ...
_FOLLOW_UP = 3.5  # (m) ... and this far above it, looking at the pursuer all episode
_FOLLOW_BOUNDS = np.array([19.0, 19.0, 15.0])  # (m) inside the walls
_VIDEO_SIDE = 35.0  # (deg) video frames look past the pursuer at the target, from this aside
_VIDEO_ELEVATION = -20.0  # (deg)
_VIDEO_FOVY = 45.0  # (deg) MuJoCo's free camera (model.vis.global.fovy)

# Range rays (`state`).
_RAYS = 8  # (-) horizontal rays, every 45 deg
RAY_RANGE = 10.0  # (m) no return within it reads 10 m
_RAY_GROUPS = np.array([1, 0, 0, 0, 0, 0], np.uint8)  # rays see group 0: the arena and target

# Inner controller: reference model, position/velocity loop, attitude loop, mixer.
_GRAVITY = 9.81  # (m/s^2)
_REFERENCE_ACCELERATION = np.array([3.0, 3.0, 2.0])  # (m/s^2) commands are slewed at this
_KP_POSITION = 3.0  # (1/s^2) acceleration per metre of reference error
_KV_VELOCITY = 3.5  # (1/s) acceleration per m/s of reference velocity error
_MAX_POSITION_ERROR = 1.5  # (m) per axis, so a blocked pursuer does not wind up
_MAX_TILT = np.radians(25.0)  # (rad) caps the horizontal acceleration at g tan(25 deg)
_MAX_VERTICAL_ACCELERATION = 4.0  # (m/s^2)
_ATTITUDE_GAIN = np.array([250.0, 250.0, 16.0])  # (1/s^2) roll, pitch, yaw: torque / inertia
_RATE_GAIN = np.array([28.0, 28.0, 7.0])  # (1/s) per rad/s of body-rate error
_MAX_YAW_TORQUE = 0.15  # (N m) yaw gives way first, so roll, pitch and thrust keep authority

_ROTORS = ("thrust_front_left", "thrust_front_right", "thrust_rear_right", "thrust_rear_left")
_OBSTACLE_BODIES = tuple(f"box_{i}" for i in range(6)) + tuple(f"column_{i}" for i in range(4))


@dataclasses.dataclass(frozen=True)
class Config:
    """Task keyword arguments, validated once."""

    images: str = "depth"  # "depth" (84x84 + box), "wide" (256x144), "none" (state + rays)
    random_heading: bool = False
    target: str = "hover"
    spawn: str = "nominal"
    obstacles: int = 8
    target_speed: float = 1.0
    target_distance: float = 8.0
    target_height: float = 5.0
    miss_rate: float = 0.0
    box_jitter: float = 0.0
    rgb: bool = False

    def __post_init__(self) -> None:
        if self.target not in TARGETS:
            raise ValueError(f"unknown target {self.target!r}; known: {', '.join(TARGETS)}")
        if self.spawn not in SPAWNS:
            raise ValueError(f"unknown spawn {self.spawn!r}; known: {', '.join(SPAWNS)}")
        count = len(_OBSTACLE_BODIES)
        if isinstance(self.obstacles, bool) or not isinstance(self.obstacles, int):
            raise ValueError(f"obstacles must be an integer 0-{count}, got {self.obstacles!r}")
        if not 0 <= self.obstacles <= count:
            raise ValueError(
                f"obstacles must be 0-{count} (the arena's pool), got {self.obstacles}"
            )
        for name, low, high in (
            ("target_speed", 0.0, 3.0),
            ("target_distance", 2.0, 20.0),
            ("target_height", -1.0, 9.0),
            ("miss_rate", 0.0, 1.0),
            ("box_jitter", 0.0, 1.0),
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ValueError(f"{name} must be a number, got {value!r}")
            if not low <= value <= high:
                raise ValueError(f"{name} must be within [{low:g}, {high:g}], got {value!r}")
        if self.target_speed == 0.0 and self.target != "hover":
            raise ValueError(f"target={self.target!r} needs target_speed > 0")
        if not isinstance(self.rgb, bool):
            raise ValueError(f"rgb must be true or false, got {self.rgb!r}")

    @property
    def noise(self) -> render.DetectorNoise:
        """Returns the detector's error model."""
        return render.DetectorNoise(miss_rate=self.miss_rate, jitter=self.box_jitter)


@dataclasses.dataclass(frozen=True)
class ObstaclePool:
    """The arena's obstacles (fixed shapes; the task places them): one row per obstacle."""

    names: tuple[str, ...]
    half_size: np.ndarray  # (M, 3) box half-extents; columns: radius, radius, half height (m)
    round: np.ndarray  # (M,) bool, True for columns (cylinders)


@dataclasses.dataclass(frozen=True)
class ObstacleLayout:
    """Where the obstacles of N worlds stand; arrays have leading axes (N, M)."""

    centre: np.ndarray  # (N, M, 3) m
    yaw: np.ndarray  # (N, M) rad, about z
    half_size: np.ndarray  # (N, M, 3) m
    round: np.ndarray  # (N, M) bool
    active: np.ndarray  # (N, M) bool; inactive obstacles are out of the arena


@dataclasses.dataclass(frozen=True)
class EpisodeDraw:
    """Everything random about one episode, drawn at its start from the task RNG."""

    pursuer_position: np.ndarray  # (3,) m
    pursuer_heading: float  # (rad) yaw from +x, counter-clockwise
    target_position: np.ndarray  # (3,) m
    waypoints: np.ndarray  # (K, 3) m; the target's patrol (its spawn first)
    obstacles: ObstacleLayout  # one world


@dataclasses.dataclass
class FlightReference:
    """The inner controller's reference of N pursuers: what the held actions command.

    `position` / `velocity` follow the commanded velocity through an acceleration-limited
    reference model (AirSim's moveByVelocity is a velocity command too); the pursuer tracks it.
    """

    position: np.ndarray  # (N, 3) m
    velocity: np.ndarray  # (N, 3) m/s
    acceleration: np.ndarray  # (N, 3) m/s^2
    heading: np.ndarray  # (N,) rad
    command_velocity: np.ndarray  # (N, 3) m/s, world frame
    command_turn_rate: np.ndarray  # (N,) rad/s

    @classmethod
    def at_rest(cls, position: np.ndarray, heading: np.ndarray) -> FlightReference:
        """Returns a reference hovering at positions (N, 3) with headings (N,)."""
        position = np.array(position, float)
        zeros = np.zeros_like(position)
        return cls(
            position=position.copy(),
            velocity=zeros.copy(),
            acceleration=zeros.copy(),
            heading=np.array(heading, float),
            command_velocity=zeros.copy(),
            command_turn_rate=np.zeros(len(position)),
        )

    def rest(self, world: int, position: np.ndarray, heading: float) -> None:
        """Puts world's reference at rest at `position` (3,) with `heading` (rad)."""
        self.position[world] = position
        self.velocity[world] = self.acceleration[world] = self.command_velocity[world] = 0.0
        self.heading[world] = heading
        self.command_turn_rate[world] = 0.0


@dataclasses.dataclass(frozen=True)
class Vehicle:
    """The pursuer's parameters the inner controller needs (read from the model)."""

    mass: float  # (kg)
    inertia: np.ndarray  # (3,) principal moments (kg m^2)
    unmix: np.ndarray  # (4, 4) [collective N, roll/pitch/yaw torque N m] -> rotor thrusts N
    max_thrust: float  # (N) per rotor


# -- Array functions: every argument and result has a leading world axis N. ------------------


def yaw_of(orientation: np.ndarray) -> np.ndarray:
    """Returns the yaw (N,) in rad of orientations given as quaternions (N, 4) [w x y z]."""
    w, x, y, z = orientation[:, 0], orientation[:, 1], orientation[:, 2], orientation[:, 3]
    return np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def to_heading_frame(vectors: np.ndarray, heading: np.ndarray) -> np.ndarray:
    """Returns world vectors (N, 3) in the heading frame of yaws (N,): forward, left, up."""
    cos, sin = np.cos(heading), np.sin(heading)
    out = np.empty_like(vectors)
    out[:, 0] = cos * vectors[:, 0] + sin * vectors[:, 1]
    out[:, 1] = cos * vectors[:, 1] - sin * vectors[:, 0]
    out[:, 2] = vectors[:, 2]
    return out


def action_command(action: np.ndarray, heading: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Returns the commands of actions (N,) at commanded headings (N,).

    Returns (velocity (N, 3) in m/s, world frame; turn rate (N,) in rad/s), both held for the
    action's second (table in the module docstring).
    """
    action = np.asarray(action)
    velocity = np.zeros((len(action), 3))
    forward = action == 0
    velocity[forward, 0] = FORWARD_SPEED * np.cos(heading[forward])
    velocity[forward, 1] = FORWARD_SPEED * np.sin(heading[forward])
    velocity[action == 3, 2] = CLIMB_SPEED
    velocity[action == 4, 2] = -CLIMB_SPEED
    turn_rate = np.select([action == 1, action == 2], [TURN_LEFT, -TURN_RIGHT], 0.0)
    return velocity, turn_rate / _CONTROL_TIMESTEP


def advance_reference(
    reference: FlightReference, dt: float, where: np.ndarray | None = None
) -> None:
    """Advances N references by one physics step of dt seconds, in place.

    The reference velocity slews towards the commanded one at _REFERENCE_ACCELERATION, so the
    airframe is never asked for an impossible step in velocity. `where` (N,) bool limits the
    step to those worlds; the others keep their reference.
    """
    change = reference.command_velocity - reference.velocity
    limit = _REFERENCE_ACCELERATION * dt
    change = np.minimum(np.maximum(change, -limit), limit)
    if where is None:
        reference.velocity += change
        reference.acceleration = change / dt
        reference.position += reference.velocity * dt
        reference.heading += reference.command_turn_rate * dt
        return
    change = change[where]
    velocity = reference.velocity[where] + change
    reference.velocity[where] = velocity
    reference.acceleration[where] = change / dt
    reference.position[where] += velocity * dt
    reference.heading[where] += reference.command_turn_rate[where] * dt


def settle_position(reference: FlightReference) -> np.ndarray:
    """Returns where N references come to rest (N, 3) in m if their commands stopped now.

    A held command moves this point by command x duration when it starts and ends at rest
    (forward: 2 m); a reversal (up, then down) moves it by less, since the reference slews.
    """
    velocity = reference.velocity
    return reference.position + velocity * np.abs(velocity) / (2.0 * _REFERENCE_ACCELERATION)


def rotor_thrusts(
    position: np.ndarray,
    velocity: np.ndarray,
    orientation: np.ndarray,
    gyro: np.ndarray,
    reference: FlightReference,
    vehicle: Vehicle,
) -> np.ndarray:
    """Returns the four rotor thrust commands (N, 4) in N of the inner controller.

    position, velocity (N, 3): world frame; orientation (N, 4): quaternions; gyro (N, 3): body
    rates. A PD loop on the reference position and velocity (plus its acceleration, fed
    forward) asks for an acceleration, capped at 25 deg of tilt; that becomes a thrust vector,
    hence roll and pitch set points in the commanded heading's frame; an attitude PD loop (yaw
    tracking the commanded heading and turn rate) asks for body torques; the X-frame mixer turns
    collective thrust and torques into rotor thrusts, clipped to the actuators' range.
    """
    error = np.minimum(
        np.maximum(reference.position - position, -_MAX_POSITION_ERROR), _MAX_POSITION_ERROR
    )
    acceleration = (
        _KP_POSITION * error
        + _KV_VELOCITY * (reference.velocity - velocity)
        + reference.acceleration
    )
    ax, ay = acceleration[:, 0], acceleration[:, 1]
    horizontal_limit = _GRAVITY * np.tan(_MAX_TILT)
    scale = horizontal_limit / np.maximum(np.hypot(ax, ay), horizontal_limit)
    vertical = _GRAVITY + np.minimum(
        np.maximum(acceleration[:, 2], -_MAX_VERTICAL_ACCELERATION), _MAX_VERTICAL_ACCELERATION
    )
    cos, sin = np.cos(reference.heading), np.sin(reference.heading)
    w, x, y, z = orientation[:, 0], orientation[:, 1], orientation[:, 2], orientation[:, 3]
    roll = np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = np.arcsin(np.minimum(np.maximum(2.0 * (w * y - z * x), -1.0), 1.0))
    yaw = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    # Z-Y-X angles that point the thrust along the demanded acceleration (forward tilts the
    # nose down: positive pitch; left is a negative roll).
    pitch_target = np.arctan2((cos * ax + sin * ay) * scale, vertical)
    roll_target = np.arctan2((sin * ax - cos * ay) * scale * np.cos(pitch_target), vertical)
    wrench = np.empty((len(vertical), 4))
    wrench[:, 0] = vehicle.mass * vertical / (np.cos(roll) * np.cos(pitch))
    wrench[:, 1] = roll - roll_target
    wrench[:, 2] = pitch - pitch_target
    wrench[:, 3] = np.remainder(yaw - reference.heading + np.pi, 2.0 * np.pi) - np.pi
    rate_error = gyro.copy()
    rate_error[:, 2] -= reference.command_turn_rate
    wrench[:, 1:] = -vehicle.inertia * (_ATTITUDE_GAIN * wrench[:, 1:] + _RATE_GAIN * rate_error)
    wrench[:, 3] = np.minimum(np.maximum(wrench[:, 3], -_MAX_YAW_TORQUE), _MAX_YAW_TORQUE)
    # wrench @ unmix.T, summed term by term: a matrix product's BLAS kernel (and so its
    # rounding) depends on N, and each world's thrusts must not depend on how many run.
    unmix = vehicle.unmix
    thrust = wrench[:, 0:1] * unmix[:, 0]
    for k in range(1, 4):
        thrust = thrust + wrench[:, k : k + 1] * unmix[:, k]
    return np.minimum(np.maximum(thrust, 0.0), vehicle.max_thrust)


def obstacle_distance(points: np.ndarray, layout: ObstacleLayout) -> np.ndarray:
    """Returns the distance (N, P) in m from points (N, P, 3) to the nearest obstacle surface.

    Negative inside an obstacle; inf when a world has no obstacle.
    """
    offset = points[:, :, None, :] - layout.centre[:, None, :, :]  # (N, P, M, 3)
    cos, sin = np.cos(layout.yaw)[:, None, :], np.sin(layout.yaw)[:, None, :]
    local_x = cos * offset[..., 0] + sin * offset[..., 1]
    local_y = cos * offset[..., 1] - sin * offset[..., 0]
    half = layout.half_size[:, None, :, :]
    vertical = np.abs(offset[..., 2]) - half[..., 2]
    box = np.stack([np.abs(local_x) - half[..., 0], np.abs(local_y) - half[..., 1], vertical], -1)
    radial = np.hypot(local_x, local_y) - half[..., 0]
    column = np.stack([radial, vertical], -1)
    box_distance = np.linalg.norm(np.maximum(box, 0.0), axis=-1) + np.minimum(box.max(-1), 0.0)
    column_distance = np.linalg.norm(np.maximum(column, 0.0), axis=-1) + np.minimum(
        column.max(-1), 0.0
    )
    distance = np.where(layout.round[:, None, :], column_distance, box_distance)
    distance = np.where(layout.active[:, None, :], distance, np.inf)
    return distance.min(axis=-1, initial=np.inf)


def geofence_margins(position: np.ndarray) -> np.ndarray:
    """Returns the distance (N, 6) in m from positions (N, 3) to each geofence limit.

    Order: x, y, z low limits, then x, y, z high limits; negative beyond a limit.
    """
    return np.concatenate([position - GEOFENCE_LOW, GEOFENCE_HIGH - position], axis=1)


def outside_geofence(position: np.ndarray) -> np.ndarray:
    """Returns whether positions (N, 3) are outside the geofence (N,)."""
    return np.any(geofence_margins(position) < 0.0, axis=1)


def episode_event(pursuer: np.ndarray, target: np.ndarray, contact: np.ndarray) -> np.ndarray:
    """Returns what ends the episode after a physics step, as indices into common.REASONS (N,).

    pursuer, target (N, 3): positions; contact (N,): the pursuer touches anything. "caught"
    wins over a simultaneous collision or geofence exit; "running" when nothing happened.
    """
    offset = target - pursuer
    caught = (offset * offset).sum(axis=1) < CATCH_RADIUS**2
    outside = ((pursuer < GEOFENCE_LOW) | (pursuer > GEOFENCE_HIGH)).any(axis=1)
    return np.where(
        caught,
        _CAUGHT,
        np.where(contact, _COLLISION, np.where(outside, _GEOFENCE, _RUNNING)),
    )


def step_penalty(step: np.ndarray) -> np.ndarray:
    """Returns the penalty (N,) of action number `step` (1-based): 1 to 4 by 50-action bracket."""
    bracket = (np.asarray(step) - 1) // _PENALTY_BRACKET + 1
    return np.clip(bracket, 1, MAX_STEPS // _PENALTY_BRACKET).astype(float)


def reward(reason: np.ndarray, step: np.ndarray) -> np.ndarray:
    """Returns the reward (N,) of action number `step` ending in `reason` (REASONS indices)."""
    caught = reason == common.REASON_INDEX["caught"]
    failed = np.isin(reason, [common.REASON_INDEX["collision"], common.REASON_INDEX["geofence"]])
    return (
        -step_penalty(step)
        + np.where(caught, _CATCH_BONUS, 0.0)
        - np.where(failed, _FAILURE_PENALTY, 0.0)
    )


def observe_scalars(
    pursuer: np.ndarray, heading: np.ndarray, target: np.ndarray, step: np.ndarray
) -> dict[str, np.ndarray]:
    """Returns target_offset (N, 3), distance (N, 1) and time_fraction (N, 1)."""
    offset = target - pursuer
    return {
        "target_offset": to_heading_frame(offset, heading),
        "distance": np.linalg.norm(offset, axis=1, keepdims=True),
        "time_fraction": (np.asarray(step, float) / MAX_STEPS)[:, None],
    }


def ray_directions(heading: np.ndarray) -> np.ndarray:
    """Returns unit horizontal ray directions (N, 8, 3): forward, then every 45 deg leftwards."""
    angles = heading[:, None] + np.arange(_RAYS) * (2.0 * np.pi / _RAYS)
    return np.stack([np.cos(angles), np.sin(angles), np.zeros_like(angles)], axis=-1)


def geofence_ray_distance(origin: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """Returns how far rays (N, R, 3) from points (N, 3) inside the geofence run to leave it."""
    with np.errstate(divide="ignore", invalid="ignore"):
        to_high = (GEOFENCE_HIGH - origin)[:, None, :] / directions
        to_low = (GEOFENCE_LOW - origin)[:, None, :] / directions
    exits = np.where(directions > 0, to_high, np.where(directions < 0, to_low, np.inf))
    return np.maximum(exits.min(axis=-1), 0.0)


def observe_ranges(
    obstacle_ranges: np.ndarray, position: np.ndarray, heading: np.ndarray
) -> dict[str, np.ndarray]:
    """Returns the `state` task's ranges (N, 8) and vertical_clearance (N, 2) in m.

    obstacle_ranges (N, 8): what the rays hit in the scene (negative: nothing within range).
    The rays also stop at the geofence; everything is clipped to RAY_RANGE.
    """
    hits = np.where(obstacle_ranges < 0.0, np.inf, obstacle_ranges)
    fence = geofence_ray_distance(position, ray_directions(heading))
    vertical = np.stack([position[:, 2] - GEOFENCE_LOW[2], GEOFENCE_HIGH[2] - position[:, 2]], 1)
    return {
        "ranges": np.clip(np.minimum(hits, fence), 0.0, RAY_RANGE),
        "vertical_clearance": np.clip(vertical, 0.0, RAY_RANGE),
    }


def target_command(
    mode: str,
    target: np.ndarray,
    pursuer: np.ndarray,
    waypoint: np.ndarray,
    speed: float,
    obstacles: ObstacleLayout,
) -> np.ndarray:
    """Returns the targets' velocities (N, 3) in m/s for the coming action.

    hover: still. waypoints: towards `waypoint` (N, 3) at `speed`, arriving within the action
    at the latest. evade: once the pursuer is within 6 m, away from it at `speed`, turning by up
    to 135 deg (horizontally) where the straight escape would leave the geofence (1 m margin)
    or come within 1 m of an obstacle; still when boxed in or when the pursuer is farther.
    """
    n = len(target)
    if mode == "hover":
        return np.zeros((n, 3))
    if mode == "waypoints":
        leg = waypoint - target
        length = np.linalg.norm(leg, axis=1, keepdims=True)
        pace = np.minimum(speed, length / _CONTROL_TIMESTEP)
        return np.where(length > 1e-9, leg / np.maximum(length, 1e-9) * pace, 0.0)
    away = target - pursuer
    distance = np.linalg.norm(away, axis=1)
    flee = away / np.maximum(distance, 1e-9)[:, None]
    horizontal = np.arctan2(flee[:, 1], flee[:, 0])[:, None] + _EVADE_TURNS  # (N, C)
    candidates = np.concatenate(
        [
            flee[:, None, :],
            np.stack([np.cos(horizontal), np.sin(horizontal), np.zeros_like(horizontal)], -1),
        ],
        axis=1,
    )  # (N, C + 1, 3) unit directions, the straight escape first
    ends = target[:, None, :] + candidates * speed * _CONTROL_TIMESTEP
    inside = np.all(
        (ends >= GEOFENCE_LOW + _TARGET_FENCE_MARGIN)
        & (ends <= GEOFENCE_HIGH - _TARGET_FENCE_MARGIN),
        axis=-1,
    )
    clear = obstacle_distance(ends, obstacles) > _TARGET_OBSTACLE_MARGIN
    usable = inside & clear
    choice = np.argmax(usable, axis=1)
    velocity = candidates[np.arange(n), choice] * speed
    fleeing = (distance < _EVADE_RADIUS) & usable.any(axis=1)
    return np.where(fleeing[:, None], velocity, 0.0)


def next_waypoint(target: np.ndarray, waypoints: np.ndarray, index: np.ndarray) -> np.ndarray:
    """Returns the waypoint index (N,) to fly to: the next one once the current is reached."""
    current = waypoints[np.arange(len(target)), index]
    arrived = np.linalg.norm(current - target, axis=1) < 1e-3
    return np.where(arrived, (index + 1) % waypoints.shape[1], index)


def follow_camera_position(pursuer: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Returns where the `follow` camera stands (N, 3) for spawns (N, 3): behind the pursuer.

    Behind means away from the target, horizontally, so the target is beyond the pursuer.
    """
    away = pursuer[:, :2] - target[:, :2]
    away /= np.maximum(np.linalg.norm(away, axis=1, keepdims=True), 1e-9)
    right = np.stack([away[:, 1], -away[:, 0]], axis=1)  # the pursuer's right, facing the target
    position = np.empty_like(pursuer)
    position[:, :2] = pursuer[:, :2] + _FOLLOW_BACK * away - _FOLLOW_SIDE * right
    position[:, 2] = pursuer[:, 2] + _FOLLOW_UP
    return np.clip(position, -_FOLLOW_BOUNDS, _FOLLOW_BOUNDS)


def video_framing(pursuer: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Returns (look-at points (N, 3), distances (N,) in m) that keep both drones in view."""
    separation = np.linalg.norm(target - pursuer, axis=1)
    fit = 0.75 * separation / np.tan(np.radians(_VIDEO_FOVY) / 2.0)
    return (pursuer + target) / 2.0, np.maximum(fit, 5.0)


# -- Episode draws (one world from its RNG). ---------------------------------------------------


def _uniform(random: Any, low: Sequence[float], high: Sequence[float]) -> np.ndarray:
    return random.uniform(np.asarray(low, float), np.asarray(high, float))


def _draw_spawns(random: Any, config: Config) -> tuple[np.ndarray, float, np.ndarray]:
    if config.spawn == "teleport":
        low, high = GEOFENCE_LOW + _TELEPORT_MARGIN, GEOFENCE_HIGH - _TELEPORT_MARGIN
        pursuer = _uniform(
            random, [low[0], low[1], _TELEPORT_HEIGHT[0]], [high[0], high[1], _TELEPORT_HEIGHT[1]]
        )
        heading = float(random.uniform(-np.pi, np.pi))
        for _ in range(100):
            bearing = random.uniform(-np.pi, np.pi)
            reach = random.uniform(*_TELEPORT_DISTANCE)
            target = pursuer + reach * np.array([np.cos(bearing), np.sin(bearing), 0.0])
            target[2] = random.uniform(*_TARGET_HEIGHT_RANGE)
            if np.all(target[:2] >= GEOFENCE_LOW[:2] + _TARGET_MARGIN) and np.all(
                target[:2] <= GEOFENCE_HIGH[:2] - _TARGET_MARGIN
            ):
                return pursuer, heading, target
        return pursuer, heading, np.array([0.0, 0.0, pursuer[2] + 2.0])
    pursuer = _NOMINAL_PURSUER + _uniform(random, -_PURSUER_NOISE, _PURSUER_NOISE)
    heading = float(random.uniform(-np.pi, np.pi)) if config.random_heading else 0.0
    ahead = np.array([config.target_distance, 0.0, config.target_height])
    target = _NOMINAL_PURSUER + ahead + _uniform(random, [-_TARGET_NOISE] * 3, [_TARGET_NOISE] * 3)
    target = np.clip(target, GEOFENCE_LOW + _TARGET_MARGIN, GEOFENCE_HIGH - _TARGET_MARGIN)
    return pursuer, heading, target


def _draw_waypoints(random: Any, start: np.ndarray) -> np.ndarray:
    points = [start]
    low = [GEOFENCE_LOW[0] + _TARGET_MARGIN, GEOFENCE_LOW[1] + _TARGET_MARGIN]
    high = [GEOFENCE_HIGH[0] - _TARGET_MARGIN, GEOFENCE_HIGH[1] - _TARGET_MARGIN]
    while len(points) < _WAYPOINTS:
        bearing = random.uniform(-np.pi, np.pi)
        leg = random.uniform(*_WAYPOINT_LEG)
        point = points[-1] + leg * np.array([np.cos(bearing), np.sin(bearing), 0.0])
        point[2] = random.uniform(*_TARGET_HEIGHT_RANGE)
        point[:2] = np.clip(point[:2], low, high)
        points.append(point)
    return np.array(points)


def _path_points(waypoints: np.ndarray, spacing: float = 0.5) -> np.ndarray:
    """Returns points along the closed polyline through waypoints (K, 3), `spacing` apart."""
    points = []
    for start, end in zip(waypoints, np.roll(waypoints, -1, axis=0), strict=True):
        count = max(int(np.ceil(np.linalg.norm(end - start) / spacing)), 1)
        points.append(start + np.linspace(0.0, 1.0, count, endpoint=False)[:, None] * (end - start))
    return np.concatenate(points)


def _draw_obstacles(
    random: Any, pool: ObstaclePool, count: int, keep_clear: np.ndarray
) -> ObstacleLayout:
    """Returns one world's layout: `count` obstacles away from the points (P, 3) to keep clear."""
    total = len(pool.names)
    centre = np.tile(_HIDDEN_OBSTACLE, (total, 1))
    yaw = np.zeros(total)
    active = np.zeros(total, bool)
    footprint = np.hypot(pool.half_size[:, 0], pool.half_size[:, 1])  # circumscribed radius
    for j in random.permutation(total)[:count]:
        for _ in range(40):
            xy = random.uniform(-_OBSTACLE_REGION, _OBSTACLE_REGION, 2)
            angle = 0.0 if pool.round[j] else random.uniform(0.0, np.pi)
            candidate = ObstacleLayout(
                centre=np.array([[[xy[0], xy[1], pool.half_size[j, 2]]]]),
                yaw=np.array([[angle]]),
                half_size=pool.half_size[None, j : j + 1],
                round=pool.round[None, j : j + 1],
                active=np.ones((1, 1), bool),
            )
            # Horizontal gaps: measure at the obstacle's mid-height.
            flat = keep_clear.copy()
            flat[:, 2] = pool.half_size[j, 2]
            if obstacle_distance(flat[None], candidate).min() < _SPAWN_CLEARANCE:
                continue
            gaps = np.hypot(*(centre[active, :2] - xy).T) - footprint[active] - footprint[j]
            if np.any(gaps < _OBSTACLE_GAP):
                continue
            centre[j], yaw[j], active[j] = candidate.centre[0, 0], angle, True
            break
    return ObstacleLayout(
        centre=centre[None],
        yaw=yaw[None],
        half_size=pool.half_size[None],
        round=pool.round[None],
        active=active[None],
    )


def draw_episode(random: Any, config: Config, pool: ObstaclePool) -> EpisodeDraw:
    """Returns one world's episode: spawns, the target's patrol and the obstacle layout."""
    pursuer, heading, target = _draw_spawns(random, config)
    if config.target == "waypoints":
        waypoints = _draw_waypoints(random, target)
        keep_clear = np.concatenate([pursuer[None], _path_points(waypoints)])
    else:
        waypoints = target[None]
        keep_clear = np.stack([pursuer, target])
    obstacles = _draw_obstacles(random, pool, config.obstacles, keep_clear)
    return EpisodeDraw(pursuer, heading, target, waypoints, obstacles)


# -- Images (one world from its data). ----------------------------------------------------------


def render_images(
    renderer: Callable[[int, int], render.Renderer],
    model: Any,
    data: Any,
    config: Config,
    pursuer: np.ndarray,
    target: np.ndarray,
    target_geoms: Sequence[int],
    random: Any,
) -> dict[str, np.ndarray]:
    """Returns the image observations of one world (table in the module docstring).

    renderer(height, width) returns the world's Renderer of that size; pursuer, target (3,)
    are the drones' positions. Only the images the task observes are rendered; the
    segmentation render is skipped when the target's bounding sphere is out of view.
    """
    images: dict[str, np.ndarray] = {}
    if config.images == "none" and not config.rgb:
        return images
    if config.images != "none":
        size, camera = (
            (DEPTH_SIZE, _CAMERA) if config.images == "depth" else (WIDE_SIZE, _WIDE_CAMERA)
        )
        depth = np.minimum(renderer(*size).depth(data, camera, _ONBOARD_HIDDEN), FAR)
        depth = _draw_grid(model, data, camera, depth, pursuer)
        if config.images == "depth":
            box = None
            if _target_in_view(model, data, camera, size, target):
                segmentation = renderer(*size).segmentation(data, camera, _ONBOARD_HIDDEN)
                box = render.detection_box(
                    segmentation, target_geoms, config.noise, random, min_size=_MIN_BOX
                )
            depth = render.draw_detection(depth, box, fill=FAR, ring=0.0)
        images["depth"] = depth.astype(np.float32)
    if config.rgb:
        rgb = renderer(*WIDE_SIZE).rgb(data, _WIDE_CAMERA, _ONBOARD_HIDDEN)
        if np.any(geofence_margins(pursuer[None]) < _GRID_REACH):
            depth = renderer(*WIDE_SIZE).depth(data, _WIDE_CAMERA, _ONBOARD_HIDDEN)
            grid = _grid(model, data, _WIDE_CAMERA, WIDE_SIZE, pursuer)
            rgb = render.paint(rgb, grid < depth, _GRID_RGB)
        images["rgb"] = rgb
    return images


def _grid(
    model: Any, data: Any, camera: str, size: tuple[int, int], pursuer: np.ndarray
) -> np.ndarray:
    return render.geofence_grid(
        model, data, camera, *size, GEOFENCE_LOW, GEOFENCE_HIGH, pursuer, reach=_GRID_REACH
    )


def _draw_grid(
    model: Any, data: Any, camera: str, depth: np.ndarray, pursuer: np.ndarray
) -> np.ndarray:
    if not np.any(geofence_margins(pursuer[None]) < _GRID_REACH):
        return depth
    return np.minimum(depth, _grid(model, data, camera, depth.shape, pursuer))


def _target_in_view(
    model: Any, data: Any, camera: str, size: tuple[int, int], target: np.ndarray
) -> bool:
    """Returns whether the target's bounding sphere may show in the image (conservatively)."""
    pixels, depth = render.project_points(model, data, camera, *size, target[None])
    (row, column), depth = pixels[0], float(depth[0])
    if depth <= -_TARGET_RADIUS:
        return False
    if depth <= _TARGET_RADIUS:
        return True  # the sphere straddles the camera plane
    fovy = render.camera_pose(model, data, camera)[2]
    margin = _TARGET_RADIUS * size[0] / (2.0 * np.tan(fovy / 2.0) * depth) + 1.0
    return bool(-margin <= row <= size[0] + margin and -margin <= column <= size[1] + margin)


# -- The task's logic over N worlds. ------------------------------------------------------------


def obstacle_ranges(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    origin: np.ndarray,
    directions: np.ndarray,
    pursuer_body: int,
) -> np.ndarray:
    """Returns what rays (R, 3) from `origin` (3,) hit within RAY_RANGE (R,), -1 for nothing.

    One world, from its model and data. Rays see geom group 0 (arena, obstacles, target), not
    the pursuer or the geofence.
    """
    directions = np.ascontiguousarray(directions, float)
    count = len(directions)
    distance = np.empty(count)
    mujoco.mj_multiRay(
        model,
        data,
        np.array(origin, float),
        directions.ravel(),
        _RAY_GROUPS,
        1,
        pursuer_body,
        np.empty(count, np.int32),
        distance,
        None,
        count,
        RAY_RANGE,
    )
    return distance


class _Indices:
    """Model addresses the hot path uses, resolved once per model (named indexing is slow)."""

    def __init__(self, model: Any) -> None:
        model = getattr(model, "ptr", model)
        self.layout = common.SensorLayout(model)
        slices = self.layout.slices
        self.position = slices["position"]
        self.velocity = slices["linear_velocity"]
        self.orientation = slices["orientation"]
        self.gyro = slices["gyro"]
        self.rotors = np.array([model.actuator(name).id for name in _ROTORS])
        self.rotor_act = model.actuator_actadr[self.rotors]
        self.pursuer_body = model.body("quadrotor").id
        self.pursuer_qpos = int(model.jnt_qposadr[model.body_jntadr[self.pursuer_body]])
        self.target_mocap = int(model.body_mocapid[model.body("target").id])
        self.target_geoms = tuple(
            int(i) for i in np.flatnonzero(model.geom_bodyid == model.body("target").id)
        )
        self.obstacle_bodies = np.array([model.body(name).id for name in _OBSTACLE_BODIES])
        self.follow_camera = model.camera("follow").id
        self.vehicle = _vehicle(model, self.rotors)


def _vehicle(model: mujoco.MjModel, rotors: np.ndarray) -> Vehicle:
    """Returns the pursuer's controller parameters: mass, inertia, and the X-frame mixer."""
    sites = model.actuator_trnid[rotors, 0]
    arm = model.site_pos[sites]  # thrust points in the body frame (body frame = inertial frame)
    yaw = model.actuator_gear[rotors, 5]
    mix = np.stack([np.ones(len(rotors)), arm[:, 1], -arm[:, 0], yaw])
    body = model.body("quadrotor").id
    return Vehicle(
        mass=float(model.body_subtreemass[body]),
        inertia=model.body_inertia[body].copy(),
        unmix=np.linalg.inv(mix),
        max_thrust=float(model.actuator_ctrlrange[rotors[0], 1]),
    )


class InterceptWorlds(common.Worlds):
    """N intercept worlds: obstacle layouts, target motion, pursuer controllers, episode ends.

    Every method works on all N worlds at once through common.SimArrays; the dm_control task
    runs N = 1 and the batched env N, so both step through exactly this code. An episode ends
    at the physics step where the pursuer catches the target, touches anything or leaves the
    geofence: that world is frozen there (`stepping`) for the rest of the action.

    Per world: `draws` (the episode's EpisodeDraw), `layout` (ObstacleLayout, (N, M)),
    `waypoints` (N, K, 3) and `waypoint` (N,) (the patrol and the leg being flown),
    `target_position` / `target_velocity` (N, 3), `reference` (FlightReference), `steps`
    (N,) actions taken, `event` (N,) what ended the episode at a physics step (REASONS
    indices, "running" while none) and `event_time` (N,) when.
    """

    metric_names = ("steps_to_catch",)
    context_names = ("start_distance_m", "obstacle_count")

    def __init__(self, config: Config, pool: ObstaclePool, model: Any, num_worlds: int) -> None:
        super().__init__(num_worlds)
        self.config, self.pool = config, pool
        self.index = _Indices(model)
        self.timestep = float(getattr(model, "ptr", model).opt.timestep)
        self.draws: list[EpisodeDraw | None] = [None] * num_worlds
        total = len(pool.names)
        self.layout = ObstacleLayout(
            centre=np.tile(_HIDDEN_OBSTACLE, (num_worlds, total, 1)),
            yaw=np.zeros((num_worlds, total)),
            half_size=np.tile(pool.half_size, (num_worlds, 1, 1)),
            round=np.tile(pool.round, (num_worlds, 1)),
            active=np.zeros((num_worlds, total), bool),
        )
        patrol = _WAYPOINTS if config.target == "waypoints" else 1
        self.waypoints = np.zeros((num_worlds, patrol, 3))
        self.waypoint = np.zeros(num_worlds, np.int64)
        self.target_position = np.zeros((num_worlds, 3))
        self.target_velocity = np.zeros((num_worlds, 3))
        self.reference = FlightReference.at_rest(np.zeros((num_worlds, 3)), np.zeros(num_worlds))
        self.steps = np.zeros(num_worlds, np.int64)
        self.event = np.full(num_worlds, _RUNNING, np.int64)
        self.event_time = np.full(num_worlds, np.nan)
        self.just_ended = np.zeros(num_worlds, bool)  # episodes the last control step ended

    def begin(self, sim: common.SimArrays, ids: np.ndarray, draws: list[EpisodeDraw]) -> None:
        """Starts episodes in worlds `ids`: obstacles laid out, both drones at their spawns."""
        index = self.index
        self.clear(ids)
        body_pos, body_quat = sim.model_field("body_pos"), sim.model_field("body_quat")
        cam_pos = sim.model_field("cam_pos")
        hover = index.vehicle.mass * _GRAVITY / len(_ROTORS)
        root = index.pursuer_qpos
        for world, draw in zip(ids, draws, strict=True):
            self.draws[world] = draw
            layout = draw.obstacles
            self.layout.centre[world] = layout.centre[0]
            self.layout.yaw[world] = layout.yaw[0]
            self.layout.active[world] = layout.active[0]
            body_pos[world, index.obstacle_bodies] = layout.centre[0]
            half = layout.yaw[0] / 2.0
            zeros = np.zeros_like(half)
            body_quat[world, index.obstacle_bodies] = np.stack(
                [np.cos(half), zeros, zeros, np.sin(half)], axis=1
            )
            heading = draw.pursuer_heading
            sim.qpos[world, root : root + 3] = draw.pursuer_position
            sim.qpos[world, root + 3 : root + 7] = [
                np.cos(heading / 2.0),
                0.0,
                0.0,
                np.sin(heading / 2.0),
            ]
            sim.qvel[world] = 0.0
            sim.act[world, index.rotor_act] = hover
            sim.ctrl[world, index.rotors] = hover
            self.target_position[world] = draw.target_position
            self.target_velocity[world] = 0.0
            sim.mocap_pos[world, index.target_mocap] = draw.target_position
            self.waypoints[world] = draw.waypoints
            self.reference.rest(world, draw.pursuer_position, heading)
            cam_pos[world, index.follow_camera] = follow_camera_position(
                draw.pursuer_position[None], draw.target_position[None]
            )[0]
            offset = draw.target_position - draw.pursuer_position
            self.values["start_distance_m"][world] = float(np.linalg.norm(offset))
            self.values["obstacle_count"][world] = float(layout.active.sum())
        self.waypoint[ids] = 0
        self.steps[ids] = 0
        self.event[ids] = _RUNNING
        self.event_time[ids] = np.nan
        self.just_ended[ids] = False

    def stepping(self) -> np.ndarray:
        """Returns which worlds the next physics step advances: those no event has ended (N,)."""
        return self.event == _RUNNING

    def apply_action(self, sim: common.SimArrays, action: Any) -> None:
        """Holds every world's action (N,) for the coming control step; sets target velocities.

        Raises ValueError unless there is one action 0-4 per world.
        """
        value = np.asarray(action).reshape(-1)
        actions = value.astype(np.int64) if value.size == self.num_worlds else None
        if actions is None or np.any((actions < 0) | (actions >= len(ACTION_NAMES))):
            raise ValueError(
                f"action must be one integer 0-{len(ACTION_NAMES) - 1} "
                f"({', '.join(ACTION_NAMES)}) per world, got {action!r}"
            )
        reference = self.reference
        velocity, turn_rate = action_command(actions, reference.heading)
        reference.command_velocity, reference.command_turn_rate = velocity, turn_rate
        config, target = self.config, self.target_position
        if config.target == "waypoints":
            self.waypoint = next_waypoint(target, self.waypoints, self.waypoint)
        self.target_velocity = target_command(
            config.target,
            target,
            sim.sensordata[:, self.index.position],
            self.waypoints[np.arange(self.num_worlds), self.waypoint],
            float(config.target_speed),
            self.layout,
        )

    def drive(self, sim: common.SimArrays) -> None:
        """Advances references and targets one physics step; sets the rotor thrusts.

        Frozen worlds keep theirs (they are not stepped).
        """
        live = self.stepping()
        if not live.any():
            return
        where = None if live.all() else live
        dt = self.timestep
        advance_reference(self.reference, dt, where)
        step = self.target_velocity * dt
        if where is None:
            self.target_position += step
        else:
            self.target_position[where] += step[where]
        index = self.index
        sim.mocap_pos[:, index.target_mocap] = self.target_position
        sensors = sim.sensordata
        sim.ctrl[:, index.rotors] = rotor_thrusts(
            sensors[:, index.position],
            sensors[:, index.velocity],
            sensors[:, index.orientation],
            sensors[:, index.gyro],
            self.reference,
            index.vehicle,
        )

    def blow(self, sim: common.SimArrays) -> None:
        """The arena is still air: nothing to set."""

    def watch(
        self,
        sim: common.SimArrays,
        before: np.ndarray | None = None,
        time_before: np.ndarray | None = None,
    ) -> None:
        """Records, for the worlds just stepped, a catch, touch or geofence exit at this step."""
        live = self.stepping()
        reason = episode_event(
            sim.sensordata[:, self.index.position], self.target_position, sim.ncon() > 0
        )
        new = live & (reason != _RUNNING)
        if new.any():
            self.event[new] = reason[new]
            self.event_time[new] = sim.time()[new]

    def judge(self, sim: common.SimArrays) -> None:
        """Counts the action and ends the episodes an event ended during it."""
        running = self.running()
        self.steps[running] += 1
        ended = running & (self.event != _RUNNING)
        self.reason[ended] = self.event[ended]
        caught = ended & (self.event == _CAUGHT)
        self.values["steps_to_catch"][caught] = self.steps[caught]
        self.just_ended = ended

    def observe(self, sim: common.SimArrays) -> dict[str, np.ndarray]:
        """Returns every world's observation arrays (table in the module docstring)."""
        return self.observe_worlds(sim, np.arange(self.num_worlds))

    def observe_worlds(self, sim: common.SimArrays, ids: np.ndarray) -> dict[str, np.ndarray]:
        """Returns the observation arrays of worlds `ids` only, {name: (len(ids), ...)}.

        Images and range rays are computed world by world from `sim.world(i)`, rendered with
        `sim.renderer`; world i's detector noise draws from `randoms[i]`.
        """
        index, config = self.index, self.config
        sensors = sim.sensordata[ids]
        pursuer = sensors[:, index.position]
        heading = yaw_of(sensors[:, index.orientation])
        target = self.target_position[ids]
        arrays = observe_scalars(pursuer, heading, target, self.steps[ids])
        if config.images == "none":
            directions = ray_directions(heading)
            ranges = np.stack(
                [
                    obstacle_ranges(*sim.world(i), pursuer[j], directions[j], index.pursuer_body)
                    for j, i in enumerate(ids)
                ]
            )
            arrays.update(observe_ranges(ranges, pursuer, heading))
        if config.images != "none" or config.rgb:
            images = [
                render_images(
                    sim.renderer,
                    *sim.world(i),
                    config,
                    pursuer[j],
                    target[j],
                    index.target_geoms,
                    self.randoms[i],
                )
                for j, i in enumerate(ids)
            ]
            arrays.update({key: np.stack([image[key] for image in images]) for key in images[0]})
        return arrays

    def reward(self, sim: common.SimArrays) -> np.ndarray:
        """Returns every world's reward (N,) for the action just judged.

        The terminal bonus or penalty is paid only in the step that ended the episode.
        """
        reason = np.where(self.just_ended, self.reason, _RUNNING)
        return reward(reason, self.steps)


# -- dm_control pieces. -----------------------------------------------------------------------


class Physics(engine.Physics):
    """Intercept physics: one world of InterceptWorlds, driven every physics step.

    It owns one `mjland.render.Renderer` per image size, created on first use and closed by
    `free()` (evaluation, the CLI and tests free their physics; a process that drops an env
    without freeing it leaves its GL context to `mujoco.Renderer`'s own cleanup).
    """

    worlds: InterceptWorlds | None = None
    _sim: common.SimArrays | None = None
    _index: _Indices | None = None
    _renderers: dict[tuple[int, int], render.Renderer] | None = None
    _frame_hook: tuple[int, Callable[[], None]] | None = None

    def sim(self) -> common.SimArrays:
        """Returns this physics as a single world of arrays (views, built once)."""
        if self._sim is None:
            self._sim = common.SimArrays.of_physics(self, renderer=self.renderer)
        return self._sim

    @property
    def index(self) -> _Indices:
        """Returns the resolved model addresses (built once per physics)."""
        if self._index is None:
            self._index = _Indices(self.model.ptr)
        return self._index

    def sensors(self) -> dict[str, np.ndarray]:
        """Returns every sensor as a (1, dim) array (a fresh copy)."""
        return self.index.layout.split(self.data.sensordata[None].copy())

    def pursuer_position(self) -> np.ndarray:
        """Returns the pursuer's centre of mass (3,) in m, world frame."""
        return self.data.sensordata[self.index.position].copy()

    def pursuer_velocity(self) -> np.ndarray:
        """Returns the pursuer's velocity (3,) in m/s, world frame."""
        return self.data.sensordata[self.index.velocity].copy()

    def pursuer_heading(self) -> float:
        """Returns the pursuer's yaw in rad (its heading frame's x axis from world +x)."""
        return float(yaw_of(self.data.sensordata[None, self.index.orientation])[0])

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
        return settle_position(self.worlds.reference)[0]

    def distance_to_target(self) -> float:
        """Returns the pursuer-target distance in m."""
        return float(np.linalg.norm(self.target_position() - self.pursuer_position()))

    def event(self) -> tuple[str, float] | None:
        """Returns (reason, time in s) of what ended the episode, or None while it runs."""
        worlds = self.worlds
        if worlds is None or worlds.event[0] == _RUNNING:
            return None
        return common.REASONS[worlds.event[0]], float(worlds.event_time[0])

    def set_frame_hook(self, every: int, hook: Callable[[], None] | None) -> None:
        """Calls `hook()` every `every` physics steps (for smooth videos); None removes it."""
        self._frame_hook = None if hook is None else (max(int(every), 1), hook)

    def step(self, nstep: int = 1) -> None:
        """Advances up to nstep physics steps, stopping at the step that ends the episode.

        Each step advances the reference and the target and runs the inner controller
        (`InterceptWorlds.drive`), then follows dm_control's legacy stepping (mj_step2 then
        mj_step1), so sensors and contacts describe the new state when the episode end is
        checked (`watch`).
        """
        worlds, sim = self.worlds, self.sim()
        model, data = self.model.ptr, self.data.ptr
        dt = float(model.opt.timestep)
        with self.check_invalid_state():
            for _ in range(nstep):
                if not worlds.stepping()[0]:
                    break
                worlds.drive(sim)
                mujoco.mj_step2(model, data)
                worlds.blow(sim)
                mujoco.mj_step1(model, data)
                worlds.watch(sim)
                if self._frame_hook is not None:
                    every, hook = self._frame_hook
                    if round(data.time / dt) % every == 0 or not worlds.stepping()[0]:
                        hook()

    def obstacle_ranges(self, directions: np.ndarray) -> np.ndarray:
        """Returns what rays (R, 3) from the pursuer hit within RAY_RANGE (R,), -1 for nothing.

        Rays see geom group 0 (arena, obstacles, target), not the pursuer or the geofence.
        """
        return obstacle_ranges(
            self.model.ptr,
            self.data.ptr,
            self.pursuer_position(),
            directions,
            self.index.pursuer_body,
        )

    def line_of_sight(
        self, lookat: np.ndarray, distance: float, azimuth: float, elevation: float
    ) -> bool:
        """Returns whether a free camera `distance` m from `lookat` sees it past the obstacles.

        azimuth and elevation in degrees (MuJoCo's free-camera convention); for video framing.
        """
        azimuth, elevation = np.radians(azimuth), np.radians(elevation)
        back = -np.array(
            [
                np.cos(elevation) * np.cos(azimuth),
                np.cos(elevation) * np.sin(azimuth),
                np.sin(elevation),
            ]
        )
        hit = mujoco.mj_ray(
            self.model.ptr,
            self.data.ptr,
            np.asarray(lookat, float),
            back,
            _RAY_GROUPS,
            1,
            self.model.ptr.body("target").id,
            np.zeros(1, np.int32),
        )
        return not 0.0 <= hit < distance

    def renderer(self, height: int, width: int) -> render.Renderer:
        """Returns this physics' renderer of that image size (created on first use)."""
        if self._renderers is None:
            self._renderers = {}
        key = (int(height), int(width))
        if key not in self._renderers:
            self._renderers[key] = render.Renderer(self, *key)
        return self._renderers[key]

    def free(self) -> None:
        """Closes this physics' renderers, then frees the MuJoCo structures."""
        for renderer in (self._renderers or {}).values():
            renderer.close()
        self._renderers = None
        super().free()


class Intercept(common.WorldsTask):
    """Catch the target drone: come within 1 m of it without touching anything or leaving."""

    metric_names = InterceptWorlds.metric_names
    context_names = InterceptWorlds.context_names
    trajectory_key = "distance"
    video_camera = "follow"

    def __init__(self, config: Config, pool: ObstaclePool, random: Any = None) -> None:
        super().__init__(random=random)
        self._config = config
        self._pool = pool
        self._video_azimuth = 0.0
        self._video_view = (0.0, _VIDEO_ELEVATION)  # (azimuth, elevation) in deg

    @property
    def draw(self) -> EpisodeDraw | None:
        """Returns the current episode's draw (spawns, patrol, obstacle layout)."""
        return None if self.worlds is None else self.worlds.draws[0]

    @property
    def steps(self) -> int:
        """Returns how many actions the current episode has taken."""
        return 0 if self.worlds is None else int(self.worlds.steps[0])

    def make_worlds(self, model: Any, num_worlds: int) -> InterceptWorlds:
        """Returns the task's logic for N worlds of `model` (the batched env's entry point)."""
        return InterceptWorlds(self._config, self._pool, model, num_worlds)

    def draw_episode(self, random: Any) -> EpisodeDraw:
        """Returns one episode's draw from `random` (the batched env's entry point)."""
        return draw_episode(random, self._config, self._pool)

    def initialize_episode(self, physics: Physics) -> None:
        worlds = self._attach(physics)
        draw = self.draw_episode(self.random)
        worlds.randoms[0] = self.random  # the detector's noise continues the task RNG
        worlds.begin(physics.sim(), np.array([0]), [draw])
        offset = draw.target_position - draw.pursuer_position
        self._video_azimuth = float(np.degrees(np.arctan2(offset[1], offset[0]))) + _VIDEO_SIDE
        self._video_view = (self._video_azimuth, _VIDEO_ELEVATION)

    def action_spec(self, physics: Physics) -> specs.DiscreteArray:
        return specs.DiscreteArray(len(ACTION_NAMES), dtype=np.int64, name="action")

    def get_observation(self, physics: Physics) -> collections.OrderedDict:
        arrays = self._attach(physics).observe(physics.sim())
        images = {key: arrays.pop(key) for key in ("depth", "rgb") if key in arrays}
        observation = common.fresh_observation(arrays)
        observation.update((key, np.array(value[0])) for key, value in images.items())
        return observation

    def observation_spec(self, physics: Physics) -> collections.OrderedDict:
        spec = collections.OrderedDict(
            target_offset=specs.Array((3,), np.float64, name="target_offset"),
            distance=specs.Array((1,), np.float64, name="distance"),
            time_fraction=specs.BoundedArray((1,), np.float64, 0.0, 1.0, name="time_fraction"),
        )
        if self._config.images == "none":
            spec["ranges"] = specs.BoundedArray((_RAYS,), np.float64, 0.0, RAY_RANGE, "ranges")
            spec["vertical_clearance"] = specs.BoundedArray(
                (2,), np.float64, 0.0, RAY_RANGE, name="vertical_clearance"
            )
        else:
            size = DEPTH_SIZE if self._config.images == "depth" else WIDE_SIZE
            spec["depth"] = specs.BoundedArray(size, np.float32, 0.0, FAR, name="depth")
        if self._config.rgb:
            spec["rgb"] = specs.Array((*WIDE_SIZE, 3), np.uint8, name="rgb")
        return spec

    def video_frame(self, physics: Physics, height: int = 360, width: int = 480) -> np.ndarray:
        """Returns a video frame: follow camera | onboard RGB with overlays | the agent's image.

        The middle panel marks the detection box (outline) and the geofence grid on the
        onboard colour image; the right one is the depth image the agent observes (in `state`,
        which observes none, the 84x84 one it would see), noise-free, scaled up. Renders with
        the physics' own renderers and never draws from the task RNG.
        """
        config = dataclasses.replace(
            self._config,
            images="depth" if self._config.images == "none" else self._config.images,
            miss_rate=0.0,
            box_jitter=0.0,
            rgb=False,
        )
        pursuer, target = physics.pursuer_position(), physics.target_position()
        geoms = physics.index.target_geoms
        lookat, distance = video_framing(pursuer[None], target[None])
        lookat, distance = lookat[0], float(distance[0])
        # Keep the current view while nothing hides the drones; otherwise cut to the first
        # clear one, swinging round and then climbing (a director's cut, not a pan).
        base = self._video_azimuth
        views = [self._video_view] + [
            (base + swing, elevation)
            for elevation in (_VIDEO_ELEVATION, -40.0, -65.0)
            for swing in (0.0, 40.0, -40.0, 80.0, -80.0)
        ]
        self._video_view = next(
            (v for v in views if physics.line_of_sight(lookat, distance, *v)), views[-1]
        )
        camera = render.look_at(lookat, distance, *self._video_view)
        follow = physics.renderer(height, width).rgb(physics, camera)
        onboard = physics.renderer(height, height)
        rgb = onboard.rgb(physics, _CAMERA, _ONBOARD_HIDDEN)
        if np.any(geofence_margins(pursuer[None]) < _GRID_REACH):
            depth = onboard.depth(physics, _CAMERA, _ONBOARD_HIDDEN)
            grid = _grid(physics, physics, _CAMERA, (height, height), pursuer)
            rgb = render.paint(rgb, grid < depth, _GRID_RGB)
        if config.images == "depth" and _target_in_view(
            physics, physics, _CAMERA, (height, height), target
        ):
            segmentation = onboard.segmentation(physics, _CAMERA, _ONBOARD_HIDDEN)
            box = render.detection_box(segmentation, geoms, min_size=3)
            if box is not None:
                line = max(height // 120, 1)
                rgb = render.paint(rgb, render.box_outline(box, height, height, line), _BOX_RGB)
        image = render_images(
            physics.renderer, physics, physics, config, pursuer, target, geoms, None
        )
        depth = image["depth"]
        scaled = render.resize_nearest(
            render.depth_to_rgb(depth, far=FAR),
            height,
            round(height * depth.shape[1] / depth.shape[0]),
        )
        observed = "observation" if self._config.images != "none" else "depth (not observed)"
        reason = common.REASONS[self.worlds.reason[0]]
        labels = [
            f"step {self.steps}  {reason if reason != 'running' else ''}".strip(),
            "onboard rgb: detection, geofence",
            f"{observed}: {depth.shape[0]}x{depth.shape[1]} depth 0-{FAR:g} m",
        ]
        return render.panel([follow, rgb, scaled], labels)

    def outcome(self, physics: Physics) -> dict[str, Any]:
        """Returns the episode's outcome; "timeout" once its actions ran out.

        Counted in actions, not physics time: an episode's physics stops at its ending event.
        """
        result = self._attach(physics).outcome(0)
        if result["reason"] == "running" and self.steps * _CONTROL_TIMESTEP >= (
            self._time_limit - 1e-9
        ):
            result["reason"] = "timeout"
        return result


@functools.cache
def _compiled_model() -> mujoco.MjModel:
    """Returns the scene compiled with the wide onboard camera added (cached; callers copy it)."""
    spec = mujoco.MjSpec.from_file(str(scene_path("intercept")))
    square = spec.camera(_CAMERA)
    # 90 deg horizontal at 16:9, AirSim's default FOV for its 256x144 captures.
    fovy = np.degrees(2.0 * np.arctan(np.tan(np.radians(45.0)) * WIDE_SIZE[0] / WIDE_SIZE[1]))
    spec.body("quadrotor").add_camera(
        name=_WIDE_CAMERA, pos=square.pos, xyaxes=square.alt.xyaxes, fovy=fovy
    )
    return spec.compile()


@functools.cache
def obstacle_pool() -> ObstaclePool:
    """Returns the arena's obstacle pool (shapes and sizes, read from the model)."""
    model = _compiled_model()
    half_size, round_ = [], []
    for name in _OBSTACLE_BODIES:
        geom = model.geom(name)
        if geom.type[0] == mujoco.mjtGeom.mjGEOM_CYLINDER:
            radius, half_height = geom.size[:2]
            half_size.append([radius, radius, half_height])
            round_.append(True)
        else:
            half_size.append(geom.size.copy())
            round_.append(False)
    return ObstaclePool(_OBSTACLE_BODIES, np.array(half_size, float), np.array(round_))


def _make(
    config: Config, environment_kwargs: Mapping[str, Any] | None, random: Any
) -> control.Environment:
    physics = Physics.from_model(wrapper.MjModel(mujoco.MjModel.__copy__(_compiled_model())))
    return common.make_environment(
        physics,
        Intercept(config, obstacle_pool(), random=random),
        control_timestep=_CONTROL_TIMESTEP,
        time_limit=_TIME_LIMIT,
        environment_kwargs=environment_kwargs,
    )


@SUITE.add("benchmarking")
def depth(
    target: str = "hover",
    spawn: str = "nominal",
    obstacles: int = 8,
    target_speed: float = 1.0,
    target_distance: float = 8.0,
    target_height: float = 5.0,
    miss_rate: float = 0.0,
    box_jitter: float = 0.0,
    rgb: bool = False,
    random: Any = None,
    environment_kwargs: Mapping[str, Any] | None = None,
) -> control.Environment:
    """Returns the paper's detection task: 84x84 depth with the target's box, plus scalars.

    target: "hover" | "waypoints" | "evade" (flees within 6 m); target_speed in m/s.
    spawn: "nominal" (target_distance m ahead, target_height m up) | "teleport" (the paper's
    Model-7: both drones anywhere). obstacles: how many of the arena's 10 stand (0-10).
    miss_rate, box_jitter: detector noise. rgb: also observe the 256x144 colour image.
    """
    config = Config(
        images="depth",
        target=target,
        spawn=spawn,
        obstacles=obstacles,
        target_speed=target_speed,
        target_distance=target_distance,
        target_height=target_height,
        miss_rate=miss_rate,
        box_jitter=box_jitter,
        rgb=rgb,
    )
    return _make(config, environment_kwargs, random)


@SUITE.add("benchmarking")
def depth_wide(
    target: str = "hover",
    spawn: str = "nominal",
    obstacles: int = 8,
    target_speed: float = 1.0,
    target_distance: float = 8.0,
    target_height: float = 5.0,
    rgb: bool = False,
    random: Any = None,
    environment_kwargs: Mapping[str, Any] | None = None,
) -> control.Environment:
    """Returns the paper's Model-1 setup: 256x144 depth without detection, plus scalars.

    Keyword arguments as in `depth` (there is no detection box, so no detector noise).
    """
    config = Config(
        images="wide",
        target=target,
        spawn=spawn,
        obstacles=obstacles,
        target_speed=target_speed,
        target_distance=target_distance,
        target_height=target_height,
        rgb=rgb,
    )
    return _make(config, environment_kwargs, random)


@SUITE.add("benchmarking")
def state(
    target: str = "hover",
    spawn: str = "nominal",
    obstacles: int = 8,
    target_speed: float = 1.0,
    target_distance: float = 8.0,
    target_height: float = 5.0,
    random: Any = None,
    environment_kwargs: Mapping[str, Any] | None = None,
) -> control.Environment:
    """Returns the image-free task: scalars, 8 horizontal range rays, vertical clearance.

    Keyword arguments as in `depth`. Nothing is rendered, so it runs at physics speed.
    """
    config = Config(
        images="none",
        target=target,
        spawn=spawn,
        obstacles=obstacles,
        target_speed=target_speed,
        target_distance=target_distance,
        target_height=target_height,
    )
    return _make(config, environment_kwargs, random)


@SUITE.add("benchmarking")
def random_heading(
    target: str = "hover",
    spawn: str = "nominal",
    obstacles: int = 8,
    target_speed: float = 1.0,
    target_distance: float = 8.0,
    target_height: float = 5.0,
    miss_rate: float = 0.0,
    box_jitter: float = 0.0,
    rgb: bool = False,
    random: Any = None,
    environment_kwargs: Mapping[str, Any] | None = None,
) -> control.Environment:
    """Returns `depth` with the pursuer's initial heading drawn uniformly (the paper's Model-8).

    The target stays target_distance m along +x from the start pad, so the pursuer must first
    find it. Keyword arguments as in `depth`.
    """
    config = Config(
        images="depth",
        random_heading=True,
        target=target,
        spawn=spawn,
        obstacles=obstacles,
        target_speed=target_speed,
        target_distance=target_distance,
        target_height=target_height,
        miss_rate=miss_rate,
        box_jitter=box_jitter,
        rgb=rgb,
    )
    return _make(config, environment_kwargs, random)

"""intercept: the arena's obstacles and geofence, the target's motion and the episode draws.

Obstacles are boxes and columns from the arena's pool (models/arena), laid out anew each
episode away from both spawns (and the target's patrol); distances to them are computed
analytically (signed distance to a rotated box or a cylinder), over N worlds at once.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import mujoco
import numpy as np

from mjland.tasks.intercept.config import (
    CONTROL_TIMESTEP,
    GEOFENCE_HIGH,
    GEOFENCE_LOW,
    OBSTACLE_BODIES,
    WAYPOINTS,
    Config,
)

_OBSTACLE_REGION = 14.0  # (m) obstacle centres lie within +-14 m in x and y
SPAWN_CLEARANCE = 2.5  # (m) horizontal gap from any obstacle to either spawn and the target path
_OBSTACLE_GAP = 1.5  # (m) least gap between the footprints of two obstacles
_BOUND_MARGIN = 1e-6  # (m) slack on the footprint bound that skips an exact distance
HIDDEN_OBSTACLE = np.array([0.0, 0.0, -100.0])  # (m) where unused obstacles wait, under the floor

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
_WAYPOINT_LEG = (4.0, 9.0)  # (m) length of each leg
_EVADE_RADIUS = 6.0  # (m) an evading target flees once the pursuer is this close
_TARGET_FENCE_MARGIN = 1.0  # (m) an evading target keeps this far inside the geofence
_TARGET_OBSTACLE_MARGIN = 1.0  # (m) ... and this far from obstacles
_EVADE_TURNS = np.radians([0.0, 45.0, -45.0, 90.0, -90.0, 135.0, -135.0])  # (rad) escape options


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


def obstacle_pool(model: mujoco.MjModel) -> ObstaclePool:
    """Returns the arena's obstacle pool (shapes and sizes), read from a compiled model."""
    model = getattr(model, "ptr", model)
    half_size, round_ = [], []
    for name in OBSTACLE_BODIES:
        geom = model.geom(name)
        if geom.type[0] == mujoco.mjtGeom.mjGEOM_CYLINDER:
            radius, half_height = geom.size[:2]
            half_size.append([radius, radius, half_height])
            round_.append(True)
        else:
            half_size.append(geom.size.copy())
            round_.append(False)
    return ObstaclePool(OBSTACLE_BODIES, np.array(half_size, float), np.array(round_))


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


def geofence_ray_distance(origin: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """Returns how far rays (N, R, 3) from points (N, 3) inside the geofence run to leave it."""
    with np.errstate(divide="ignore", invalid="ignore"):
        to_high = (GEOFENCE_HIGH - origin)[:, None, :] / directions
        to_low = (GEOFENCE_LOW - origin)[:, None, :] / directions
    exits = np.where(directions > 0, to_high, np.where(directions < 0, to_low, np.inf))
    return np.maximum(exits.min(axis=-1), 0.0)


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
        pace = np.minimum(speed, length / CONTROL_TIMESTEP)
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
    ends = target[:, None, :] + candidates * speed * CONTROL_TIMESTEP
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
    while len(points) < WAYPOINTS:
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
    centre = np.tile(HIDDEN_OBSTACLE, (total, 1))
    yaw = np.zeros(total)
    active = np.zeros(total, bool)
    footprint = np.hypot(pool.half_size[:, 0], pool.half_size[:, 1])  # circumscribed radius
    for j in random.permutation(total)[:count]:
        # Horizontal gaps: measure at the obstacle's mid-height.
        half_height = pool.half_size[j, 2]
        flat = keep_clear.copy()
        flat[:, 2] = half_height
        for _ in range(40):
            xy = random.uniform(-_OBSTACLE_REGION, _OBSTACLE_REGION, 2)
            angle = 0.0 if pool.round[j] else random.uniform(0.0, np.pi)
            middle = np.array([xy[0], xy[1], half_height])
            # No point comes nearer the obstacle than its distance from the centre less the
            # footprint: only a candidate that bound does not clear (with a margin far above
            # rounding) needs the exact distance.
            bound = np.hypot(flat[:, 0] - xy[0], flat[:, 1] - xy[1]).min() - footprint[j]
            if bound < SPAWN_CLEARANCE + _BOUND_MARGIN:
                candidate = ObstacleLayout(
                    centre=middle[None, None],
                    yaw=np.array([[angle]]),
                    half_size=pool.half_size[None, j : j + 1],
                    round=pool.round[None, j : j + 1],
                    active=np.ones((1, 1), bool),
                )
                if obstacle_distance(flat[None], candidate).min() < SPAWN_CLEARANCE:
                    continue
            gaps = np.hypot(*(centre[active, :2] - xy).T) - footprint[active] - footprint[j]
            if np.any(gaps < _OBSTACLE_GAP):
                continue
            centre[j], yaw[j], active[j] = middle, angle, True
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

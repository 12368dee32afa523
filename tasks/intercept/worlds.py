"""intercept: episode ends, rewards and observations over N worlds, and InterceptWorlds.

`InterceptWorlds` keeps every episode's state for N worlds (obstacle layouts, target motion,
the pursuer's flight reference, action counts, events) and runs the task's logic on all of
them at once: the dm_control task runs one world, the batched env N, to the bit.
"""

from __future__ import annotations

import collections
from typing import Any

import numpy as np
from dm_env import specs

from mjland.sim import rotations
from mjland.sim.airframe import Airframe
from mjland.tasks import base, shaping
from mjland.tasks.intercept import arena, fidelity, flight, sensing, video
from mjland.tasks.intercept.arena import EpisodeDraw, ObstacleLayout
from mjland.tasks.intercept.config import (
    ACTION_NAMES,
    CATCH_RADIUS,
    DEPTH_SIZE,
    FAR,
    GEOFENCE_HIGH,
    GEOFENCE_LOW,
    MAX_STEPS,
    POTENTIAL_DISTANCE,
    RAY_RANGE,
    RAYS,
    WAYPOINTS,
    WIDE_SIZE,
    Config,
)

_CATCH_BONUS = 100.0  # (-) on the catching action
_FAILURE_PENALTY = 100.0  # (-) on a collision or geofence exit
_PENALTY_BRACKET = 50  # (actions) the step penalty grows by 1 every 50 actions
_FAILED = base.reason_table(("collision", "geofence"))  # endings the reward penalises
_RUNNING, _CAUGHT, _COLLISION, _GEOFENCE = (
    base.REASON_INDEX[r] for r in ("running", "caught", "collision", "geofence")
)


def episode_event(pursuer: np.ndarray, target: np.ndarray, contact: np.ndarray) -> np.ndarray:
    """Returns what ends the episode after a physics step, as indices into base.REASONS (N,).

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
    caught = reason == base.REASON_INDEX["caught"]
    failed = _FAILED[reason]
    return (
        -step_penalty(step)
        + np.where(caught, _CATCH_BONUS, 0.0)
        - np.where(failed, _FAILURE_PENALTY, 0.0)
    )


def potential(pursuer: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Returns reward=potential's Phi (N,) within (-1, 0]: the pursuer-to-target distance over
    POTENTIAL_DISTANCE, saturated (shaping.saturated); 0 at the target."""
    distance = rotations.norm(target - pursuer, axis=1)
    return shaping.saturated({"distance": distance / POTENTIAL_DISTANCE}, {"distance": 1.0})


def observe_scalars(
    pursuer: np.ndarray, heading: np.ndarray, target: np.ndarray, step: np.ndarray
) -> dict[str, np.ndarray]:
    """Returns target_offset (N, 3), distance (N, 1) and time_fraction (N, 1)."""
    offset = target - pursuer
    return {
        "target_offset": flight.to_heading_frame(offset, heading),
        "distance": rotations.norm(offset, axis=1, keepdims=True),
        "time_fraction": (np.asarray(step, float) / MAX_STEPS)[:, None],
    }


class Indices:
    """Model addresses the hot path uses, resolved once per model (named indexing is slow)."""

    def __init__(self, model: Any) -> None:
        model = getattr(model, "ptr", model)
        self.layout = base.SensorLayout(model)
        slices = self.layout.slices
        self.position = slices["position"]
        self.velocity = slices["linear_velocity"]
        self.orientation = slices["orientation"]
        self.gyro = slices["gyro"]
        self.pursuer_body = model.body("quadrotor").id
        self.pursuer_qpos = int(model.jnt_qposadr[model.body_jntadr[self.pursuer_body]])
        self.target_mocap = int(model.body_mocapid[model.body("target").id])
        self.target_geoms = tuple(
            int(i) for i in np.flatnonzero(model.geom_bodyid == model.body("target").id)
        )
        self.obstacle_bodies = np.array([model.body(name).id for name in arena.OBSTACLE_BODIES])
        self.follow_camera = model.camera("follow").id


class InterceptWorlds(base.Worlds):
    """N intercept worlds: obstacle layouts, target motion, pursuer controllers, episode ends.

    Every method works on all N worlds at once through base.SimArrays; the dm_control task
    runs N = 1 and the batched env N, so both step through exactly this code. An episode ends
    at the physics step where the pursuer catches the target, touches anything or leaves the
    geofence: that world is frozen there (`stepping`) for the rest of the action.

    Per world: `draws` (the episode's EpisodeDraw), `layout` (ObstacleLayout, (N, M)),
    `waypoints` (N, K, 3) and `waypoint` (N,) (the patrol and the leg being flown),
    `target_position` / `target_velocity` (N, 3), `reference` (flight.FlightReference),
    `steps` (N,) actions taken, `event` (N,) what ended the episode at a physics step (REASONS
    indices, "running" while none) and `event_time` (N,) when.
    """

    metric_names = ("steps_to_catch",)
    context_names = ("start_distance_m", "obstacle_count")

    def __init__(self, config: Config, model: Any, num_worlds: int) -> None:
        super().__init__(config, model, num_worlds)
        self.pool = arena.obstacle_pool(model)
        self.index = Indices(model)
        self.airframe = Airframe.from_model(model)
        self.timestep = float(getattr(model, "ptr", model).opt.timestep)
        self.draws: list[EpisodeDraw | None] = [None] * num_worlds
        total = len(self.pool.names)
        self.layout = ObstacleLayout(
            centre=np.tile(arena.HIDDEN_OBSTACLE, (num_worlds, total, 1)),
            yaw=np.zeros((num_worlds, total)),
            half_size=np.tile(self.pool.half_size, (num_worlds, 1, 1)),
            round=np.tile(self.pool.round, (num_worlds, 1)),
            active=np.zeros((num_worlds, total), bool),
        )
        patrol = WAYPOINTS if config.target == "waypoints" else 1
        self.waypoints = np.zeros((num_worlds, patrol, 3))
        self.waypoint = np.zeros(num_worlds, np.int64)
        self.target_position = np.zeros((num_worlds, 3))
        self.target_velocity = np.zeros((num_worlds, 3))
        self.reference = flight.FlightReference.at_rest(
            np.zeros((num_worlds, 3)), np.zeros(num_worlds)
        )
        self.steps = np.zeros(num_worlds, np.int64)
        self.event = np.full(num_worlds, _RUNNING, np.int64)
        self.event_time = np.full(num_worlds, np.nan)
        self.just_ended = np.zeros(num_worlds, bool)  # episodes the last control step ended
        # each world's detections of its last images, when the detector has a latency
        latency = config.detector_latency_steps
        self.boxes: list[collections.deque | None] = [
            collections.deque(maxlen=latency + 1) if latency else None for _ in range(num_worlds)
        ]
        self.shaper = (
            shaping.Shaping(num_worlds, config.discount, config.step_cost)
            if config.reward == "potential"
            else None
        )

    def draw_episode(self, random: Any) -> EpisodeDraw:
        """Returns one world's episode: spawns, the target's patrol and the obstacle layout."""
        return arena.draw_episode(random, self.config, self.pool)

    def dynamics_parameters(self) -> tuple:
        return fidelity.parameters()

    def sensor_channels(self) -> tuple:
        return fidelity.channels(self.config.images)

    def sensing_presets(self) -> dict:
        return fidelity.presets(self.config.images)

    def action_spec(self) -> specs.DiscreteArray:
        """Returns DiscreteArray(5): forward, left, right, up, down."""
        return specs.DiscreteArray(len(ACTION_NAMES), dtype=np.int64, name="action")

    def observation_spec(self) -> dict[str, specs.Array]:
        """Returns the observation specs (tables in the package docstring), with their bounds."""
        spec = {
            "target_offset": specs.Array((3,), np.float64, name="target_offset"),
            "distance": specs.Array((1,), np.float64, name="distance"),
            "time_fraction": specs.BoundedArray((1,), np.float64, 0.0, 1.0, name="time_fraction"),
        }
        if self.config.images == "none":
            spec["ranges"] = specs.BoundedArray((RAYS,), np.float64, 0.0, RAY_RANGE, "ranges")
            spec["vertical_clearance"] = specs.BoundedArray(
                (2,), np.float64, 0.0, RAY_RANGE, name="vertical_clearance"
            )
        else:
            size = DEPTH_SIZE if self.config.images == "depth" else WIDE_SIZE
            spec["depth"] = specs.BoundedArray(size, np.float32, 0.0, FAR, name="depth")
        if self.config.rgb:
            spec["rgb"] = specs.Array((*WIDE_SIZE, 3), np.uint8, name="rgb")
        return spec

    def reset_worlds(self, sim: base.SimArrays, ids: np.ndarray, draws: list[EpisodeDraw]) -> None:
        """Starts episodes in worlds `ids`: obstacles laid out, both drones at their spawns."""
        index, airframe = self.index, self.airframe
        self.clear(ids)
        for world in ids:
            if self.boxes[world] is not None:
                self.boxes[world].clear()
        body_pos, body_quat = sim.model_field("body_pos"), sim.model_field("body_quat")
        cam_pos = sim.model_field("cam_pos")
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
            root = index.pursuer_qpos
            sim.qpos[world, root : root + 3] = draw.pursuer_position
            sim.qpos[world, root + 3 : root + 7] = [
                np.cos(heading / 2.0),
                0.0,
                0.0,
                np.sin(heading / 2.0),
            ]
            sim.qvel[world] = 0.0
            sim.act[world, airframe.rotor_act] = airframe.hover_thrust
            sim.ctrl[world, airframe.rotors] = airframe.hover_thrust
            self.target_position[world] = draw.target_position
            self.target_velocity[world] = 0.0
            sim.mocap_pos[world, index.target_mocap] = draw.target_position
            self.waypoints[world] = draw.waypoints
            self.reference.rest(world, draw.pursuer_position, heading)
            cam_pos[world, index.follow_camera] = video.follow_camera_position(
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

    def before_control_step(self, sim: base.SimArrays, action: np.ndarray) -> None:
        """Holds every world's action (N,) for the coming control step; sets target velocities."""
        reference = self.reference
        velocity, turn_rate = flight.action_command(action, reference.heading)
        reference.command_velocity, reference.command_turn_rate = velocity, turn_rate
        config, target = self.config, self.target_position
        if config.target == "waypoints":
            self.waypoint = arena.next_waypoint(target, self.waypoints, self.waypoint)
        self.target_velocity = arena.target_command(
            config.target,
            target,
            sim.sensordata[:, self.index.position],
            self.waypoints[np.arange(self.num_worlds), self.waypoint],
            float(config.target_speed),
            self.layout,
        )
        if self.shaper is not None:
            self.shaper.start(potential(sim.sensordata[:, self.index.position], target))

    def before_physics_step(self, sim: base.SimArrays) -> None:
        """Advances references and targets one physics step; sets the rotor thrusts.

        Frozen worlds keep theirs (they are not stepped).
        """
        live = self.stepping()
        if not live.any():
            return
        where = None if live.all() else live
        dt = self.timestep
        flight.advance_reference(self.reference, dt, where)
        step = self.target_velocity * dt
        if where is None:
            self.target_position += step
        else:
            self.target_position[where] += step[where]
        index = self.index
        sim.mocap_pos[:, index.target_mocap] = self.target_position
        sensors = sim.sensordata
        sim.ctrl[:, self.airframe.rotors] = flight.rotor_thrusts(
            sensors[:, index.position],
            sensors[:, index.velocity],
            sensors[:, index.orientation],
            sensors[:, index.gyro],
            self.reference,
            self.airframe,
        )

    def after_physics_step(
        self, sim: base.SimArrays, before: np.ndarray, time_before: np.ndarray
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

    def after_control_step(self, sim: base.SimArrays) -> None:
        """Counts the action and ends the episodes an event ended during it."""
        running = self.running()
        self.steps[running] += 1
        ended = running & (self.event != _RUNNING)
        self.reason[ended] = self.event[ended]
        caught = ended & (self.event == _CAUGHT)
        self.values["steps_to_catch"][caught] = self.steps[caught]
        self.just_ended = ended
        if self.shaper is not None:
            phi = potential(sim.sensordata[:, self.index.position], self.target_position)
            self.shaper.finish(phi, self.running(), running)

    def observe(self, sim: base.SimArrays) -> dict[str, np.ndarray]:
        """Returns every world's observation arrays (tables in the package docstring)."""
        return self.observe_worlds(sim, np.arange(self.num_worlds))

    def observe_worlds(self, sim: base.SimArrays, ids: np.ndarray) -> dict[str, np.ndarray]:
        """Returns the observation arrays of worlds `ids` only, {name: (len(ids), ...)}.

        Images and range rays are computed world by world from `sim.world(i)`, rendered with
        `sim.renderer`; world i's detector noise draws from `randoms[i]`.
        """
        index, config = self.index, self.config
        sensors = sim.sensordata[ids]
        pursuer = sensors[:, index.position]
        heading = rotations.yaw(sensors[:, index.orientation])
        target = self.target_position[ids]
        arrays = observe_scalars(pursuer, heading, target, self.steps[ids])
        if config.images == "none":
            directions = sensing.ray_directions(heading)
            ranges = np.stack(
                [
                    sensing.obstacle_ranges(
                        *sim.world(i), pursuer[j], directions[j], index.pursuer_body
                    )
                    for j, i in enumerate(ids)
                ]
            )
            arrays.update(sensing.observe_ranges(ranges, pursuer, heading))
        if config.images != "none" or config.rgb:
            images = [
                sensing.render_images(
                    sim.renderer,
                    *sim.world(i),
                    config,
                    pursuer[j],
                    target[j],
                    index.target_geoms,
                    self.randoms[i],
                    self.boxes[i],
                )
                for j, i in enumerate(ids)
            ]
            arrays.update({key: np.stack([image[key] for image in images]) for key in images[0]})
        return arrays

    def reward(self, sim: base.SimArrays) -> np.ndarray:
        """Returns every world's reward (N,) for the action just classified.

        The terminal bonus or penalty is paid only in the step that ended the episode.
        """
        reason = np.where(self.just_ended, self.reason, _RUNNING)
        if self.shaper is not None:
            return shaping.terminal_reward(reason) + self.shaper.terms
        return reward(reason, self.steps)

"""Classical baselines, one per task: PID landing controllers and scripted pilots.

A baseline is a policy (see mjland.policies): `reset(env, seed)` at each episode start, then
`__call__(observation) -> action`. Baselines may read privileged state through the env.
"""

from __future__ import annotations

import heapq
import math
from typing import Any

import numpy as np

_GRAVITY = 9.81  # (m/s^2)


class _DeckTrackingPID:
    """What both quadrotor PIDs share: the vehicle's parameters and the deck's heave acceleration.

    The acceleration is the heave rate differentiated step to step and low-passed, fed forward
    so the vehicle moves with the deck. Privileged: mass and rotor limit read from the model.
    """

    _DECK_FILTER = 0.2  # (-) low-pass weight of the differentiated deck acceleration per step

    def __init__(self) -> None:
        self._mass, self._max_thrust, self._dt = 1.325, 13.0, 0.02
        self.reset(None, 0)

    def reset(self, env: Any, seed: int | None) -> None:
        """Reads the vehicle's parameters from the env and clears the controller's state."""
        if env is not None:
            physics = env.physics
            self._mass = float(physics.named.model.body_subtreemass["quadrotor"])
            self._max_thrust = float(physics.named.model.actuator_ctrlrange["thrust_front_left"][1])
            self._dt = float(env.control_timestep())
        self._previous_deck_rate: float | None = None
        self._deck_acceleration = 0.0

    def _track_deck(self, deck_rate: float) -> float:
        """Returns the filtered deck heave acceleration (m/s^2) after this step's heave rate."""
        if self._previous_deck_rate is not None:
            raw = (deck_rate - self._previous_deck_rate) / self._dt
            self._deck_acceleration += self._DECK_FILTER * (raw - self._deck_acceleration)
        self._previous_deck_rate = deck_rate
        return self._deck_acceleration


class VerticalLandingPID(_DeckTrackingPID):
    """Deck-tracking PID descent for ship_landing/vertical.

    Outer loop: a descent-rate schedule relative to the deck, fast high up and slowing to a
    gentle touchdown (0.35 m/s plus 0.3 /s per metre of clearance, capped at 3 m/s).
    Inner loop: PID on the relative vertical velocity, with the deck's heave acceleration
    (differentiated from its heave rate) and gravity fed forward through the vehicle's mass
    (privileged: read from the model).
    """

    name = "pid"
    _TOUCHDOWN_RATE = 0.35  # (m/s) descent rate relative to the deck at zero clearance
    _RATE_PER_METRE = 0.3  # (1/s) extra descent rate per metre of clearance
    _MAX_RATE = 3.0  # (m/s) fastest commanded descent
    _KP = 4.0  # (1/s) acceleration per m/s of velocity error
    _KI = 1.0  # (1/s^2)
    _KD = 0.05  # (-)
    _ROTORS = 4

    def reset(self, env: Any, seed: int | None) -> None:
        """Reads the vehicle's parameters from the env and clears the controller's state."""
        super().reset(env, seed)
        self._integral = 0.0
        self._previous_error: float | None = None

    def __call__(self, observation: dict) -> np.ndarray:
        height = max(float(observation["relative_height"][0]), 0.0)
        velocity = float(observation["relative_velocity"][0])
        deck_acceleration = self._track_deck(float(observation["deck_heave"][1]))
        target = -min(self._TOUCHDOWN_RATE + self._RATE_PER_METRE * height, self._MAX_RATE)
        error = target - velocity
        self._integral = float(np.clip(self._integral + error * self._dt, -2.0, 2.0))
        derivative = (
            0.0 if self._previous_error is None else (error - self._previous_error) / self._dt
        )
        self._previous_error = error
        acceleration = (
            self._KP * error + self._KI * self._integral + self._KD * derivative
        ) + deck_acceleration
        thrust = self._mass * (_GRAVITY + acceleration) / self._ROTORS
        collective = 2.0 * thrust / self._max_thrust - 1.0
        return np.array([np.clip(collective, -1.0, 1.0)])


class FullLandingPID(_DeckTrackingPID):
    """Cascaded PID landing for ship_landing/full, over the task's body-rate loop.

    Position -> velocity -> acceleration loops (with integrators that absorb the mean wind)
    track the deck centre horizontally and the deck's heave vertically; the acceleration
    demand becomes a thrust vector, hence a roll/pitch attitude (yaw held at the ship's
    heading), and attitude errors become the rate commands. The descent follows the same
    schedule as VerticalLandingPID, but waits at 3 m while the vehicle is more than 0.6 m off
    the deck centre, and at 1.2 m while the deck is tilted more than 4 deg, so it touches
    down on a deck close to level. Privileged: the vehicle's mass.
    """

    name = "pid"
    _GEAR_DEPTH = 0.115  # (m) centre of mass to the bottom of the feet
    _TOUCHDOWN_RATE = 0.35  # (m/s) descent relative to the deck at zero clearance
    _RATE_PER_METRE = 0.3  # (1/s)
    _MAX_RATE = 2.5  # (m/s)
    _HOLD_HEIGHT = 3.0  # (m) clearance held until the vehicle is over the deck centre
    _OVER_DECK = 0.6  # (m) horizontal error below which the descent continues
    _WAIT_HEIGHT = 1.2  # (m) clearance held while the deck is tilted
    _LEVEL_DECK = np.radians(4.0)  # (rad) deck tilt below which the final descent goes
    _KP_XY = 0.8  # (1/s) velocity demand per metre of horizontal error
    _MAX_VXY = 2.0  # (m/s)
    _KV_XY = 2.5  # (1/s) acceleration per m/s of velocity error
    _KI_XY = 0.6  # (1/s^2)
    _KV_Z = 4.0  # (1/s)
    _KI_Z = 1.0  # (1/s^2)
    _KP_HOLD = 1.0  # (1/s) climb rate per metre below a hold height
    _KP_ATTITUDE = 6.0  # (1/s) rate command per radian of attitude error
    _KP_YAW = 2.0  # (1/s)
    _MAX_TILT = np.radians(25.0)  # (rad)
    _MAX_RATES = np.array([3.0, 3.0, 1.5])  # (rad/s) the task's rate command at +-1

    def reset(self, env: Any, seed: int | None) -> None:
        """Reads the vehicle's parameters from the env and clears the integrators."""
        super().reset(env, seed)
        self._integral = np.zeros(3)

    def _vertical_target(self, clearance: float, offset: float, deck_tilt: float) -> float:
        descent = -min(self._TOUCHDOWN_RATE + self._RATE_PER_METRE * clearance, self._MAX_RATE)
        if offset > self._OVER_DECK and clearance < self._HOLD_HEIGHT:
            return max(descent, self._KP_HOLD * (self._HOLD_HEIGHT - clearance))
        if deck_tilt > self._LEVEL_DECK and clearance < self._WAIT_HEIGHT:
            return max(descent, self._KP_HOLD * (self._WAIT_HEIGHT - clearance))
        return descent

    def __call__(self, observation: dict) -> np.ndarray:
        position = np.asarray(observation["relative_position"], float)
        velocity = np.asarray(observation["relative_velocity"], float)
        roll, pitch, yaw = np.asarray(observation["attitude"], float)
        deck_roll, deck_pitch = np.asarray(observation["deck_attitude"], float)
        deck_acceleration = self._track_deck(float(observation["deck_heave"][1]))

        offset = float(np.hypot(position[0], position[1]))
        clearance = max(float(position[2]) - self._GEAR_DEPTH, 0.0)
        deck_tilt = float(np.hypot(deck_roll, deck_pitch))
        target = np.zeros(3)
        target[:2] = np.clip(-self._KP_XY * position[:2], -self._MAX_VXY, self._MAX_VXY)
        target[2] = self._vertical_target(clearance, offset, deck_tilt)
        error = target - velocity
        self._integral = np.clip(self._integral + error * self._dt, -3.0, 3.0)
        gains = np.array([self._KV_XY, self._KV_XY, self._KV_Z])
        integral_gains = np.array([self._KI_XY, self._KI_XY, self._KI_Z])
        acceleration = gains * error + integral_gains * self._integral
        acceleration[2] += deck_acceleration

        # Thrust direction -> roll/pitch in the yaw-aligned frame (Z-Y-X Euler angles).
        force = self._mass * (acceleration + np.array([0.0, 0.0, _GRAVITY]))
        force[2] = max(force[2], 0.2 * self._mass * _GRAVITY)
        cos_yaw, sin_yaw = np.cos(yaw), np.sin(yaw)
        forward = cos_yaw * force[0] + sin_yaw * force[1]
        left = -sin_yaw * force[0] + cos_yaw * force[1]
        roll_target = np.clip(
            np.arcsin(np.clip(-left / np.linalg.norm(force), -1, 1)),
            -self._MAX_TILT,
            self._MAX_TILT,
        )
        pitch_target = np.clip(np.arctan2(forward, force[2]), -self._MAX_TILT, self._MAX_TILT)
        rates = np.array(
            [
                self._KP_ATTITUDE * (roll_target - roll),
                self._KP_ATTITUDE * (pitch_target - pitch),
                -self._KP_YAW * yaw,
            ]
        )
        tilt = max(np.cos(roll) * np.cos(pitch), 0.5)
        thrust = force[2] / tilt / 4.0
        action = np.concatenate([[2.0 * thrust / self._max_thrust - 1.0], rates / self._MAX_RATES])
        return np.clip(action, -1.0, 1.0)


class _RocketGuidance:
    """Guidance shared by the rocket pilots: where to go, how fast to descend, how to lean.

    Lateral: a PD on the pad's state predicted `_LEAD` seconds ahead with its reversals at the
    track ends (privileged: the track length), moved back by the lead along the predicted
    velocity, so a steadily moving pad is tracked without offset and a reversal is met early;
    drag and wind are fed forward (privileged). Vertical: a descent-rate schedule, 0.5 m/s at
    touchdown plus 0.4 /s per metre of altitude (at most 4 m/s, and no faster than half the
    spare thrust can stop in the altitude left), that holds 1.5 m instead while the rocket is
    not yet over the pad, matched to its speed and upright.
    """

    name = "scripted"
    _LEAD = 0.6  # (s) how far ahead the pad's motion is anticipated
    _KP_X = 0.8  # (1/s^2) lateral acceleration per metre of position error
    _KD_X = 1.6  # (1/s) lateral acceleration per m/s of velocity error (critically damped)
    _MAX_LEAN = np.radians(12.0)  # (rad) largest commanded tilt
    _TOUCHDOWN_RATE = 0.5  # (m/s) descent rate at zero altitude
    _RATE_PER_METRE = 0.4  # (1/s) extra descent rate per metre of altitude
    _MAX_RATE = 4.0  # (m/s) fastest commanded descent
    _HOLD_ALTITUDE = 1.5  # (m) where the descent waits until the rocket is over the pad
    _HOLD_GAIN = 1.0  # (1/s) climb or descent rate per metre from the hold altitude
    _HOLD_BAND = 1.0  # (m) above the hold altitude the wait starts to apply
    _ALIGNED_ERROR = 0.25  # (m) over the pad: horizontal distance to its centre
    _ALIGNED_SPEED = 0.3  # (m/s) over the pad: horizontal speed relative to it
    _ALIGNED_TILT = np.radians(4.0)  # (rad) over the pad: tilt
    _KV_Z = 3.0  # (1/s) vertical acceleration per m/s of descent-rate error
    _BRAKING_SHARE = 0.5  # (-) share of the spare thrust the descent may need to stop in time
    _MIN_LIFT = 0.2  # (-) least vertical acceleration, as a fraction of g, the lean keeps

    def __init__(self) -> None:
        self._mass, self._gravity, self._max_thrust = 1.5, 9.8, 30.0
        self._drag, self._wind, self._track_end = 0.15, np.zeros(2), 5.0
        self._lever, self._inertia = 0.4, np.array([0.12, 0.12, 0.004])
        self._gimbal_limit, self._rcs_torque, self._roll_torque = np.radians(15.0), 0.42, 0.024
        self.reset(None, 0)

    def reset(self, env: Any, seed: int | None) -> None:
        """Reads the rocket's parameters from the env (privileged) and clears the state."""
        if env is None:
            return
        physics = env.physics
        self._mass, self._gravity = physics.rocket_mass(), physics.gravity()
        self._max_thrust = physics.max_thrust()
        self._drag, self._wind = physics.drag_coefficient(), physics.wind()
        self._track_end = physics.track_end()
        self._lever, self._inertia = physics.gimbal_lever(), physics.rocket_inertia()
        self._gimbal_limit = physics.gimbal_limit()
        self._rcs_torque = physics.rcs_thrust() * physics.rcs_lever()
        self._roll_torque = physics.roll_torque()

    def _pad_target(self, pad_x: float, pad_v: float) -> tuple[float, float]:
        """Returns the pad (position, velocity) to track, anticipating reversals."""
        end = self._track_end
        phase = (pad_x + pad_v * self._LEAD + end) % (4.0 * end)
        if phase <= 2.0 * end:
            position, velocity = phase - end, pad_v
        else:
            position, velocity = 3.0 * end - phase, -pad_v
        return position - velocity * self._LEAD, velocity

    def _guidance(
        self, position: np.ndarray, velocity: np.ndarray, tilt: float, pad: np.ndarray
    ) -> tuple[np.ndarray, float]:
        """Returns the desired horizontal (2,) and vertical accelerations in m/s^2.

        position: x, y, altitude (m); velocity (3,) m/s; tilt (rad); pad: x_t, v_t.
        """
        pad_position, pad_velocity = np.array([pad[0], 0.0]), np.array([pad[1], 0.0])
        target_x, target_v = self._pad_target(float(pad[0]), float(pad[1]))
        drag = self._drag * (velocity[:2] - self._wind) / self._mass
        horizontal = (
            self._KP_X * (np.array([target_x, 0.0]) - position[:2])
            + self._KD_X * (np.array([target_v, 0.0]) - velocity[:2])
            + drag
        )
        aligned = (
            np.linalg.norm(position[:2] - pad_position) < self._ALIGNED_ERROR
            and np.linalg.norm(velocity[:2] - pad_velocity) < self._ALIGNED_SPEED
            and tilt < self._ALIGNED_TILT
        )
        altitude = max(float(position[2]), 0.0)
        braking = max(self._max_thrust / self._mass - self._gravity, 0.0) * self._BRAKING_SHARE
        descent = -min(
            self._TOUCHDOWN_RATE + self._RATE_PER_METRE * altitude,
            self._TOUCHDOWN_RATE + np.sqrt(2.0 * braking * altitude),
            self._MAX_RATE,
        )
        if not aligned and altitude < self._HOLD_ALTITUDE + self._HOLD_BAND:
            descent = max(descent, self._HOLD_GAIN * (self._HOLD_ALTITUDE - altitude))
        vertical = self._KV_Z * (descent - velocity[2]) + self._drag * velocity[2] / self._mass
        return horizontal, vertical

    def _lean(self, horizontal: np.ndarray, vertical: float) -> np.ndarray:
        """Returns the desired body axis (3,) in world axes, tilted at most `_MAX_LEAN`."""
        lift = max(self._gravity + vertical, self._MIN_LIFT * self._gravity)
        limit = lift * np.tan(self._MAX_LEAN)
        norm = float(np.linalg.norm(horizontal))
        if norm > limit:
            horizontal = horizontal * limit / norm
        axis = np.array([horizontal[0], horizontal[1], lift])
        return axis / np.linalg.norm(axis)

    def _thrust(self, vertical: float, cos_tilt: float) -> float:
        """Returns the main thrust in N for a vertical acceleration at the current tilt."""
        thrust = self._mass * (self._gravity + vertical) / max(cos_tilt, 0.5)
        return float(np.clip(thrust, 0.05 * self._max_thrust, self._max_thrust))

    def _gimbal(self, acceleration: np.ndarray, inertia: np.ndarray, thrust: float) -> np.ndarray:
        """Returns gimbal actions in [-1, 1] for angular accelerations about body x/y.

        A positive gimbal angle pushes the tail along +x (+y axis) or -y (+x axis): a
        torque of -lever * thrust * sin(angle) about that axis.
        """
        sine = np.clip(-acceleration * inertia / (self._lever * thrust), -1.0, 1.0)
        return np.clip(np.arcsin(sine) / self._gimbal_limit, -1.0, 1.0)

    def _planar(self, observation: dict) -> tuple[float, float, float, float]:
        """Returns (theta, omega, theta target, vertical acceleration) of a planar task."""
        x, y, vx, vy, theta, omega = (float(v) for v in observation["rocket"])
        horizontal, vertical = self._guidance(
            np.array([x, 0.0, y]), np.array([vx, 0.0, vy]), abs(theta), observation["pad"]
        )
        axis = self._lean(horizontal, vertical)
        return theta, omega, float(np.arctan2(axis[0], axis[2])), vertical


class RocketDiscretePilot(_RocketGuidance):
    """Bang-bang pilot for rocket/discrete, using only its four actions.

    The guidance's continuous demands, the main engine's throttle fraction and the RCS pitch
    acceleration that leans the rocket (a PD on pitch), become one action per step by
    sigma-delta modulation: each demand accumulates as credit in pulses, and a step fires the
    thruster with the most credit once it holds half a pulse; a whole pulse of RCS credit
    pre-empts the main engine, since a rocket that loses its attitude cannot land at all.
    """

    _KP_THETA = 16.0  # (1/s^2) pitch acceleration per radian of pitch error
    _KD_THETA = 8.0  # (1/s) pitch acceleration per rad/s (critically damped)
    _CREDIT_LIMIT = 2.0  # (pulses) bound of the accumulators, against wind-up
    _RCS_PRIORITY = 1.0  # (pulses) RCS credit that pre-empts the main engine (attitude first)

    def reset(self, env: Any, seed: int | None) -> None:
        super().reset(env, seed)
        self._main_credit = 0.0
        self._rcs_credit = 0.0

    def __call__(self, observation: dict) -> np.ndarray:
        theta, omega, target, vertical = self._planar(observation)
        acceleration = self._KP_THETA * (target - theta) - self._KD_THETA * omega
        pulses = acceleration * self._inertia[1] / self._rcs_torque
        throttle = self._thrust(vertical, np.cos(theta)) / self._max_thrust
        limit = self._CREDIT_LIMIT
        self._main_credit = float(np.clip(self._main_credit + throttle, -limit, limit))
        self._rcs_credit = float(np.clip(self._rcs_credit + pulses, -limit, limit))
        rcs_due = abs(self._rcs_credit) >= self._RCS_PRIORITY
        if not rcs_due and self._main_credit >= max(abs(self._rcs_credit), 0.5):
            self._main_credit -= 1.0
            return np.array(3)
        if abs(self._rcs_credit) >= 0.5:
            sign = 1.0 if self._rcs_credit > 0 else -1.0
            self._rcs_credit -= sign
            return np.array(1 if sign > 0 else 2)  # left RCS turns theta up, right down
        return np.array(0)


class RocketGimbalPilot(_RocketGuidance):
    """PD pilot for rocket/gimbal: throttle follows the descent schedule, the gimbal leans."""

    _KP_THETA = 9.0  # (1/s^2) pitch acceleration per radian of pitch error
    _KD_THETA = 6.0  # (1/s) pitch acceleration per rad/s

    def __call__(self, observation: dict) -> np.ndarray:
        theta, omega, target, vertical = self._planar(observation)
        thrust = self._thrust(vertical, np.cos(theta))
        acceleration = self._KP_THETA * (target - theta) - self._KD_THETA * omega
        gimbal = self._gimbal(np.array([acceleration]), self._inertia[1:2], thrust)
        return np.array([2.0 * thrust / self._max_thrust - 1.0, gimbal[0]])


class RocketGimbal3dPilot(_RocketGuidance):
    """PD pilot for rocket/gimbal_3d: the gimbal tilts the body axis, the roll RCS damps roll."""

    _KP_TILT = 9.0  # (1/s^2) angular acceleration per radian of tilt error
    _KD_TILT = 6.0  # (1/s) angular acceleration per rad/s about body x and y
    _KD_ROLL = 5.0  # (1/s) roll acceleration per rad/s of roll rate

    def __call__(self, observation: dict) -> np.ndarray:
        position = np.asarray(observation["position"], float)
        rotation = np.asarray(observation["orientation"], float).reshape(3, 3)
        rates = np.asarray(observation["angular_velocity"], float)
        axis = rotation[:, 2]
        tilt = float(np.arccos(np.clip(axis[2], -1.0, 1.0)))
        horizontal, vertical = self._guidance(
            position, np.asarray(observation["velocity"], float), tilt, observation["pad"]
        )
        # Small-angle rotation from the body axis to the target, in body axes.
        error = rotation.T @ np.cross(axis, self._lean(horizontal, vertical))
        acceleration = self._KP_TILT * error[:2] - self._KD_TILT * rates[:2]
        thrust = self._thrust(vertical, axis[2])
        gimbal = self._gimbal(acceleration, self._inertia[:2], thrust)
        roll = -self._KD_ROLL * rates[2] * self._inertia[2] / max(self._roll_torque, 1e-9)
        throttle = 2.0 * thrust / self._max_thrust - 1.0
        return np.array([throttle, gimbal[0], gimbal[1], np.clip(roll, -1.0, 1.0)])


class InterceptPursuit:
    """Scripted pursuit for every intercept task: the fewest actions to the target (A* search).

    Privileged: reads where the inner controller's reference comes to rest and its heading,
    the target's position and velocity, the obstacles and the geofence. It searches over the five
    actions with their nominal effect (forward 2 m along the heading, left +30 deg, right
    -25 deg, up / down 1 m) for the shortest sequence whose path passes within 0.7 m of the
    aim point, keeping 0.8 m from obstacles and 0.5 m inside the geofence. The aim point leads
    a moving target by its velocity times the time to get there. It replans every action,
    except that a plan towards a still target is followed while the pursuer keeps to it. It is
    also the DQfD demonstrator.
    """

    name = "scripted"
    _GOAL_RADIUS = 0.7  # (m) the path must pass this close to the aim (the catch radius is 1 m)
    _OBSTACLE_CLEARANCE = 0.8  # (m) path to obstacle surfaces: airframe, tracking, corner cuts
    _FENCE_CLEARANCE = 0.5  # (m) path inside the geofence
    _CLOSING_SPEED = 1.5  # (m/s) assumed approach speed, for leading a moving target
    _MAX_LEAD = 5.0  # (s)
    _HEADING_STEP = math.radians(5.0)  # (rad) turns of +30 and -25 deg are 6 and -5 steps
    _TURN_STEPS = {1: 6, 2: -5}  # action -> heading steps
    _SAMPLE = 0.25  # (m) spacing of the collision checks along a move
    _MAX_EXPANSIONS = 1000  # (-) search nodes per plan
    _HEURISTIC_WEIGHT = 1.2  # (-) > 1 trades optimality for speed

    def __init__(self) -> None:
        self._env: Any = None
        self._intercept: Any = None  # mjland.tasks.intercept, imported by reset()
        self._plan: list[tuple[int, np.ndarray, float]] = []
        self._plan_aim = np.full(3, np.inf)
        self._clearance_cache: dict[tuple, np.ndarray] = {}

    def reset(self, env: Any, seed: int | None) -> None:
        """Remembers the env (its physics is read every action) and forgets the plan."""
        from mjland.tasks import intercept

        self._env, self._intercept = env, intercept
        self._plan, self._plan_aim = [], np.full(3, np.inf)
        # Obstacles stand still within an episode: (position, heading) -> which moves are clear.
        self._clearance_cache = {}

    def __call__(self, observation: dict) -> np.ndarray:
        physics = self._env.physics
        start = physics.settle_position()
        heading = physics.commanded_heading()
        target, velocity = physics.target_position(), physics.target_velocity()
        lead = min(np.linalg.norm(target - start) / self._CLOSING_SPEED, self._MAX_LEAD)
        intercept = self._intercept
        margin = self._FENCE_CLEARANCE
        aim = np.clip(
            target + velocity * lead,
            intercept.GEOFENCE_LOW + margin,
            intercept.GEOFENCE_HIGH - margin,
        )
        if (
            self._plan
            and not velocity.any()
            and np.allclose(aim, self._plan_aim, atol=1e-6)
            and np.allclose(start, self._plan[0][1], atol=0.05)
            and abs(heading - self._plan[0][2]) < 1e-6
        ):
            return np.array(self._plan.pop(0)[0])
        self._plan = self._search(start, heading, aim, self._env.task.draw.obstacles)
        self._plan_aim = aim
        return np.array(self._plan.pop(0)[0] if self._plan else 0)

    # -- Search. ------------------------------------------------------------------------------

    def _move(self, position: np.ndarray, heading: float, action: int) -> np.ndarray:
        intercept = self._intercept
        if action == 0:
            step = intercept.FORWARD_SPEED * np.array([math.cos(heading), math.sin(heading), 0.0])
        else:
            step = np.array([0.0, 0.0, intercept.CLIMB_SPEED * (1.0 if action == 3 else -1.0)])
        return position + step

    def _heuristic(self, position: np.ndarray, heading: float, aim: np.ndarray) -> float:
        """Returns a lower bound (about) on the actions left: forwards, climbs and turns."""
        intercept = self._intercept
        offset = aim - position
        horizontal = math.hypot(offset[0], offset[1])
        radius = self._GOAL_RADIUS
        forwards = max(math.ceil((horizontal - radius) / intercept.FORWARD_SPEED), 0)
        climbs = max(math.ceil((abs(offset[2]) - radius) / intercept.CLIMB_SPEED), 0)
        turns = 0
        if horizontal > radius:
            bearing = math.remainder(math.atan2(offset[1], offset[0]) - heading, math.tau)
            tolerance = math.asin(radius / horizontal)
            excess = abs(bearing) - tolerance
            if excess > 0:
                turn = intercept.TURN_LEFT if bearing > 0 else intercept.TURN_RIGHT
                turns = math.ceil(excess / turn)
        return forwards + climbs + turns

    def _clear(self, starts: np.ndarray, ends: np.ndarray, layout: Any) -> np.ndarray:
        """Returns which straight moves (K, 3) -> (K, 3) keep their clearances (K,).

        A move that starts too close to an obstacle or the geofence may still back away: it
        only has to keep what clearance it started with.
        """
        intercept = self._intercept
        count = int(math.ceil(np.linalg.norm(ends[0] - starts[0]) / self._SAMPLE))
        fractions = np.linspace(0.0, 1.0, count + 1)
        points = starts[:, None, :] + fractions[None, :, None] * (ends - starts)[:, None, :]
        obstacle = intercept.obstacle_distance(points.reshape(1, -1, 3), layout)
        obstacle = obstacle.reshape(len(starts), count + 1)
        fence = intercept.geofence_margins(points.reshape(-1, 3)).min(axis=1)
        fence = fence.reshape(len(starts), count + 1)
        need_obstacle = np.minimum(obstacle[:, :1], self._OBSTACLE_CLEARANCE) - 0.05
        need_fence = np.minimum(fence[:, :1], self._FENCE_CLEARANCE) - 0.05
        return np.all(obstacle[:, 1:] >= need_obstacle, axis=1) & np.all(
            fence[:, 1:] >= need_fence, axis=1
        )

    def _reaches(self, start: np.ndarray, end: np.ndarray, aim: np.ndarray) -> bool:
        """Returns whether the straight move start -> end passes within the goal radius."""
        segment = [e - s for s, e in zip(start, end, strict=True)]
        to_aim = [a - s for s, a in zip(start, aim, strict=True)]
        length = sum(c * c for c in segment)
        t = min(max(sum(a * b for a, b in zip(to_aim, segment, strict=True)) / length, 0.0), 1.0)
        miss = [a - t * c for a, c in zip(to_aim, segment, strict=True)]
        return math.sqrt(sum(c * c for c in miss)) <= self._GOAL_RADIUS

    def _search(
        self, start: np.ndarray, heading: float, aim: np.ndarray, layout: Any
    ) -> list[tuple[int, np.ndarray, float]]:
        """Returns [(action, command position before it, heading before it), ...] to the aim."""
        if np.linalg.norm(aim - start) <= self._GOAL_RADIUS:
            return []
        # Nodes: position, heading steps from `heading`, parent index, action from the parent.
        nodes: list[tuple[np.ndarray, int, int, int]] = [(start, 0, -1, -1)]
        frontier = [(self._heuristic(start, heading, aim), 0, 0)]  # (f, g, node)
        seen = set()
        best, best_h = 0, frontier[0][0]
        goal = None
        expansions = 0
        while frontier and goal is None and expansions < self._MAX_EXPANSIONS:
            _, cost, node = heapq.heappop(frontier)
            position, steps, _, _ = nodes[node]
            key = (*np.round(position * (4.0, 4.0, 2.0)).astype(int), steps % 72)
            if key in seen:
                continue
            seen.add(key)
            expansions += 1
            angle = heading + steps * self._HEADING_STEP
            ends = np.array([self._move(position, angle, a) for a in (0, 3, 4)])
            cache_key = (*np.round(position, 3), round(angle % math.tau, 4))
            clear = self._clearance_cache.get(cache_key)
            if clear is None:
                clear = self._clear(np.repeat(position[None], 3, axis=0), ends, layout)
                self._clearance_cache[cache_key] = clear
            children = [(a, end) for a, end, ok in zip((0, 3, 4), ends, clear, strict=True) if ok]
            children += [(a, position) for a in self._TURN_STEPS]
            for action, end in children:
                child_steps = steps + self._TURN_STEPS.get(action, 0)
                nodes.append((end, child_steps, node, action))
                child = len(nodes) - 1
                if action not in self._TURN_STEPS and self._reaches(position, end, aim):
                    goal = child
                    break
                h = self._heuristic(end, heading + child_steps * self._HEADING_STEP, aim)
                if h < best_h:
                    best, best_h = child, h
                f = cost + 1 + self._HEURISTIC_WEIGHT * h
                heapq.heappush(frontier, (f, cost + 1, child))
        node = goal if goal is not None else best
        plan = []
        while nodes[node][2] >= 0:
            _, _, parent, action = nodes[node]
            parent_position, parent_steps, _, _ = nodes[parent]
            plan.append((action, parent_position, heading + parent_steps * self._HEADING_STEP))
            node = parent
        return plan[::-1]


# (domain, task) -> the baseline's class; `pid` and `scripted` both resolve here.
BASELINES: dict[tuple[str, str], type] = {
    ("ship_landing", "vertical"): VerticalLandingPID,
    ("ship_landing", "full"): FullLandingPID,
    ("rocket", "discrete"): RocketDiscretePilot,
    ("rocket", "gimbal"): RocketGimbalPilot,
    ("rocket", "gimbal_3d"): RocketGimbal3dPilot,
    ("intercept", "depth"): InterceptPursuit,
    ("intercept", "depth_wide"): InterceptPursuit,
    ("intercept", "state"): InterceptPursuit,
    ("intercept", "random_heading"): InterceptPursuit,
}

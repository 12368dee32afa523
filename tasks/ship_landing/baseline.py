"""ship_landing: the deck-tracking PID landing controllers, one per task.

A baseline is a policy (mjland.policies): `reset(env, seed)` at each episode start, then
`__call__(observation) -> action`. The PIDs read the vehicle's mass and rotor limit from the
env's physics (privileged) once per episode.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mjland.tasks.ship_landing.config import GEAR_DEPTH
from mjland.tasks.ship_landing.worlds import MAX_RATES

_GRAVITY = 9.81  # (m/s^2)


class _DeckTrackingPID:
    """What both quadrotor PIDs share: the vehicle's parameters and the deck's heave acceleration.

    The acceleration is the heave rate differentiated step to step and low-passed, fed forward
    so the vehicle moves with the deck. Privileged: mass and rotor limit read from the model.
    """

    _DECK_FILTER = 0.2  # (-) low-pass weight of the differentiated deck acceleration per step

    def reset(self, env: Any, seed: int | None) -> None:
        """Reads the vehicle's parameters from the env and clears the controller's state."""
        airframe = env.physics.airframe()
        self._mass, self._max_thrust = airframe.mass, airframe.max_thrust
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
        clearance = max(float(position[2]) - GEAR_DEPTH, 0.0)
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
        action = np.concatenate([[2.0 * thrust / self._max_thrust - 1.0], rates / MAX_RATES])
        return np.clip(action, -1.0, 1.0)

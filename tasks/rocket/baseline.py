"""rocket: the scripted pilots, one per task, flying the vehicle from its observations.

A baseline is a policy (mjland.policies): `reset(env, seed)` at each episode start, then
`__call__(observation) -> action`. The pilots read the vehicle's parameters from the env's
physics (privileged) once per episode.
"""

from __future__ import annotations

from typing import Any

import numpy as np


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

    def reset(self, env: Any, seed: int | None) -> None:
        """Reads the rocket's parameters from the env (privileged) and clears the state."""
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

"""intercept: the pursuer's flight: held action commands, a reference model, the inner loops.

Each action is a velocity (or heading-rate) command held for one second, like AirSim's
moveByVelocity. The commanded velocity slews through an acceleration-limited reference model;
a position / velocity loop tracks the reference, an attitude loop the resulting thrust vector,
and the airframe's mixer turns the wrench into rotor thrusts, every physics step.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from mjland.sim import rotations
from mjland.sim.airframe import Airframe
from mjland.tasks.intercept.config import (
    CLIMB_SPEED,
    CONTROL_TIMESTEP,
    FORWARD_SPEED,
    TURN_LEFT,
    TURN_RIGHT,
)

# Inner controller: reference model, position/velocity loop, attitude loop.
_GRAVITY = 9.81  # (m/s^2)
_REFERENCE_ACCELERATION = np.array([3.0, 3.0, 2.0])  # (m/s^2) commands are slewed at this
_KP_POSITION = 3.0  # (1/s^2) acceleration per metre of reference error
_KV_VELOCITY = 3.5  # (1/s) acceleration per m/s of reference velocity error
_MAX_POSITION_ERROR = 1.5  # (m) per axis, so a blocked pursuer does not wind up
_MAX_TILT = np.radians(25.0)  # (rad) caps the horizontal acceleration at g tan(25 deg)
_HORIZONTAL_LIMIT = _GRAVITY * np.tan(_MAX_TILT)  # (m/s^2) that cap
_MAX_VERTICAL_ACCELERATION = 4.0  # (m/s^2)
_ATTITUDE_GAIN = np.array([250.0, 250.0, 16.0])  # (1/s^2) roll, pitch, yaw: torque / inertia
_RATE_GAIN = np.array([28.0, 28.0, 7.0])  # (1/s) per rad/s of body-rate error
_MAX_YAW_TORQUE = 0.15  # (N m) yaw gives way first, so roll, pitch and thrust keep authority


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
    return velocity, turn_rate / CONTROL_TIMESTEP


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
    airframe: Airframe,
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
    horizontal_limit = _HORIZONTAL_LIMIT
    scale = horizontal_limit / np.maximum(np.hypot(ax, ay), horizontal_limit)
    vertical = _GRAVITY + np.minimum(
        np.maximum(acceleration[:, 2], -_MAX_VERTICAL_ACCELERATION), _MAX_VERTICAL_ACCELERATION
    )
    cos, sin = np.cos(reference.heading), np.sin(reference.heading)
    roll, pitch, yaw = rotations.roll_pitch_yaw(orientation)
    # Z-Y-X angles that point the thrust along the demanded acceleration (forward tilts the
    # nose down: positive pitch; left is a negative roll).
    pitch_target = np.arctan2((cos * ax + sin * ay) * scale, vertical)
    roll_target = np.arctan2((sin * ax - cos * ay) * scale * np.cos(pitch_target), vertical)
    wrench = np.empty((len(vertical), 4))
    wrench[:, 0] = airframe.mass * vertical / (np.cos(roll) * np.cos(pitch))
    wrench[:, 1] = roll - roll_target
    wrench[:, 2] = pitch - pitch_target
    wrench[:, 3] = np.remainder(yaw - reference.heading + np.pi, 2.0 * np.pi) - np.pi
    rate_error = gyro.copy()
    rate_error[:, 2] -= reference.command_turn_rate
    wrench[:, 1:] = -airframe.inertia * (_ATTITUDE_GAIN * wrench[:, 1:] + _RATE_GAIN * rate_error)
    wrench[:, 3] = np.minimum(np.maximum(wrench[:, 3], -_MAX_YAW_TORQUE), _MAX_YAW_TORQUE)
    return airframe.thrusts_from_wrench(wrench)

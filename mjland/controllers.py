"""Classical baselines, one per task: PID landing controllers and scripted pilots.

A baseline is a policy (see mjland.policies): `reset(env, seed)` at each episode start, then
`__call__(observation) -> action`. Baselines may read privileged state through the env.
"""

from __future__ import annotations

from typing import Any

import numpy as np

_GRAVITY = 9.81  # (m/s^2)


class VerticalLandingPID:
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
    _DECK_FILTER = 0.2  # (-) low-pass weight of the differentiated deck acceleration per step

    def __init__(self) -> None:
        self._mass = 1.0
        self._rotors = 4
        self._max_thrust = 13.0
        self._dt = 0.02
        self.reset(None, 0)

    def reset(self, env: Any, seed: int | None) -> None:
        """Reads the vehicle's parameters from the env and clears the controller's state."""
        if env is not None:
            physics = env.physics
            self._mass = float(physics.named.model.body_subtreemass["quadrotor"])
            self._max_thrust = float(physics.named.model.actuator_ctrlrange["thrust_front_left"][1])
            self._dt = float(env.control_timestep())
        self._integral = 0.0
        self._previous_error: float | None = None
        self._previous_deck_rate: float | None = None
        self._deck_acceleration = 0.0

    def __call__(self, observation: dict) -> np.ndarray:
        height = max(float(observation["relative_height"][0]), 0.0)
        velocity = float(observation["relative_velocity"][0])
        deck_rate = float(observation["deck_heave"][1])
        if self._previous_deck_rate is not None:
            raw = (deck_rate - self._previous_deck_rate) / self._dt
            self._deck_acceleration += self._DECK_FILTER * (raw - self._deck_acceleration)
        self._previous_deck_rate = deck_rate

        target = -min(self._TOUCHDOWN_RATE + self._RATE_PER_METRE * height, self._MAX_RATE)
        error = target - velocity
        self._integral = float(np.clip(self._integral + error * self._dt, -2.0, 2.0))
        derivative = (
            0.0 if self._previous_error is None else (error - self._previous_error) / self._dt
        )
        self._previous_error = error
        acceleration = (
            self._KP * error + self._KI * self._integral + self._KD * derivative
        ) + self._deck_acceleration
        thrust = self._mass * (_GRAVITY + acceleration) / self._rotors
        collective = 2.0 * thrust / self._max_thrust - 1.0
        return np.array([np.clip(collective, -1.0, 1.0)])


# (domain, task) -> the baseline's class; `pid` and `scripted` both resolve here.
BASELINES: dict[tuple[str, str], type] = {
    ("ship_landing", "vertical"): VerticalLandingPID,
}

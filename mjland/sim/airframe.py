"""The quadrotor airframe (models/quadrotor), derived from a compiled model that holds it.

Both quadrotor domains fly the same vehicle: four `general` thrust actuators on sites, in the
order front-left, front-right, rear-right, rear-left, thrust along the site's +z and a yaw
reaction torque of gear[5] per newton (diagonal rotors share its sign). Everything a
controller needs, the mass, the inertia, the rotor geometry and the thrust limit, is read
from the model here, so the geometry has one source: the MJCF.

Mixing: a body wrench [total thrust, roll, pitch, yaw torque] is the rotor thrusts times

    mix = [[1, 1, 1, 1], [y_i], [-x_i], [gear_i]]      (rows over the rotors i)

with (x_i, y_i) each thrust site's position in the body frame; `unmix` is its inverse.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

ROTORS = ("thrust_front_left", "thrust_front_right", "thrust_rear_right", "thrust_rear_left")
BODY = "quadrotor"


@dataclasses.dataclass(frozen=True)
class Airframe:
    """The quadrotor as its controllers see it; `from_model` reads it off a compiled model."""

    rotors: np.ndarray  # (4,) actuator ids, in ROTORS order
    rotor_act: np.ndarray  # (4,) their activation addresses (the motors' first-order lag)
    rotor_positions: np.ndarray  # (4, 2) x, y of each thrust site in the body frame (m)
    yaw_per_newton: np.ndarray  # (4,) reaction torque per newton of thrust (m), signed
    mass: float  # (kg) the vehicle's subtree mass
    inertia: np.ndarray  # (3,) principal moments of inertia (kg m^2)
    max_thrust: float  # (N) per rotor, the actuators' control range
    hover_thrust: float  # (N) per rotor that balances the weight in the model's gravity
    unmix: np.ndarray  # (4, 4) [total thrust N, roll, pitch, yaw torque N m] -> rotor thrusts
    # The X frame's closed form (see thrusts_from_torque): each rotor's sign on the roll, pitch
    # and yaw axes (4, 3), and the levers 4 arm, 4 arm, 4 |gear| (3,).
    signs: np.ndarray = dataclasses.field(init=False, repr=False)
    levers: np.ndarray = dataclasses.field(init=False, repr=False)

    def __post_init__(self) -> None:
        arm, gear = np.abs(self.rotor_positions), np.abs(self.yaw_per_newton)
        if not (np.all(arm == arm[0, 0]) and np.all(gear == gear[0])):
            raise ValueError(
                "not an X frame (rotors at +-arm on both axes, one |gear|): rotor positions "
                f"{self.rotor_positions.tolist()}, gears {self.yaw_per_newton.tolist()}"
            )
        signs = np.stack(
            [
                np.sign(self.rotor_positions[:, 1]),
                -np.sign(self.rotor_positions[:, 0]),
                np.sign(self.yaw_per_newton),
            ],
            axis=1,
        )
        object.__setattr__(self, "signs", signs)
        object.__setattr__(self, "levers", np.array([4 * arm[0, 0], 4 * arm[0, 0], 4 * gear[0]]))

    @classmethod
    def from_model(cls, model: Any) -> Airframe:
        """Returns the airframe of the `quadrotor` body of a compiled model (or dm_control's)."""
        model = getattr(model, "ptr", model)
        rotors = np.array([model.actuator(name).id for name in ROTORS])
        positions = model.site_pos[model.actuator_trnid[rotors, 0], :2].copy()
        yaw = model.actuator_gear[rotors, 5].copy()
        body = model.body(BODY).id
        mass = float(model.body_subtreemass[body])
        mix = np.stack([np.ones(len(rotors)), positions[:, 1], -positions[:, 0], yaw])
        return cls(
            rotors=rotors,
            rotor_act=model.actuator_actadr[rotors].copy(),
            rotor_positions=positions,
            yaw_per_newton=yaw,
            mass=mass,
            inertia=model.body_inertia[body].copy(),
            max_thrust=float(model.actuator_ctrlrange[rotors[0], 1]),
            hover_thrust=float(model.body_subtreemass[body] * -model.opt.gravity[2] / len(rotors)),
            unmix=np.linalg.inv(mix),
        )

    def thrusts_from_wrench(self, wrench: np.ndarray) -> np.ndarray:
        """Returns rotor thrusts (N, 4) in N for body wrenches (N, 4), clipped to each range.

        wrench: total thrust (N), then roll, pitch and yaw torque (N m), body axes. The product
        with `unmix` is summed term by term: a matrix product's BLAS kernel (and so its
        rounding) depends on N, and each world's thrusts must not depend on how many run.
        """
        unmix = self.unmix
        thrust = wrench[:, 0:1] * unmix[:, 0]
        for k in range(1, 4):
            thrust = thrust + wrench[:, k : k + 1] * unmix[:, k]
        return np.minimum(np.maximum(thrust, 0.0), self.max_thrust)

    def thrusts_from_torque(self, collective: np.ndarray, torque: np.ndarray) -> np.ndarray:
        """Returns rotor thrusts (N, 4) in N: each rotor's share of a collective plus a torque.

        collective (N,): mean rotor thrust in N; torque (N, 3): roll, pitch, yaw in N m, body
        axes. For the X frame (every rotor `arm` from both axes), `unmix` in closed form: each
        rotor adds +-torque / (4 arm) about roll and pitch and +-torque / (4 |gear|) about yaw,
        signed by its side of each axis and its spin. Clipped to each rotor's range.
        """
        per_axis, signs = torque / self.levers, self.signs
        thrust = collective[:, None] + per_axis[:, 0:1] * signs[:, 0]
        thrust = thrust + per_axis[:, 1:2] * signs[:, 1]
        thrust = thrust + per_axis[:, 2:3] * signs[:, 2]
        return np.minimum(np.maximum(thrust, 0.0), self.max_thrust)  # np.clip's arithmetic

"""ship_landing: a quadrotor landing on a ship's heaving helideck (seed: the shipboard DDPG paper).

The deck rides on heave (and, in `full`, pitch and roll) joints whose servo references come from
a JONSWAP sea drawn per episode (`mjland.sim.waves`); the references are refreshed every physics
step. An episode ends at the first contact between the vehicle and anything: a touchdown is
"landed" when it is gentle, level and on the deck, otherwise "crashed".

The package: `config` (constants, the Config whose fields are the task kwargs, episode draws),
`worlds` (the task logic over N worlds), `physics` (the dm_control Physics and the compiled
scene) and `baseline` (the deck-tracking PIDs). Each task below is one `Variant` declaration.

Task `vertical` (the paper's setup: the vehicle moves along z only)

Action (1,), in [-1, 1]:

| index | name | meaning |
|---|---|---|
| 0 | collective | thrust of each rotor, 0 N at -1 to 13 N at +1 (hover about -0.5) |

Observation:

| key | shape | unit | meaning |
|---|---|---|---|
| relative_height | (1,) | m | gear clearance above the deck, from the LiDAR altimeter |
| relative_velocity | (1,) | m/s | vehicle vertical velocity minus the deck's |
| acceleration | (1,) | m/s^2 | accelerometer, body z (specific force) |
| deck_heave | (2,) | m, m/s | deck heave position (from its mean) and heave rate |
| rotor_thrust | (1,) | - | mean rotor thrust / 13 N (the motors lag their command) |

Task `full` (6-DoF vehicle, deck heaving, pitching and rolling, wind with gusts)

Action (4,), in [-1, 1], through an inner body-rate loop run every physics step:

| index | name | meaning |
|---|---|---|
| 0 | collective | mean rotor thrust, 0 N at -1 to 13 N at +1 (hover about -0.5) |
| 1 | roll_rate | body roll rate command, +-3 rad/s (about body +x: left side up) |
| 2 | pitch_rate | body pitch rate command, +-3 rad/s (about body +y: nose down) |
| 3 | yaw_rate | body yaw rate command, +-1.5 rad/s (positive: counter-clockwise seen from above) |

Rate loop: torque = inertia x gain x (command - gyro), gains 15 /s (roll, pitch) and 8 /s
(yaw), mixed onto the four rotors with the X-frame geometry and clipped to 0-13 N per rotor.
With the 0.03 s motor lag a roll/pitch step rises (10-90 %) in 0.08 s with about 4 %
overshoot and yaw in 0.2 s without overshoot (tests/test_ship_landing.py checks 0.2 s and
15 %). The loop is proportional only: aerodynamic moments at large tilt and speed (MuJoCo's
ellipsoid fluid model) leave a tracking error that grows beyond about 45 deg of bank.

Observation (a GNSS/INS + LiDAR pilot's view; deck state from the ship's motion sensor):

| key | shape | unit | meaning |
|---|---|---|---|
| relative_position | (3,) | m | vehicle centre of mass minus deck centre, world axes (ENU) |
| relative_velocity | (3,) | m/s | vehicle velocity minus the deck point's under it, world axes |
| relative_height | (1,) | m | gear clearance from the altimeter (over the sea when off the deck) |
| attitude | (3,) | rad | vehicle roll, pitch, yaw (Z-Y-X Euler angles) |
| angular_velocity | (3,) | rad/s | gyro, body axes |
| acceleration | (3,) | m/s^2 | accelerometer, body axes (specific force) |
| deck_attitude | (2,) | rad | deck roll, pitch |
| deck_heave | (2,) | m, m/s | deck heave position and rate |
| rotor_thrust | (4,) | - | each rotor's thrust / 13 N (front-left, then clockwise from above) |

Task `vision` (the `full` task without the relative fix: GPS-denied, the shipboard paper's
motivation)

Action: as `full`. Observation: the onboard sensors of `full` (relative_height from the
altimeter, attitude, angular_velocity, acceleration, rotor_thrust) and the belly camera
(straight down, 90 deg field of view), a new frame every 0.1 s (a 10 Hz camera; the steps
between hold the last frame):

| key | shape | unit | meaning |
|---|---|---|---|
| depth | (64, 64) | m, float32 | z-depth clipped at 40 m; the own legs read under 0.15 m |
| rgb | (64, 64, 3) | uint8 | colour image of the same camera |

There is no relative position or velocity, and no ship telemetry (deck attitude, heave).
Baseline: `VisionLandingPID` (tasks/ship_landing/baseline.py), a classical pipeline: the
deck found in the depth image from the ship's layout and the helideck's touchdown ring in the
colour image, fed to the `full` task's PID. Teacher (`--policy teacher`, privileged, not a
baseline): `TeacherLandingPID`, the `full` task's PID on the true relative state read from
the physics within the baseline's gentler limits, which DAgger recipes imitate.

Wind (`full`, `vision`): a mean of `wind` m/s (None: uniform 0-6 m/s per episode) from a uniform
direction plus Dryden gusts (mjland.sim.wind), applied through MuJoCo's fluid model every physics
step, and in the lee of the hangar the airwake (`airwake`, on by default): the free stream's
speed deficit, downdraft and stronger turbulence behind a bluff body (mjland.sim.airwake,
docs/fidelity.md), moving with the ship, evaluated at the vehicle every 0.02 s, its turbulence
the gusts scaled by the wake's intensity. Start: 15 m above the mean deck, up to 5 m
horizontal offset (uniform over the disc), yaw within +-0.25 rad.
"""

from __future__ import annotations

from mjland.tasks import declarations
from mjland.tasks.ship_landing import baseline
from mjland.tasks.ship_landing.config import CONTROL_TIMESTEP, TIME_LIMIT, Config
from mjland.tasks.ship_landing.physics import Physics, compiled_model
from mjland.tasks.ship_landing.worlds import ShipLandingWorlds

DOMAIN = declarations.Domain(
    name="ship_landing",
    config=Config,
    worlds=ShipLandingWorlds,
    physics=Physics,
    compile_model=compiled_model,
    control_timestep=CONTROL_TIMESTEP,
    time_limit=TIME_LIMIT,
    trajectory=("relative_height", 0),
    # Each WMO sea state alone (the default draws one per episode), and for the tasks with
    # wind: still air, steady mean winds and winds with gusts.
    conditions={
        **{f"sea_state_{code}": {"sea_state": code} for code in range(10)},
        "calm_air": {"wind": 0.0, "gusts": False},
        "wind_3": {"wind": 3.0},
        "wind_6": {"wind": 6.0},
        "wind_6_steady": {"wind": 6.0, "gusts": False},
        "no_airwake": {"airwake": False},
        **declarations.FIDELITY_CONDITIONS,
    },
    # Random actions end an episode within seconds, inside the deck motion's 5 s start-up
    # ramp, so they see a quarter of the deck's spread: these are its spreads over 100 PID
    # landings of `full` (sea states drawn 0-6; docs/training/index.md).
    input_spreads={"deck_attitude": (0.04, 0.02), "deck_heave": (0.5, 0.4)},
)
DOMAIN.add(
    declarations.Variant(
        "vertical",
        Config(),
        baseline.VerticalLandingPID,
        "the vehicle descends along z onto a heaving deck (the shipboard DDPG paper's setup)",
        exclude=("wind", "gusts", "airwake"),
        target={
            "success_rate": 0.98,
            "of_baseline": {"time_to_land_s": 0.8},
            "p95_at_most": {"touchdown_vz_rel_mps": 0.8},
        },
    )
)
DOMAIN.add(
    declarations.Variant(
        "full",
        Config(deck_axes=(1.0, 1.0, 1.0), free_flight=True),
        baseline.FullLandingPID,
        "6-DoF flight on rate commands onto a heaving, pitching and rolling deck, in wind",
        target={"success_rate": 0.90},
    )
)
DOMAIN.add(
    declarations.Variant(
        "vision",
        Config(deck_axes=(1.0, 1.0, 1.0), free_flight=True, vision=True),
        baseline.VisionLandingPID,
        "the full task seen through a downward depth camera and the IMU: no relative fix",
        images=True,
        teacher=baseline.TeacherLandingPID,
    )
)
SUITE = DOMAIN.suite

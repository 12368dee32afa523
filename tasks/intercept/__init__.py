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
which mjland orders up (3), down (4).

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
detector errors: `miss_rate`, `box_jitter`, `false_detection_rate` and a box
`detector_latency_steps` images late), filled with 20 m, with dart-board rings at 0 m
(the paper's white box and black circles). When the pursuer is within 1 m of a geofence
limit, that face is drawn into the images as a grid (at its true depth), thicker as the
pursuer gets closer. Range rays see obstacles, walls, the target and the geofence.

Rewards: -1 per action for actions 1-50, -2 for 51-100, -3 for 101-150, -4 for 151-200; +100
on the action that catches the target; -100 on a collision or a geofence exit.

Gymnasium (`mjland/InterceptDepth-v0`, ...): actions are Discrete(5); depth becomes
Box(0, 20, (H, W), float32) in metres, rgb Box(0, 255, (144, 256, 3), uint8), the other keys
float Boxes. Each env's Physics owns its renderers (one per image size, created on first use)
and closes them in `physics.free()`, which `env.close()` calls; only the images a task observes
are rendered.

The package: `config` (shared constants and the Config whose fields are the task kwargs),
`arena` (obstacles, geofence, target motion, episode draws), `flight` (held commands and the
inner controller), `detector` and `sensing` (images, overlays, range rays), `worlds` (episode
ends, rewards, observations and InterceptWorlds over N worlds), `video` (video frames),
`physics` (Physics, Task, the compiled scene) and `baseline` (the scripted A* pursuit). Each
task below is one `Variant` declaration. Images and range rays are computed world by world
from that world's MjModel and MjData; the batched env owns one renderer per image size for
all its worlds and closes them in `close()`.
"""

from __future__ import annotations

from mjland.tasks import declarations
from mjland.tasks.intercept import baseline
from mjland.tasks.intercept.config import CONTROL_TIMESTEP, TIME_LIMIT, Config
from mjland.tasks.intercept.physics import InterceptTask, Physics, compiled_model
from mjland.tasks.intercept.worlds import InterceptWorlds

# tasks without the detection box have no detector
_NO_DETECTOR = ("miss_rate", "box_jitter", "false_detection_rate", "detector_latency_steps")

DOMAIN = declarations.Domain(
    name="intercept",
    config=Config,
    worlds=InterceptWorlds,
    physics=Physics,
    compile_model=compiled_model,
    control_timestep=CONTROL_TIMESTEP,
    time_limit=TIME_LIMIT,
    trajectory=("distance", 0),
    video_camera="follow",
    task=InterceptTask,
    # The target's other modes, the paper's teleport spawn and 10 m start, an empty arena.
    conditions={
        "waypoints": {"target": "waypoints"},
        "evade": {"target": "evade"},
        "teleport": {"spawn": "teleport"},
        "distance_10": {"target_distance": 10.0},
        "no_obstacles": {"obstacles": 0},
        # an imperfect detector (the tasks with the detection box): misses, loose boxes,
        # false detections and a box one image late
        "detector_degraded": {
            "miss_rate": 0.1,
            "box_jitter": 0.1,
            "false_detection_rate": 0.05,
            "detector_latency_steps": 1,
        },
        **declarations.FIDELITY_CONDITIONS,
    },
)
DOMAIN.add(
    declarations.Variant(
        "depth",
        Config(images="depth"),
        baseline.InterceptPursuit,
        "84x84 depth with the target's detection box, plus scalars (the paper's detection task)",
        target={"success_rate": 0.85},
        images=True,
    )
)
DOMAIN.add(
    declarations.Variant(
        "depth_wide",
        Config(images="wide"),
        baseline.InterceptPursuit,
        "256x144 depth without detection, plus scalars (the paper's Model-1 setup)",
        exclude=_NO_DETECTOR,
        images=True,
    )
)
DOMAIN.add(
    declarations.Variant(
        "state",
        Config(images="none"),
        baseline.InterceptPursuit,
        "image-free: scalars, 8 horizontal range rays and the vertical clearance",
        exclude=(*_NO_DETECTOR, "rgb"),
        target={"success_rate": 0.95},
    )
)
DOMAIN.add(
    declarations.Variant(
        "random_heading",
        Config(images="depth", random_heading=True),
        baseline.InterceptPursuit,
        "`depth` from a uniformly drawn initial heading (the paper's Model-8)",
        target={"success_rate": 0.85},
        images=True,
    )
)
SUITE = DOMAIN.suite

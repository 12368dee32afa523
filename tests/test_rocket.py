"""rocket physics (thrust, gimbal, RCS, pad, drag), rewards, touchdown and the scripted pilots."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

import mjland
from mjland import evaluation, tasks
from mjland.tasks import base
from mjland.tasks.rocket import worlds as rocket

_G = 9.8  # (m/s^2) the scene's gravity (the paper's)
_T_MAX = 30.0  # (N) the paper's main thrust
_MASS = 1.5  # (kg) models/rocket/README.md
_ROCKET_DOFS = {"discrete": 3, "gimbal": 3, "gimbal_3d": 6}  # x, z, pitch | free joint
_FULL_THRUST = {
    "discrete": np.array(3),
    "gimbal": np.array([1.0, 0.0]),
    "gimbal_3d": np.array([1.0, 0.0, 0.0, 0.0]),
}
_IDLE = {
    "discrete": np.array(0),
    "gimbal": np.array([-1.0, 0.0]),
    "gimbal_3d": np.array([-1.0, 0.0, 0.0, 0.0]),
}


def _at_rest(task: str, **task_kwargs):
    """Returns an env at the nominal start (no jitter) with the rocket held still, upright."""
    env = mjland.load("rocket", task, {"random": 0, "init_noise": 0.0, **task_kwargs})
    env.reset()
    env.physics.data.qvel[: _ROCKET_DOFS[task]] = 0.0
    env.physics.forward()
    return env


def _vehicle_velocity(physics) -> np.ndarray:
    """Returns the velocity (3,) of the whole rocket's centre of mass (airframe + nozzle)."""
    mujoco.mj_subtreeVel(physics.model.ptr, physics.data.ptr)
    return physics.data.subtree_linvel[physics.model.body("rocket").id].copy()


def _vertical_velocity(observation) -> float:
    """Returns vz from a planar (the paper's vy) or a 3-D observation."""
    return observation["rocket"][3] if "rocket" in observation else observation["velocity"][2]


def _sensors(position, velocity, quat=(1.0, 0.0, 0.0, 0.0)):
    """Returns one world's sensor arrays for the task functions; the pad moves at +0.6 m/s."""
    arrays = {
        "position": position,
        "linear_velocity": velocity,
        "pad_position": (0.0, 0.0, 0.2),
        "pad_velocity": (0.6, 0.0, 0.0),
        "orientation": quat,
    }
    return {key: np.array([value], dtype=float) for key, value in arrays.items()}


# -- Physics. --------------------------------------------------------------------------------


@pytest.mark.parametrize("task", list(_ROCKET_DOFS))
@pytest.mark.parametrize("mass_scale, thrust_scale", [(1.0, 1.0), (1.5, 1.0), (1.0, 0.8)])
def test_full_main_thrust_accelerates_at_thrust_over_mass_minus_g(task, mass_scale, thrust_scale):
    env = _at_rest(task, mass_scale=mass_scale, thrust_scale=thrust_scale)
    steps = 5  # 0.1 s: slow enough that drag stays under 1 % of the acceleration
    for _ in range(steps):
        time_step = env.step(_FULL_THRUST[task])
    acceleration = _vertical_velocity(time_step.observation) / (steps * env.control_timestep())
    expected = _T_MAX * thrust_scale / (_MASS * mass_scale) - _G
    assert acceleration == pytest.approx(expected, rel=0.02)
    assert env.physics.rocket_mass() == pytest.approx(_MASS * mass_scale)


@pytest.mark.parametrize(
    "task, joint, lateral_axis, lateral_sign, torque_axis",
    [
        ("gimbal", "gimbal_y", 0, +1.0, "pitch"),
        ("gimbal_3d", "gimbal_y", 0, +1.0, 4),
        ("gimbal_3d", "gimbal_x", 1, -1.0, 3),
    ],
    ids=["planar", "3d_y", "3d_x"],
)
def test_gimbal_angle_gives_the_documented_force_and_torque(
    task, joint, lateral_axis, lateral_sign, torque_axis
):
    """A positive gimbal angle pushes the tail to +x (about y) or -y (about x), with a
    negative torque about that axis; thrust acts along the nozzle, |F| = T."""
    env = _at_rest(task)
    physics = env.physics
    angle = np.radians(10.0)
    physics.named.data.qpos[joint] = angle
    command = np.zeros(6)
    command[0] = 1.0  # full throttle
    command[1 if joint == "gimbal_x" else 2] = angle  # servo holds the angle
    physics.set_commands(command)
    physics.forward()
    before = _vehicle_velocity(physics)
    physics.step(1)
    acceleration = (_vehicle_velocity(physics) - before) / physics.model.opt.timestep
    assert lateral_sign * acceleration[lateral_axis] == pytest.approx(
        _T_MAX * np.sin(angle) / _MASS, rel=0.02
    )
    assert acceleration[2] == pytest.approx(_T_MAX * np.cos(angle) / _MASS - _G, rel=0.02)
    dof = physics.model.joint("pitch").dofadr[0] if torque_axis == "pitch" else torque_axis
    assert physics.data.qacc[dof] < 0.0


@pytest.mark.parametrize(
    "task, action, axis, sign",
    [
        ("discrete", np.array(1), 1, +1.0),  # left RCS: nose to +x, theta up
        ("discrete", np.array(2), 1, -1.0),  # right RCS: nose to -x, theta down
        ("gimbal_3d", np.array([-1.0, 0.0, 0.0, 1.0]), 2, +1.0),  # roll RCS: about +z
        ("gimbal_3d", np.array([-1.0, 0.0, 0.0, -1.0]), 2, -1.0),
    ],
    ids=["left", "right", "roll_positive", "roll_negative"],
)
def test_each_rcs_action_turns_the_body_the_documented_way(task, action, axis, sign):
    env = _at_rest(task)
    for _ in range(10):
        time_step = env.step(action)
    if task == "discrete":
        theta, omega = time_step.observation["rocket"][4:6]
        assert sign * omega > 0 and sign * theta > 0
    else:
        assert sign * time_step.observation["angular_velocity"][axis] > 0
        others = np.delete(time_step.observation["angular_velocity"], axis)
        assert np.all(np.abs(others) < 1e-6)


def test_rcs_thrusters_give_the_modelled_pitch_acceleration():
    env = _at_rest("discrete")
    physics = env.physics
    physics.set_commands(np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0]))
    physics.forward()
    lever, thrust = physics.rcs_lever(), physics.rcs_thrust()
    inertia = physics.rocket_inertia()[1]
    pitch = physics.model.joint("pitch").dofadr[0]
    # The nozzle adds a little inertia below the centre of mass.
    assert physics.data.qacc[pitch] == pytest.approx(thrust * lever / inertia, rel=0.1)


@pytest.mark.parametrize("pad_speed", [0.6, 1.0])
def test_pad_moves_at_its_speed_and_reverses_at_the_track_ends(pad_speed):
    env = _at_rest("discrete", pad_speed=pad_speed)
    physics = env.physics
    physics.named.data.qpos["x"] = 15.0  # out of the pad's way
    physics.forward()
    track_end = physics.track_end()
    dt = physics.model.opt.timestep
    positions, velocities = [], []
    steps = int(2.6 * 2 * track_end / pad_speed / dt)  # two and a bit end-to-end legs
    for _ in range(steps):
        physics.step(1)
        sensors = physics.sensors()
        positions.append(sensors["pad_position"][0, 0])
        velocities.append(sensors["pad_velocity"][0, 0])
    positions, velocities = np.array(positions), np.array(velocities)
    leg = slice(int(0.5 / dt), int(3.5 / dt))  # from the middle, well before an end
    speed = abs(positions[leg.stop] - positions[leg.start]) / ((leg.stop - leg.start) * dt)
    assert speed == pytest.approx(pad_speed, rel=0.01)
    assert np.max(np.abs(positions)) <= track_end + 0.05
    reversals = np.flatnonzero(np.diff(np.sign(velocities)) != 0)
    assert len(reversals) >= 2
    assert np.all(np.abs(positions[reversals]) >= track_end - 0.05)


@pytest.mark.parametrize(
    "task, velocity, wind, air",
    [
        ("gimbal", (3.0, 0.0, -2.0), 0.0, (0.0, 0.0, 0.0)),
        ("gimbal", (-1.0, 0.0, 4.0), 2.5, (2.5, 0.0, 0.0)),
        ("gimbal_3d", (2.0, -1.5, -3.0), (1.0, -2.0), (1.0, -2.0, 0.0)),
    ],
)
def test_drag_is_linear_0_15_newton_per_metre_per_second(task, velocity, wind, air):
    """The drag actuators push with -0.15 (v - wind) N; with the engine off the rocket
    accelerates at g + drag / m (implicitfast folds the drag's damping into the step, a
    0.1 % effect at 0.01 s)."""
    env = _at_rest(task, wind=wind)
    physics = env.physics
    velocity = np.array(velocity)
    if task == "gimbal_3d":
        physics.data.qvel[:3] = velocity
    else:
        physics.named.data.qvel["x"], physics.named.data.qvel["z"] = velocity[0], velocity[2]
    physics.forward()
    drag = -0.15 * (velocity - np.array(air))
    forces = physics.named.data.actuator_force
    axes = ("drag_x", "drag_y", "drag_z") if task == "gimbal_3d" else ("drag_x", "drag_z")
    expected_forces = drag if task == "gimbal_3d" else drag[[0, 2]]
    np.testing.assert_allclose([forces[name] for name in axes], expected_forces, atol=1e-12)
    before = _vehicle_velocity(physics)
    physics.step(1)
    acceleration = (_vehicle_velocity(physics) - before) / physics.model.opt.timestep
    expected = drag / _MASS + np.array([0.0, 0.0, -_G])
    np.testing.assert_allclose(acceleration, expected, rtol=2e-3, atol=1e-3)


def test_mass_scale_two_brings_thrust_to_weight_to_1_02():
    env = mjland.load("rocket", "discrete", {"random": 0, "mass_scale": 2.0})
    physics = env.physics
    ratio = physics.max_thrust() / (physics.rocket_mass() * physics.gravity())
    assert ratio == pytest.approx(1.02, abs=0.005)


# -- Observations, touchdown and rewards. ---------------------------------------------------


def test_planar_observation_is_the_papers_vector_plus_the_pad():
    env = mjland.load("rocket", "discrete", {"random": 0, "init_noise": 0.0})
    observation = env.reset().observation
    np.testing.assert_allclose(observation["rocket"], [3.0, 15.0, 0.0, -2.0, 0.0, 0.0], atol=1e-9)
    assert observation["pad"][0] == pytest.approx(0.0)
    assert abs(observation["pad"][1]) == pytest.approx(0.6)


@pytest.mark.parametrize(
    "velocity, position, quat, success",
    [
        ((0.0, 0.0, -1.1), (0.0, 0.0, 0.84), (1, 0, 0, 0), True),
        ((0.0, 0.0, -1.3), (0.0, 0.0, 0.84), (1, 0, 0, 0), False),  # too fast down
        ((1.35, 0.0, -0.5), (0.0, 0.0, 0.84), (1, 0, 0, 0), True),  # 0.75 m/s faster than pad
        ((1.45, 0.0, -0.5), (0.0, 0.0, 0.84), (1, 0, 0, 0), False),
        ((0.6, 0.0, -0.5), (0.45, 0.0, 0.84), (1, 0, 0, 0), True),
        ((0.6, 0.0, -0.5), (0.4, 0.35, 0.84), (1, 0, 0, 0), False),  # 0.53 m off in 3-D
        ((0.6, 0.0, -0.5), (0.0, 0.0, 0.84), (np.cos(0.08), 0, np.sin(0.08), 0), True),  # 9.2 deg
        ((0.6, 0.0, -0.5), (0.0, 0.0, 0.84), (np.cos(0.09), 0, np.sin(0.09), 0), False),
    ],
)
def test_touchdown_is_landed_only_within_every_limit(velocity, position, quat, success):
    metrics = rocket.touchdown_metrics(_sensors(position, velocity, quat=quat))
    assert bool(metrics["success"][0]) is success


def test_fast_impact_is_classified_from_the_approach_velocity():
    env = mjland.load("rocket", "gimbal", {"random": 0, "init_noise": 0.0})
    time_step = env.reset()
    while not time_step.last():
        time_step = env.step(_IDLE["gimbal"])
    outcome = env.task.outcome(env.physics)
    free_fall = np.sqrt(2.0**2 + 2 * _G * 15.0)  # 17.3 m/s without drag
    assert outcome["reason"] == "crashed"
    assert 0.85 * free_fall < outcome["touchdown_vz_rel_mps"] < free_fall


@pytest.mark.parametrize(
    "position, velocity, reason, expected",
    [
        # 3 m off, 15 m up, vx 0.5, vy -2: -3 - (0.15 + 1.0) - 1.5 - 0.05
        ((3.0, 0.0, 15.84), (0.5, 0.0, -2.0), "running", -3.0 - 1.15 - 1.5 - 0.05),
        # on the pad centre at touchdown: -(0.3 x 0.6 + 0.5 x 0.5) - 0.05 + 500
        ((0.0, 0.0, 0.84), (0.6, 0.0, -0.5), "landed", -0.18 - 0.25 - 0.05 + 500.0),
        ((-2.0, 0.0, 1.84), (0.0, 0.0, -8.0), "crashed", -2.0 - 4.0 - 0.1 - 0.05 - 200.0),
        ((0.0, 0.0, 31.84), (0.0, 0.0, 3.0), "out_of_bounds", -1.5 - 3.1 - 0.05 - 200.0),
        # 3-D: horizontal distance 5 m (3-4-5), horizontal speed 1.3 m/s (0.5-1.2-1.3)
        ((3.0, 4.0, 2.84), (0.5, 1.2, 0.0), "running", -5.0 - 0.39 - 0.2 - 0.05),
    ],
)
def test_shaped_reward_terms_equal_eq4_on_hand_computed_states(
    position, velocity, reason, expected
):
    sensors = _sensors(position, velocity)
    index = np.array([base.REASON_INDEX[reason]])
    assert rocket.reward("shaped", sensors, index)[0] == pytest.approx(expected)
    delta = {"landed": 500.0, "crashed": -200.0, "out_of_bounds": -200.0}.get(reason, 0.0)
    assert rocket.reward("plain", sensors, index)[0] == pytest.approx(delta)


def test_eq3_adds_the_papers_distance_speed_and_stability_terms_to_eq4():
    """Eq. 3 from the observation: theta the body axis's pitch, omega the planar body rate."""
    env = mjland.load("rocket", "discrete", {"random": 3, "reward": "eq3"})
    policy = tasks.baseline("rocket", "discrete")
    time_step = env.reset()
    policy.reset(env, 3)
    for _ in range(60):
        time_step = env.step(policy(time_step.observation))
        x, y, vx, vy, theta, omega = time_step.observation["rocket"][:6]
        extra = (
            -0.05 * (abs(x - time_step.observation["pad"][0]) + abs(y))
            - 0.1 * (abs(vx) + abs(vy))
            + 0.5 * (1.0 - (abs(theta) + abs(omega)))
        )
        assert time_step.reward == pytest.approx(_eq4(time_step.observation) + extra)


def _eq4(observation) -> float:
    x, y, vx, vy = observation["rocket"][:4]
    return -abs(x - observation["pad"][0]) - (0.3 * abs(vx) + 0.5 * abs(vy)) - 0.1 * abs(y) - 0.05


def test_shaped_reward_matches_eq4_from_the_observation():
    env = mjland.load("rocket", "discrete", {"random": 3})
    policy = tasks.baseline("rocket", "discrete")
    time_step = env.reset()
    policy.reset(env, 3)
    for _ in range(100):
        time_step = env.step(policy(time_step.observation))
        assert time_step.reward == pytest.approx(_eq4(time_step.observation))


@pytest.mark.parametrize(
    "pilot, reason, delta",
    [
        ("scripted", "landed", 500.0),
        ("idle", "crashed", -200.0),
        ("climb", "out_of_bounds", -200.0),
    ],
)
@pytest.mark.parametrize("kind", ["plain", "shaped"])
def test_terminal_bonus_or_penalty_fires_exactly_once(pilot, reason, delta, kind):
    env = mjland.load("rocket", "discrete", {"random": 1, "reward": kind})
    policy = tasks.baseline("rocket", "discrete")
    time_step = env.reset()
    policy.reset(env, 1)
    bonuses = []
    while not time_step.last():
        if pilot == "scripted":
            action = policy(time_step.observation)
        else:
            action = _IDLE["discrete"] if pilot == "idle" else _FULL_THRUST["discrete"]
        time_step = env.step(action)
        shaping = _eq4(time_step.observation) if kind == "shaped" else 0.0
        bonuses.append(time_step.reward - shaping)
    assert env.task.outcome(env.physics)["reason"] == reason
    assert time_step.discount == 0.0
    np.testing.assert_allclose(bonuses[:-1], 0.0, atol=1e-9)
    assert bonuses[-1] == pytest.approx(delta)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"reward": "dense"},
        {"init_noise": -0.1},
        {"mass_scale": 0},
        {"wind": "strong"},
        {"wind": [1, 2]},
    ],
)
def test_bad_task_kwargs_raise_a_clear_error(kwargs):
    with pytest.raises(ValueError, match="reward|init_noise|mass_scale|wind"):
        mjland.load("rocket", "gimbal", kwargs)


# -- Baselines. -------------------------------------------------------------------------------


@pytest.mark.parametrize("task", ["discrete", "gimbal", "gimbal_3d"])
def test_scripted_pilot_lands_at_least_90_percent_of_40_episodes(task):
    report = evaluation.evaluate(f"rocket/{task}", "scripted", episodes=40, seed=100)
    assert report["success_rate"] >= 0.9, report["outcomes"]

"""ship_landing physics, deck servos, touchdown classification, rewards and the PID baseline."""

from __future__ import annotations

import collections

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import mjland
from mjland import evaluation
from mjland.models import scene_path
from mjland.sim import rotations
from mjland.sim.airframe import Airframe
from mjland.tasks import base
from mjland.tasks.ship_landing import baseline, physics, worlds
from mjland.tasks.ship_landing.config import Config

_G = 9.81  # (m/s^2)
_ROTORS = ("thrust_front_left", "thrust_front_right", "thrust_rear_right", "thrust_rear_left")


@pytest.fixture
def scene():
    """The full 6-DoF scene with the deck held level, vehicle in the air, air off."""
    model = mujoco.MjModel.from_xml_path(str(scene_path("ship_landing")))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    return model, data


def _set_thrust(model, data, thrust):
    for name, value in zip(_ROTORS, thrust, strict=True):
        actuator = model.actuator(name).id
        data.ctrl[actuator] = value
        data.act[model.actuator_actadr[actuator]] = value


def _body_accelerations(model, data, thrust):
    """Returns (linear, angular) acceleration of the vehicle in world axes at level attitude."""
    _set_thrust(model, data, thrust)
    mujoco.mj_forward(model, data)
    dof = model.jnt_dofadr[model.joint("root").id]
    return data.qacc[dof : dof + 3].copy(), data.qacc[dof + 3 : dof + 6].copy()


def test_hover_thrust_balances_weight_within_one_percent(scene):
    model, data = scene
    mass = model.body("quadrotor").subtreemass[0]
    hover = mass * _G / 4
    _set_thrust(model, data, [hover] * 4)
    velocity = []
    for _ in range(100):  # 1 s
        mujoco.mj_step(model, data)
        velocity.append(data.qvel[model.jnt_dofadr[model.joint("root").id] + 2])
    mean_acceleration = velocity[-1] / 1.0
    assert abs(mean_acceleration) < 0.01 * _G
    accelerometer = data.sensor("accelerometer").data[2]
    assert accelerometer == pytest.approx(_G, rel=0.01)


def test_free_fall_matches_gravity(scene):
    model, data = scene
    model.opt.density = 0.0  # no drag
    _set_thrust(model, data, [0.0] * 4)
    for _ in range(50):  # 0.5 s
        mujoco.mj_step(model, data)
    vz = data.qvel[model.jnt_dofadr[model.joint("root").id] + 2]
    assert vz == pytest.approx(-_G * 0.5, rel=0.01)


def test_diagonal_rotors_share_a_yaw_sign():
    model = mujoco.MjModel.from_xml_path(str(scene_path("ship_landing")))
    yaw = {name: np.sign(model.actuator(name).gear[5]) for name in _ROTORS}
    assert yaw["thrust_front_left"] == yaw["thrust_rear_right"]
    assert yaw["thrust_front_right"] == yaw["thrust_rear_left"]
    assert yaw["thrust_front_left"] == -yaw["thrust_front_right"]


@pytest.mark.parametrize(
    "mix, axis",
    [((1, -1, -1, 1), 0), ((1, 1, -1, -1), 1)],  # more thrust left (roll), front (pitch)
    ids=["roll", "pitch"],
)
def test_pure_roll_or_pitch_mix_gives_no_yaw_acceleration(scene, mix, axis):
    model, data = scene
    thrust = 3.25 + 0.5 * np.array(mix)
    _, angular = _body_accelerations(model, data, thrust)
    assert abs(angular[axis]) > 1.0
    assert abs(angular[2]) < 1e-9


def test_more_thrust_on_the_clockwise_diagonal_yaws_left(scene):
    # Documented in quadrotor.xml: front-left / rear-right spin clockwise; their reaction torque
    # turns the body counter-clockwise seen from above (+yaw, ENU).
    model, data = scene
    _, angular = _body_accelerations(model, data, 3.25 + 0.5 * np.array([1, -1, 1, -1]))
    izz = model.body("quadrotor").inertia[2]
    assert angular[2] == pytest.approx(4 * 0.5 * 0.0201 / izz, rel=1e-6)
    assert abs(angular[0]) < 1e-9 and abs(angular[1]) < 1e-9


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_deck_tracks_its_reference_within_2cm_at_sea_state_6(seed):
    env = mjland.load("ship_landing", "vertical", {"random": seed, "sea_state": 6, "hs": 6.0})
    env.reset()
    physics = env.physics
    errors = []
    for _ in range(1500):  # 30 s, hovering out of the way
        env.step(np.array([-0.5]))
        reference = physics.worlds.draws[0].deck.position(physics.time())[0]  # heave
        errors.append(abs(float(physics.named.data.qpos["deck_heave"][0]) - reference))
    assert env.task.outcome(physics)["reason"] == "running"
    assert max(errors) < 0.02


def test_sea_state_6_heaves_the_deck_by_metres():
    env = mjland.load("ship_landing", "vertical", {"random": 0, "sea_state": 6})
    env.reset()
    heave = []
    for _ in range(1000):
        env.step(np.array([-0.5]))
        heave.append(float(env.physics.named.data.qpos["deck_heave"][0]))
    assert np.ptp(heave) > 1.0


def _state(**overrides):
    """A one-world sensor dict: vehicle level above the deck, everything at rest."""
    state = {
        "position": np.array([[0.0, 0.0, 5.2]]),
        "linear_velocity": np.zeros((1, 3)),
        "orientation": np.array([[1.0, 0.0, 0.0, 0.0]]),
        "deck_position": np.array([[0.0, 0.0, 5.0]]),
        "deck_velocity": np.zeros((1, 3)),
        "deck_angular_velocity": np.zeros((1, 3)),
        "deck_orientation": np.array([[1.0, 0.0, 0.0, 0.0]]),
        "altimeter": np.array([[0.2]]),
    }
    for i, foot in enumerate(("front_left", "front_right", "rear_right", "rear_left")):
        x, y = [(0.12, 0.12), (0.12, -0.12), (-0.12, -0.12), (-0.12, 0.12)][i]
        state[f"foot_{foot}"] = np.array([[x, y, 5.0]])
    state.update({k: np.asarray(v, float) for k, v in overrides.items()})
    return state


@pytest.mark.parametrize(
    "overrides, success",
    [
        ({"linear_velocity": [[0, 0, -0.9]]}, True),
        ({"linear_velocity": [[0, 0, -1.1]]}, False),
        ({"linear_velocity": [[0.45, 0, -0.5]]}, True),
        ({"linear_velocity": [[0.55, 0, -0.5]]}, False),
        # The deck rising at 1 m/s under a vehicle sinking at 0.5 m/s: 1.5 m/s relative.
        ({"linear_velocity": [[0, 0, -0.5]], "deck_velocity": [[0, 0, 1.0]]}, False),
        # Tilted 12 deg about x.
        ({"orientation": [[np.cos(np.radians(6)), np.sin(np.radians(6)), 0, 0]]}, False),
        ({"orientation": [[np.cos(np.radians(4)), np.sin(np.radians(4)), 0, 0]]}, True),
        ({"foot_front_left": [[3.1, 0.0, 5.0]]}, False),
    ],
    ids=["slow", "fast", "drift_ok", "drift", "deck_rising", "tilted", "tilt_ok", "foot_off"],
)
def test_touchdown_is_landed_only_within_every_limit(overrides, success):
    metrics = worlds.touchdown_metrics(_state(**overrides))
    assert bool(metrics["success"][0]) is success


def test_touchdown_metrics_report_relative_speeds():
    metrics = worlds.touchdown_metrics(
        _state(linear_velocity=[[0.3, 0.4, -0.2]], deck_velocity=[[0.0, 0.0, 0.6]])
    )
    assert metrics["touchdown_vz_rel_mps"][0] == pytest.approx(0.8)
    assert metrics["touchdown_vxy_rel_mps"][0] == pytest.approx(0.5)


def _reason(name):
    return np.array([base.REASON_INDEX[name]])


def test_sparse_reward_pays_only_at_the_end():
    state = _state()
    nan = np.array([np.nan])
    assert worlds.reward("sparse", state, _reason("running"), nan)[0] == 0.0
    assert worlds.reward("sparse", state, _reason("landed"), nan)[0] == 100.0
    assert worlds.reward("sparse", state, _reason("crashed"), np.array([2.0]))[0] == -100.0


def test_distance_reward_prefers_lower_and_punishes_hard_crashes_harder():
    nan = np.array([np.nan])
    high = _state(altimeter=[[10.085]])
    low = _state(altimeter=[[2.085]])
    assert (
        worlds.reward("distance", low, _reason("running"), nan)[0]
        > (worlds.reward("distance", high, _reason("running"), nan)[0])
    )
    soft = worlds.reward("distance", low, _reason("crashed"), np.array([1.2]))[0]
    hard = worlds.reward("distance", low, _reason("crashed"), np.array([4.0]))[0]
    assert hard < soft < -100.0
    scaled = worlds.reward("scaled", low, _reason("crashed"), np.array([4.0]))[0]
    assert scaled == pytest.approx(hard / 100.0)


def test_distance_shaping_is_minus_point_01_per_metre_of_clearance():
    state = _state(altimeter=[[10.085]])
    value = worlds.reward("distance", state, _reason("running"), np.array([np.nan]))[0]
    assert value == pytest.approx(-0.01 * 10.0)


def test_episode_ends_at_first_contact_with_the_touchdown_state():
    env = mjland.load("ship_landing", "vertical", {"random": 0, "sea_state": 3})
    time_step = env.reset()
    while not time_step.last():
        time_step = env.step(np.array([-0.55]))  # a slow sink onto the deck
    outcome = env.task.outcome(env.physics)
    assert outcome["reason"] in ("landed", "crashed")
    assert outcome["touchdown_vz_rel_mps"] is not None
    assert outcome["time_to_land_s"] is None or outcome["time_to_land_s"] > 0


def test_falling_with_rotors_off_crashes():
    env = mjland.load("ship_landing", "vertical", {"random": 0, "sea_state": 2})
    time_step = env.reset()
    while not time_step.last():
        time_step = env.step(np.array([-1.0]))
    outcome = env.task.outcome(env.physics)
    assert outcome["reason"] == "crashed" and outcome["touchdown_vz_rel_mps"] > 5.0
    assert time_step.discount == 0.0


def test_climbing_away_leaves_the_box():
    env = mjland.load("ship_landing", "vertical", {"random": 0})
    time_step = env.reset()
    while not time_step.last():
        time_step = env.step(np.array([1.0]))
    assert env.task.outcome(env.physics)["reason"] == "out_of_bounds"


def test_unknown_reward_names_the_choices():
    with pytest.raises(ValueError, match="sparse, distance, scaled"):
        mjland.load("ship_landing", "vertical", {"reward": "dense"})


def test_pid_lands_in_95_percent_of_40_episodes_over_sea_states_0_to_6():
    report = evaluation.evaluate("ship_landing/vertical", "pid", episodes=40, seed=1000)
    assert report["success_rate"] >= 0.95, report["outcomes"]
    sea_states = collections.Counter(row["sea_state"] for row in report["per_episode"])
    assert set(sea_states) <= set(range(7)) and len(sea_states) >= 5


def test_pid_touchdown_is_gentle_relative_to_the_deck():
    env = mjland.load("ship_landing", "vertical", {"random": 5, "sea_state": 5})
    policy = baseline.VerticalLandingPID()
    episode = evaluation.run_episode(env, policy, seed=5)
    outcome = episode["outcome"]
    assert outcome["reason"] == "landed"
    assert outcome["touchdown_vz_rel_mps"] < 0.6


# -- ship_landing/full: rate loop, wind, PID. -------------------------------------------------


def _calm_full(seed=0, **kwargs):
    kwargs = {"random": seed, "sea_state": 0, "wind": 0.0, "gusts": False, **kwargs}
    env = mjland.load("ship_landing", "full", kwargs)
    env.reset()
    return env


def _hover_action(env, rates=(0.0, 0.0, 0.0)):
    hover = env.physics.hover_thrust()
    return np.array([2.0 * hover / 13.0 - 1.0, *rates])


@pytest.mark.parametrize("axis", [0, 1], ids=["roll", "pitch"])
def test_rate_loop_tracks_a_roll_or_pitch_step_within_rise_time_and_overshoot(axis):
    env = _calm_full()
    command = np.zeros(3)
    command[axis] = 0.5  # 1.5 rad/s
    rates = []
    for _ in range(20):  # 0.4 s
        time_step = env.step(_hover_action(env, command))
        rates.append(time_step.observation["angular_velocity"][axis])
    rates = np.array(rates) / 1.5
    times = 0.02 * np.arange(1, len(rates) + 1)
    rise = times[np.argmax(rates >= 0.9)] - times[np.argmax(rates >= 0.1)]
    assert rise <= 0.2
    assert rates.max() <= 1.15
    assert abs(rates[-1] - 1.0) < 0.05


@pytest.mark.parametrize("sign", [1.0, -1.0], ids=["left", "right"])
def test_rate_loop_tracks_yaw_rate_commands_of_both_signs(sign):
    env = _calm_full()
    for _ in range(40):  # 0.8 s
        time_step = env.step(_hover_action(env, (0.0, 0.0, 0.5 * sign)))
    assert time_step.observation["angular_velocity"][2] == pytest.approx(0.75 * sign, rel=0.1)


def test_rotor_mix_of_a_roll_torque_raises_the_left_rotors():
    airframe = Airframe.from_model(physics.compiled_model(Config(free_flight=True)))
    thrust = worlds.rotor_thrusts(
        airframe, np.array([3.0]), np.array([[1.0, 0.0, 0.0]]), np.zeros((1, 3))
    )[0]
    front_left, front_right, rear_right, rear_left = thrust
    assert front_left == rear_left > 3.0 > front_right == rear_right
    assert thrust.mean() == pytest.approx(3.0)


def _drift(env, steps=100):
    start = env.physics.vehicle_position()
    for _ in range(steps):
        env.step(_hover_action(env))
    return env.physics.vehicle_position() - start


def test_steady_wind_pushes_a_hovering_vehicle_downwind():
    env = _calm_full(wind=5.0)
    wind = env.physics.worlds.mean_wind[0]
    drift = _drift(env)
    downwind = float(np.dot(drift[:2], wind[:2] / np.linalg.norm(wind[:2])))
    assert downwind > 0.3
    unit = wind[:2] / np.linalg.norm(wind[:2])
    crosswind = drift[0] * unit[1] - drift[1] * unit[0]
    assert abs(crosswind) < 0.1 * downwind


def test_still_air_leaves_a_hovering_vehicle_in_place():
    env = _calm_full(wind=0.0)
    assert np.linalg.norm(_drift(env)[:2]) < 0.01


def test_gusts_vary_the_wind_around_its_mean():
    env = _calm_full(wind=5.0, gusts=True)
    speeds = []
    for _ in range(200):
        env.step(_hover_action(env))
        speeds.append(env.physics.model.opt.wind.copy())
    speeds = np.array(speeds)
    assert np.std(speeds[:, 0]) + np.std(speeds[:, 1]) > 0.05
    assert np.linalg.norm(speeds.mean(axis=0)[:2]) == pytest.approx(5.0, abs=1.0)


def test_full_deck_pitches_and_rolls():
    env = mjland.load("ship_landing", "full", {"random": 0, "sea_state": 5})
    env.reset()
    angles = []
    for _ in range(500):
        time_step = env.step(_hover_action(env))
        angles.append(time_step.observation["deck_attitude"].copy())
    assert np.ptp(np.array(angles), axis=0).min() > np.radians(1.0)


def _full_pid_landings(**kwargs) -> int:
    successes = 0
    for sea_state in range(6):
        episodes = 7 if sea_state < 4 else 6  # 7 * 4 + 6 * 2 = 40
        report = evaluation.evaluate(
            "ship_landing/full", "pid", episodes, seed=2000 + 100 * sea_state,
            task_kwargs={"sea_state": sea_state, **kwargs},
        )  # fmt: skip
        successes += round(report["success_rate"] * episodes)
    return successes


def test_full_pid_lands_in_90_percent_of_40_episodes_over_sea_states_0_to_5():
    assert _full_pid_landings(airwake=False) >= 36  # in the uniform wind (37 here)


def test_full_pid_lands_in_85_percent_of_them_in_the_hangars_airwake():
    assert _full_pid_landings() >= 34  # the default task (35 here: two more crashes)


# -- ship_landing/vision: the camera, the deck finder, the classical pipeline. ------------------


def _posed_vision(position, attitude, seed=7):
    """A vision env with the vehicle at `position` (relative to the deck centre) and
    `attitude` (roll, pitch, yaw), recomputed; returns (env, observation, truth)."""
    env = mjland.load("ship_landing", "vision", {"random": seed, "sea_state": 0, "wind": 0.0})
    env.reset()
    physics, worlds = env.physics, env.physics.worlds
    start = worlds.index.vehicle_qpos
    physics.data.qpos[start : start + 3] = np.array(position) + [0.0, 0.0, 5.0]
    physics.data.qpos[start + 3 : start + 7] = rotations.from_euler(np.array([attitude]))[0]
    mujoco.mj_forward(physics.model.ptr, physics.data.ptr)
    observation = env.task.get_observation(physics)
    sensors = physics.named.data.sensordata
    truth = sensors["deck_position"] - sensors["position"]
    return env, observation, truth


@pytest.mark.parametrize(
    ("position", "attitude"),
    [((-4.0, 1.0, 15.0), (0.0, 0.0, 0.1)), ((2.0, -2.0, 10.0), (0.15, -0.1, -0.2))],
)
def test_the_deck_finder_places_the_deck_from_the_depth_image(gl, position, attitude):
    env, observation, truth = _posed_vision(position, attitude)
    pid = baseline.VisionLandingPID()
    pid.reset(env, 7)
    points = pid._finder.points(observation["depth"], observation["attitude"])
    centre, tilt = pid._finder.find(observation["depth"], points, pid._setback, pid._stern)
    np.testing.assert_allclose(centre, truth, atol=0.3)
    assert tilt < np.radians(2.0)  # a calm sea: a level deck
    env.close()


def test_the_touchdown_ring_gives_the_deck_centre_low_over_the_deck(gl):
    env, observation, truth = _posed_vision((0.8, -0.5, 3.0), (0.05, 0.0, 0.3))
    pid = baseline.VisionLandingPID()
    pid.reset(env, 7)
    points = pid._finder.points(observation["depth"], observation["attitude"])
    ring = pid._finder.marking(observation["depth"], observation["rgb"], points)
    np.testing.assert_allclose(ring, truth[:2], atol=0.15)
    env.close()


def test_the_vision_pipeline_lands_on_a_calm_deck(gl):
    report = evaluation.evaluate(
        "ship_landing/vision", "pid", 4, seed=3000, task_kwargs={"sea_state": 1, "wind": 2.0}
    )
    assert report["success_rate"] >= 0.5, report["outcomes"]


@settings(max_examples=50, deadline=None)
@given(
    st.lists(st.floats(-3.1, 3.1), min_size=3, max_size=3),
)
def test_the_euler_matrix_is_the_rotation_of_the_same_angles_quaternion(angles):
    euler = np.array([angles])
    expected = rotations.rotation_matrix(rotations.from_euler(euler))
    np.testing.assert_allclose(rotations.euler_matrix(euler), expected, atol=1e-12)


def test_declared_deck_spreads_are_those_of_pid_landings():
    """The deck inputs' declared spreads (for input normalisation) are what landings meet:
    within a factor of 1.5 of their standard deviation over PID landings of `full`, two in each
    of the sea states the task draws (the declared figures are over 100 drawn ones)."""
    seen = collections.defaultdict(list)
    for seed in range(1000, 1014):
        env = mjland.load("ship_landing", "full", {"random": seed, "sea_state": seed % 7})
        policy = baseline.FullLandingPID()
        policy.reset(env, seed)
        step = env.reset()
        while not step.last():
            step = env.step(policy(step.observation))
            for key in ("deck_attitude", "deck_heave"):
                seen[key].append(step.observation[key])
    for key, declared in mjland.tasks.input_spreads("ship_landing", "full").items():
        ratio = np.asarray(declared) / np.std(seen[key], axis=0)
        assert np.all((ratio > 1 / 1.5) & (ratio < 1.5)), (key, ratio)

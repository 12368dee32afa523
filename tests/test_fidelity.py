"""Randomised dynamics, degraded sensing and delays: drawn as declared, replayed exactly."""

from __future__ import annotations

import numpy as np
import pytest

import mjland
from mjland.tasks import dynamics, sensing
from tests.test_batch import _actions, _assert_same, _batched_rollout, _dm_rollout, _plan

_EVERYTHING = {"dynamics": "wide", "sensing": "degraded", "latency_steps": 2}
_FAST_TASKS = mjland.tasks.vector_tasks()  # no rendering


@pytest.mark.parametrize("name", _FAST_TASKS)
def test_batched_worlds_with_every_degradation_equal_dm_control_envs(name):
    kwargs = {**_EVERYTHING, "action_delay_steps": 1}
    spec = mjland.load(*name.split("/")).action_spec()
    time_limit, steps = _plan(name, 60)
    actions = _actions(spec, steps, 3, seed=2)
    batch_rows = _batched_rollout(name, 40, actions, 3, time_limit, kwargs)
    for i in range(3):
        dm_rows = _dm_rollout(name, 40 + i, actions[:, i], time_limit, kwargs)
        _assert_same(dm_rows, batch_rows[i])


def _episode(name, kwargs, actions, seed=5):
    env = mjland.load(*name.split("/"), {**kwargs, "random": seed}, {"time_limit": 100.0})
    observations = [env.reset().observation]
    for action in actions:
        time_step = env.step(action)
        observations.append(time_step.observation)
        if time_step.last():
            break
    env.close()
    return observations


@pytest.mark.parametrize("k", [1, 3])
def test_latency_shifts_every_observation_by_exactly_k_steps(k):
    actions = np.full((40, 2), [0.2, 0.1])
    true = _episode("rocket/gimbal", {}, actions)
    late = _episode("rocket/gimbal", {"latency_steps": k}, actions)
    assert len(true) == len(late) == 41
    for t, observation in enumerate(late):
        for key, value in observation.items():
            np.testing.assert_array_equal(value, true[max(t - k, 0)][key], err_msg=f"{key}@{t}")


def test_an_action_delay_of_k_steps_is_the_same_run_with_actions_k_steps_late():
    random = np.random.RandomState(0)
    actions = random.uniform(-1, 1, size=(30, 2))
    late = np.concatenate([np.repeat(actions[:1], 2, axis=0), actions[:-2]])
    delayed = _episode("rocket/gimbal", {"action_delay_steps": 2}, actions)
    shifted = _episode("rocket/gimbal", {}, late)
    for a, b in zip(delayed, shifted, strict=True):
        for key in a:
            np.testing.assert_array_equal(a[key], b[key])


def test_ideal_sensing_and_nominal_dynamics_draw_nothing_from_the_episode_rng():
    env = mjland.load("rocket", "gimbal", {"random": 9})
    env.reset()
    after = env.task.random.get_state()[1].copy()
    env.close()
    explicit = mjland.load(
        "rocket", "gimbal", {"random": 9, "dynamics": "nominal", "sensing": "ideal"}
    )
    explicit.reset()
    np.testing.assert_array_equal(explicit.task.random.get_state()[1], after)
    explicit.close()


@pytest.mark.parametrize("preset", ["mild", "wide"])
@pytest.mark.parametrize("domain, task", [("ship_landing", "full"), ("rocket", "gimbal_3d")])
def test_drawn_parameters_follow_their_uniform_ranges(domain, task, preset):
    env = mjland.load(domain, task, {"dynamics": preset})
    worlds = env.task._attach(env.physics)
    random = np.random.RandomState(1)
    draws = [worlds.dynamics.draw(random) for _ in range(3000)]
    for parameter in worlds.dynamics.parameters:
        values = np.array([draw[parameter.name] for draw in draws])  # (3000, size)
        width = parameter.ranges[preset]
        assert values.shape == (3000, parameter.size)
        assert np.all(np.abs(values - parameter.nominal()) <= width)
        # uniform on [-w, w]: mean 0 (+- 4 standard errors), sd w / sqrt(3) (+- 5 %)
        assert np.all(np.abs(values.mean(axis=0) - parameter.nominal()) < 4 * width / 3000**0.5)
        np.testing.assert_allclose(values.std(axis=0), width / 3**0.5, rtol=0.05)
    env.close()


def test_an_episode_writes_its_draws_into_the_model_and_the_next_restores_from_nominal():
    env = mjland.load("ship_landing", "full", {"dynamics": "wide", "random": 3})
    model = env.physics.model.ptr
    body, rotors = (
        model.body("quadrotor").id,
        [
            model.actuator(f"thrust_{r}").id
            for r in ("front_left", "front_right", "rear_right", "rear_left")
        ],
    )
    nominal_mass, nominal_gain = model.body_mass[body], model.actuator_gainprm[rotors, 0].copy()
    for _ in range(2):
        env.reset()
        values = env.task.worlds.dynamics.values
        assert model.body_mass[body] == nominal_mass * values["mass"][0, 0]
        np.testing.assert_array_equal(
            model.actuator_gainprm[rotors, 0], nominal_gain * values["rotor_thrust"][0]
        )
    env.close()


def test_the_deck_response_scales_the_deck_motion():
    def heave(kwargs):
        env = mjland.load("ship_landing", "vertical", {"sea_state": 5, "random": 4, **kwargs})
        env.reset()
        response = env.task.worlds.dynamics.values["deck_response"][0, 0]
        values = []
        for _ in range(100):  # 2 s: the vehicle is still far above the deck
            time_step = env.step(np.zeros(1))
            assert not time_step.last()
            values.append(time_step.observation["deck_heave"][0])
        env.close()
        return np.array(values), response

    nominal, _ = heave({})
    scaled, response = heave({"dynamics": "wide"})
    assert response != 1.0
    # the same waves (the dynamics draw after the episode's own), scaled by the response
    np.testing.assert_allclose(scaled, nominal * response, rtol=1e-6, atol=1e-9)


def test_readings_are_held_between_updates_and_through_dropouts():
    channel = sensing.Channel("fix", "x", (0, 1), "a test sensor")
    model = sensing.Degradation(noise=0.1, dropout=0.3, period=0.04)
    sensors = sensing.Sensing([channel], {"fix": model}, 0, 2)
    sensors.control_timestep = 0.02
    randoms = [np.random.RandomState(0), np.random.RandomState(1)]
    sensors.start(np.arange(2), [sensors.draw(r) for r in randoms])
    readings, flags = [], []
    for t in range(200):
        truth = {"x": np.full((2, 2), float(t))}
        out = sensors.apply(truth, np.arange(2), randoms)
        readings.append(out["x"])
        flags.append(out["fix_valid"][:, 0])
    readings, flags = np.array(readings), np.array(flags)
    assert np.all(flags[0] == 1)  # the first reading is never lost
    np.testing.assert_array_equal(readings[1::2], readings[0::2])  # held between updates
    lost = flags[2::2] == 0
    assert 0.15 < lost.mean() < 0.45  # about the dropout rate
    held = readings[2::2][lost]
    previous = readings[:-2:2][lost]
    np.testing.assert_array_equal(held, previous)  # a lost reading holds the last one
    fresh = readings[2::2][~lost] - np.arange(2, 200, 2)[:, None, None].repeat(2, 1)[~lost]
    assert abs(fresh.std() - 0.1) < 0.02  # noise about the truth


def test_presets_name_only_channels_their_task_has():
    for domain, task in mjland.ALL_TASKS:
        env = mjland.load(domain, task)
        worlds = env.task._attach(env.physics)
        keys = set(env.observation_spec())
        names = {channel.name for channel in worlds.sensor_channels()}
        for channel in worlds.sensor_channels():
            assert channel.key in keys, (domain, task, channel)
        for preset in worlds.sensing_presets().values():
            assert set(preset) <= names
        env.close()


def test_a_parameter_with_a_wrong_row_count_is_refused():
    parameter = dynamics.Parameter(
        "gains",
        "three draws",
        "scale",
        {"mild": 0.1},
        (dynamics.Field("actuator_gainprm", dynamics.actuator_ids("main_engine", "rcs_left"), 0),),
        size=3,
    )
    env = mjland.load("rocket", "discrete")
    with pytest.raises(ValueError, match="gains"):
        dynamics.Dynamics([parameter], "mild", env.physics.model, 1)
    env.close()


@pytest.mark.parametrize("domain, task", [t for t in mjland.ALL_TASKS if t[1] != "depth_wide"])
def test_every_baseline_flies_randomised_episodes(domain, task):
    """The classical controllers keep the nominal model they were tuned on, whatever an
    episode draws, and run under every degradation at once."""
    kwargs = {**_EVERYTHING, "action_delay_steps": 1, "random": 2}
    env = mjland.load(domain, task, kwargs, {"time_limit": 5.0 * env_step(domain, task)})
    policy = mjland.tasks.baseline(domain, task)
    for _ in range(2):
        time_step = env.reset()
        policy.reset(env, 2)
        while not time_step.last():
            time_step = env.step(policy(time_step.observation))
        assert env.task.outcome(env.physics)["reason"] != "running"
    env.close()


def env_step(domain, task):
    env = mjland.load(domain, task)
    step = env.control_timestep()
    env.close()
    return max(step, 0.5)

"""Suite-wide invariants: every task in ALL_TASKS is checked here, with no per-task edits."""

from __future__ import annotations

import dataclasses
import re
import warnings

import gymnasium
import mujoco
import numpy as np
import pytest
from absl.testing import absltest
from dm_control.utils import containers
from dm_env import specs, test_utils

import mjland
from mjland import tasks
from mjland.envs.gymnasium_env import gym_id
from mjland.tasks import declarations, rocket
from mjland.tasks.rocket.baseline import RocketDiscretePilot
from mjland.tasks.rocket.config import Config
from mjland.train import config, run

ALL_TASKS = mjland.ALL_TASKS
TASK_IDS = [f"{domain}/{task}" for domain, task in ALL_TASKS]
_SHORT_LIMIT = 0.5  # (s) time limit that reaches LAST within a few dozen steps
_ROLLOUT_STEPS = 150  # steps of the invariant rollouts


def _load(domain: str, task: str, seed: int, time_limit: float | None = None):
    environment_kwargs = None if time_limit is None else {"time_limit": time_limit}
    return mjland.load(domain, task, {"random": seed}, environment_kwargs)


def _random_actions(spec, seed: int):
    random = np.random.RandomState(seed)
    while True:
        if isinstance(spec, specs.DiscreteArray):
            yield np.array(random.randint(spec.num_values), dtype=spec.dtype)
        else:
            yield random.uniform(spec.minimum, spec.maximum, spec.shape).astype(spec.dtype)


def _rollout(env, steps: int, seed: int = 0):
    """Returns the time steps of `steps` random actions, resetting after each LAST."""
    actions = _random_actions(env.action_spec(), seed)
    time_step = env.reset()
    out = [time_step]
    for _ in range(steps):
        time_step = env.reset() if time_step.last() else env.step(next(actions))
        out.append(time_step)
    return out


# -- dm_env's own conformance tests, one TestCase per task. ---------------------------------


def _environment_test_case(domain: str, task: str) -> type:
    class _Case(test_utils.EnvironmentTestMixin, absltest.TestCase):
        def make_object_under_test(self):
            return _load(domain, task, seed=0, time_limit=_SHORT_LIMIT)

        def make_action_sequence(self):
            # More actions than the short time limit allows, so the sequence crosses a LAST.
            actions = _random_actions(self.environment.action_spec(), seed=1)
            steps = int(_SHORT_LIMIT / self.environment.control_timestep()) + 20
            for _ in range(steps):
                yield next(actions)

    name = "TestDmEnv" + gym_id(domain, task).split("/")[1].replace("-", "")
    _Case.__name__ = _Case.__qualname__ = name
    return _Case


for _domain, _task in ALL_TASKS:
    _case = _environment_test_case(_domain, _task)
    globals()[_case.__name__] = _case
del _case


# -- dm_control suite invariants. ------------------------------------------------------------


@pytest.mark.parametrize("name", TASK_IDS)
def test_names_are_snake_case_and_factories_named_after_tasks(name):
    domain, task = name.split("/")
    assert re.fullmatch(r"[a-z][a-z0-9_]*", domain) and re.fullmatch(r"[a-z][a-z0-9_]*", task)
    assert tasks.DOMAINS[domain].suite[task].__name__ == task


@pytest.mark.parametrize("name", TASK_IDS)
def test_scene_has_at_least_two_named_cameras(name):
    env = _load(*name.split("/"), seed=0)
    model = env.physics.model
    names = [model.camera(i).name for i in range(model.ncam)]
    assert len(names) >= 2 and all(names)


@pytest.mark.parametrize("name", TASK_IDS)
def test_every_step_conforms_to_spec_and_is_finite(name):
    env = _load(*name.split("/"), seed=0)
    observation_spec, reward_spec = env.observation_spec(), env.reward_spec()
    for time_step in _rollout(env, _ROLLOUT_STEPS):
        for key, value in time_step.observation.items():
            observation_spec[key].validate(value)
            assert np.all(np.isfinite(value)), key
        if not time_step.first():
            reward_spec.validate(np.asarray(time_step.reward, reward_spec.dtype))
            assert np.isfinite(time_step.reward)


def _observations(env, steps: int, seed: int):
    return [ts.observation for ts in _rollout(env, steps, seed)]


@pytest.mark.parametrize("name", TASK_IDS)
def test_same_seed_gives_identical_episodes(name):
    first = _observations(_load(*name.split("/"), seed=3), 60, seed=5)
    second = _observations(_load(*name.split("/"), seed=3), 60, seed=5)
    for a, b in zip(first, second, strict=True):
        for key in a:
            np.testing.assert_array_equal(a[key], b[key])


@pytest.mark.parametrize("name", TASK_IDS)
def test_different_seeds_give_different_episodes(name):
    first = _observations(_load(*name.split("/"), seed=3), 60, seed=5)
    second = _observations(_load(*name.split("/"), seed=4), 60, seed=5)
    assert any(
        not np.array_equal(a[key], b[key]) for a, b in zip(first, second, strict=True) for key in a
    )


@pytest.mark.parametrize("name", TASK_IDS)
def test_initial_state_is_randomized_across_episodes(name):
    env = _load(*name.split("/"), seed=0)
    states = []
    for _ in range(3):
        env.reset()
        states.append(env.physics.get_state().copy())
    assert not np.array_equal(states[0], states[1]) and not np.array_equal(states[1], states[2])


@pytest.mark.parametrize("name", TASK_IDS)
def test_observations_do_not_share_buffers(name):
    env = _load(*name.split("/"), seed=0)
    first = env.reset().observation
    copies = {key: np.array(value) for key, value in first.items()}
    env.step(next(_random_actions(env.action_spec(), 0)))
    for key, value in first.items():
        np.testing.assert_array_equal(value, copies[key])
    arrays = list(first.values())
    for i, a in enumerate(arrays):
        for b in arrays[i + 1 :]:
            assert not np.shares_memory(a, b)


@pytest.mark.parametrize("name", TASK_IDS)
def test_rollout_raises_no_mujoco_warning(name):
    env = _load(*name.split("/"), seed=0)
    for time_step in _rollout(env, _ROLLOUT_STEPS):
        del time_step
        counts = [env.physics.data.warning[i].number for i in range(mujoco.mjtWarning.mjNWARNING)]
        assert not any(counts), dict(enumerate(counts))


# -- Episode ends: true terminals and time limits. -------------------------------------------


@pytest.mark.parametrize("name", TASK_IDS)
def test_baseline_episode_ends_in_a_terminal_with_discount_zero(name):
    domain, task = name.split("/")
    env = _load(domain, task, seed=0)
    policy = tasks.baseline(domain, task)
    time_step = env.reset()
    policy.reset(env, 0)
    while not time_step.last():
        time_step = env.step(policy(time_step.observation))
    outcome = env.task.outcome(env.physics)
    assert time_step.discount == 0.0
    assert outcome["reason"] != "timeout" and isinstance(outcome["success"], bool)


@pytest.mark.parametrize("name", TASK_IDS)
def test_time_limit_ends_with_discount_one_and_timeout(name):
    domain, task = name.split("/")
    env = _load(domain, task, seed=0, time_limit=_SHORT_LIMIT)
    time_step = env.reset()
    policy = tasks.baseline(domain, task)
    policy.reset(env, 0)
    while not time_step.last():
        time_step = env.step(policy(time_step.observation))
    assert time_step.discount == 1.0
    assert env.task.outcome(env.physics)["reason"] == "timeout"


# -- Adapters. -------------------------------------------------------------------------------


@pytest.mark.parametrize("name", TASK_IDS)
def test_gymnasium_env_passes_the_env_checker(name):
    from gymnasium.utils.env_checker import check_env

    env = gymnasium.make(gym_id(*name.split("/")))
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)
        # Physical observations are unbounded; Gymnasium's own MuJoCo envs declare -inf/inf too.
        warnings.filterwarnings("ignore", message=".*infinity.*", category=UserWarning)
        check_env(env.unwrapped, skip_render_check=True)
    env.close()


@pytest.mark.parametrize("name", TASK_IDS)
def test_gymnasium_final_info_carries_outcome_and_is_success(name):
    domain, task = name.split("/")
    env = gymnasium.make(gym_id(domain, task), time_limit=_SHORT_LIMIT)
    env.reset(seed=0)
    terminated = truncated = False
    while not (terminated or truncated):
        _, _, terminated, truncated, info = env.step(env.action_space.sample())
    assert info["outcome"]["reason"] in tasks.base.REASONS
    assert info["is_success"] == info["outcome"]["success"]
    env.close()


@pytest.mark.parametrize("name", TASK_IDS)
def test_gymnasium_control_timestep_holds_each_action_longer(name):
    identifier = gym_id(*name.split("/"))
    step = gymnasium.make(identifier).unwrapped.dm_env.control_timestep()
    env = gymnasium.make(identifier, control_timestep=2 * step)
    env.reset(seed=0)
    physics = env.unwrapped.dm_env.physics
    started = physics.data.time
    space = env.action_space  # a calm action: no terminal inside the first step
    env.step(0 if isinstance(space, gymnasium.spaces.Discrete) else (space.low + space.high) / 2)
    assert physics.data.time - started == pytest.approx(2 * step)
    assert env.metadata["render_fps"] == round(0.5 / step)
    env.close()


@pytest.mark.parametrize("name", TASK_IDS)
def test_torchrl_env_passes_check_env_specs(name):
    from torchrl.envs.utils import check_env_specs

    env = mjland.make_torchrl(*name.split("/"), seed=0)
    check_env_specs(env)
    env.close()


@pytest.mark.parametrize("name", TASK_IDS)
def test_torchrl_time_limit_is_truncated_not_terminated(name):
    domain, task = name.split("/")
    env = mjland.make_torchrl(domain, task, seed=0, environment_kwargs={"time_limit": _SHORT_LIMIT})
    steps = int(round(_SHORT_LIMIT / env.control_timestep)) + 5
    rollout = env.rollout(steps, break_when_any_done=True)
    last = rollout[-1]["next"]
    if bool(last["terminated"]):
        pytest.skip("a random action sequence reached a true terminal first")
    assert bool(last["truncated"]) and bool(last["done"])
    assert {"reason", "success"} <= set(last.keys())
    env.close()


@pytest.mark.parametrize("name", TASK_IDS)
def test_a_terminal_on_the_last_allowed_step_stays_terminal(name):
    domain, task = name.split("/")
    probe = _load(domain, task, seed=0)
    policy = tasks.baseline(domain, task)
    time_step = probe.reset()
    policy.reset(probe, 0)
    steps = 0
    while not time_step.last():
        time_step = probe.step(policy(time_step.observation))
        steps += 1
    # The same episode with the time limit ending exactly on its terminal step.
    limit = steps * probe.control_timestep()
    env = _load(domain, task, seed=0, time_limit=limit)
    time_step = env.reset()
    policy.reset(env, 0)
    while not time_step.last():
        time_step = env.step(policy(time_step.observation))
    assert time_step.discount == 0.0
    assert env.task.outcome(env.physics)["reason"] != "timeout"


# -- Declarations: every kwarg and recipe field declared once, with its doc. ----------------


@pytest.mark.parametrize("name", TASK_IDS)
def test_every_task_kwarg_is_a_documented_config_field(name):
    domain, task = name.split("/")
    declared = tasks.DOMAINS[domain]
    fields = declared.kwarg_fields(declared.variants[task])
    assert list(fields) == tasks.task_kwargs(domain, task)
    assert all(field.metadata["doc"] for field in fields.values())
    factory_doc = declared.suite[task].__doc__
    assert all(f"{kwarg}: " in factory_doc for kwarg in fields)


@pytest.mark.parametrize("name", TASK_IDS)
def test_every_declared_condition_builds_and_changes_its_task(name):
    """The suite's conditions are kwargs the task takes, each with a value it accepts, and each
    one changes what the task is (its first observation or its config)."""
    domain, task = name.split("/")
    conditions = tasks.conditions(domain, task)
    assert next(iter(conditions)) == "default" and conditions["default"] == {}
    assert len(conditions) >= 5
    default_config = tasks.variant(domain, task).config
    for condition, kwargs in conditions.items():
        env = mjland.load(domain, task, {**kwargs, "random": 0})
        try:
            env.reset()
            changed = dataclasses.replace(default_config, **kwargs)
            assert condition == "default" or changed != default_config, condition
        finally:
            env.close()


def test_conditions_apply_only_to_the_tasks_taking_their_kwargs():
    assert "wind_6" in tasks.conditions("ship_landing", "full")
    assert "wind_6" not in tasks.conditions("ship_landing", "vertical")
    assert "sea_state_9" in tasks.conditions("ship_landing", "vertical")


def test_a_variant_is_one_declaration():
    """A task declared on a copy of a domain builds and steps with no other code."""
    domain = dataclasses.replace(rocket.DOMAIN, variants={}, suite=containers.TaggedTasks())
    domain.add(
        declarations.Variant(
            "discrete_3d",
            Config(control="thrusters", planar=False),
            RocketDiscretePilot,
            "free flight with the four thruster actions",
        )
    )
    env = domain.suite["discrete_3d"](random=0, init_noise=0.0)
    assert env.action_spec().num_values == 4 and "orientation" in env.observation_spec()
    time_step = env.reset()
    for _ in range(20):
        time_step = env.step(3)
    assert time_step.observation["velocity"][2] > -2.0  # the main engine slows the fall
    env.physics.free()


def test_every_recipe_field_has_a_doc():
    for recipe in run.RECIPES.values():
        docs = config.field_docs(recipe)
        assert docs and all(docs.values()), [k for k, v in docs.items() if not v]

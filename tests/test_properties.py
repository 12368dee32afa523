"""Property tests (hypothesis): task kwargs drawn from their declared values.

Every valid combination builds, steps, batches and renders without a NaN; every invalid value
raises TaskError naming its kwarg. The strategies come from the declarations
(mjland.tasks.kwarg_values), so a new kwarg is drawn without touching this file.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mjland import render, tasks
from mjland.envs.worlds import WorldBatch

_SETTINGS = settings(
    max_examples=8,
    deadline=None,
    derandomize=True,  # the same examples on every run: CI does not flake
    suppress_health_check=[HealthCheck.too_slow],
)
# Kwargs whose Config checks them itself (Values kind None): what they take.
_OWN_CHECK = {"wind": st.floats(-20.0, 20.0)}


def _valid(values: tasks.Values, name: str) -> st.SearchStrategy:
    if values.kind is None:
        strategy = _OWN_CHECK[name]
    elif values.kind is bool:
        strategy = st.booleans()
    elif values.kind is str:
        strategy = st.sampled_from(values.choices)
    elif values.kind is int:
        strategy = st.integers(int(values.low), int(values.high))
    else:
        strategy = st.floats(values.low, values.high)
        if values.choices:
            strategy = strategy | st.sampled_from(values.choices)
    return strategy | st.none() if values.nullable else strategy


def _invalid(values: tasks.Values) -> st.SearchStrategy:
    wrong = [st.just([1.0, 2.0, 3.0]), st.just({"a": 1}), st.just("bogus")]
    if values.kind in (int, float, None):
        wrong += [st.just(math.nan), st.just(math.inf), st.just(True)]
        if values.low is not None:
            wrong.append(st.floats(max_value=values.low, exclude_max=True, allow_nan=False))
        if values.high is not None:
            wrong.append(st.floats(min_value=values.high, exclude_min=True, allow_nan=False))
        if values.kind is int:
            wrong.append(st.just(2.5))
    if values.kind is bool:
        wrong += [st.just(1), st.just(0.0)]
    if values.kind is str:
        wrong += [st.just(3)]
    return st.one_of(wrong)


def _valid_kwargs(domain: str, task: str) -> st.SearchStrategy:
    declared = tasks.kwarg_values(domain, task)
    drawn = st.fixed_dictionaries({}, optional={n: _valid(v, n) for n, v in declared.items()})
    # The one rule between kwargs: a moving target needs a speed.
    return drawn.filter(
        lambda k: not (k.get("target_speed") == 0.0 and k.get("target") not in (None, "hover"))
    )


def _finite(observation) -> None:
    for key, value in observation.items():
        assert np.all(np.isfinite(np.asarray(value, dtype=np.float64))), key


def _actions(spec, random, count):
    if hasattr(spec, "num_values"):
        return random.randint(spec.num_values, size=count)
    return random.uniform(-1.5, 1.5, size=(count, *spec.shape))  # beyond the bounds: clipped


@pytest.mark.parametrize(
    "domain, task", tasks.ALL_TASKS, ids=[f"{d}/{t}" for d, t in tasks.ALL_TASKS]
)
def test_every_valid_kwarg_combination_builds_steps_batches_and_renders(gl, domain, task):
    @_SETTINGS
    @given(kwargs=_valid_kwargs(domain, task), seed=st.integers(0, 2**31))
    def check(kwargs, seed):
        random = np.random.RandomState(seed)
        env = tasks.load(domain, task, {**kwargs, "random": seed})
        try:
            time_step = env.reset()
            _finite(time_step.observation)
            for action in _actions(env.action_spec(), random, 4):
                time_step = env.step(action)
                _finite(time_step.observation)
                assert np.isfinite(time_step.reward)
                if time_step.last():
                    assert env.task.outcome(env.physics)["reason"] != "running"
                    break
            with render.Renderer(env.physics, 48, 64) as renderer:
                frame = renderer.rgb(env.physics, env.task.video_camera)
            assert frame.shape == (48, 64, 3) and frame.dtype == np.uint8
        finally:
            env.close()
        worlds = WorldBatch(domain, task, 2, seed, kwargs)
        try:
            worlds.reset(np.arange(2))
            for action in _actions(worlds.action_spec, random, 2):
                reward, _, _ = worlds.step(np.stack([action, action]))
                assert np.all(np.isfinite(reward))
                _finite(worlds.observation())
        finally:
            worlds.close()

    check()


@pytest.mark.parametrize(
    "domain, task", tasks.ALL_TASKS, ids=[f"{d}/{t}" for d, t in tasks.ALL_TASKS]
)
def test_every_invalid_kwarg_value_raises_a_task_error_naming_it(domain, task):
    declared = tasks.kwarg_values(domain, task)

    @settings(max_examples=40, deadline=None, derandomize=True)
    @given(data=st.data())
    def check(data):
        name = data.draw(st.sampled_from(sorted(declared)))
        value = data.draw(_invalid(declared[name]))
        with pytest.raises(tasks.TaskError, match=f"^{name}"):
            tasks.load(domain, task, {name: value})

    check()

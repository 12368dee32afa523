"""The batched env replays the dm_control tasks exactly, world by world."""

from __future__ import annotations

import numpy as np
import pytest
import torch

import mjland
from mjland.batch import BatchedEnv
from mjland.tasks import common

# Tasks whose logic runs as Worlds (the batched env's requirement).
BATCHED_TASKS = [
    f"{domain}/{task}"
    for domain, task in mjland.ALL_TASKS
    if hasattr(mjland.load(domain, task).task, "make_worlds")
]
_TIME_LIMIT = 1.0  # (s) short episodes, so a run crosses several auto-resets
_STEPS = 120


def _actions(spec, steps, num_worlds, seed):
    random = np.random.RandomState(seed)
    if hasattr(spec, "num_values"):
        return random.randint(spec.num_values, size=(steps, num_worlds))
    return random.uniform(spec.minimum, spec.maximum, size=(steps, num_worlds, *spec.shape))


def _dm_rollout(name, seed, actions):
    """Observations, rewards, done flags and outcomes of a dm_control env, reset when done."""
    domain, task = name.split("/")
    env = mjland.load(domain, task, {"random": seed}, {"time_limit": _TIME_LIMIT})
    rows = []
    time_step = env.reset()
    rows.append({"observation": time_step.observation})
    for action in actions:
        time_step = env.step(action)
        outcome = env.task.outcome(env.physics)
        rows.append(
            {
                "observation": time_step.observation,
                "reward": time_step.reward,
                "done": time_step.last(),
                "reason": outcome["reason"],
            }
        )
        if time_step.last():
            time_step = env.reset()
            rows[-1]["reset_observation"] = time_step.observation
    return rows


def _batched_rollout(name, seed, actions, num_worlds):
    domain, task = name.split("/")
    env = BatchedEnv(
        domain, task, num_worlds, seed=seed, environment_kwargs={"time_limit": _TIME_LIMIT}
    )
    tensordict = env.reset()
    rows = [
        [{"observation": {k: tensordict[k][i].numpy() for k in _keys(env)}}]
        for i in range(num_worlds)
    ]
    for step_actions in actions:
        action = torch.as_tensor(step_actions)
        if env.action_spec.__class__.__name__ == "OneHot":
            action = torch.nn.functional.one_hot(action, env.action_spec.shape[-1])
        tensordict["action"] = action
        tensordict, next_tensordict = env.step_and_maybe_reset(tensordict)
        out = tensordict["next"]
        for i in range(num_worlds):
            row = {
                "observation": {k: out[k][i].numpy() for k in _keys(env)},
                "reward": float(out["reward"][i]),
                "done": bool(out["done"][i]),
                "reason": common.REASONS[int(out["reason"][i])],
            }
            if row["done"]:
                row["reset_observation"] = {k: next_tensordict[k][i].numpy() for k in _keys(env)}
            rows[i].append(row)
        tensordict = next_tensordict
    return rows


def _keys(env):
    return list(env.core.observation_spec)


def _assert_same(dm_rows, batch_rows):
    assert len(dm_rows) == len(batch_rows)
    for step, (a, b) in enumerate(zip(dm_rows, batch_rows, strict=True)):
        for key in a["observation"]:
            np.testing.assert_array_equal(
                a["observation"][key], b["observation"][key], err_msg=f"{key} @ {step}"
            )
        for key in ("reward", "done", "reason"):
            if key in a:
                assert a[key] == b[key], (key, step, a[key], b[key])
        if "reset_observation" in a:
            for key in a["reset_observation"]:
                np.testing.assert_array_equal(
                    a["reset_observation"][key], b["reset_observation"][key]
                )


@pytest.mark.parametrize("name", BATCHED_TASKS)
def test_one_batched_world_equals_the_dm_control_env(name):
    spec = mjland.load(*name.split("/")).action_spec()
    actions = _actions(spec, _STEPS, 1, seed=0)
    dm_rows = _dm_rollout(name, 11, actions[:, 0])
    batch_rows = _batched_rollout(name, 11, actions, 1)[0]
    assert any(row.get("done") for row in dm_rows)  # the run crossed an auto-reset
    _assert_same(dm_rows, batch_rows)


@pytest.mark.parametrize("name", BATCHED_TASKS)
def test_eight_batched_worlds_equal_eight_dm_control_envs(name):
    spec = mjland.load(*name.split("/")).action_spec()
    actions = _actions(spec, 60, 8, seed=1)
    batch_rows = _batched_rollout(name, 20, actions, 8)
    for i in range(8):
        _assert_same(_dm_rollout(name, 20 + i, actions[:, i]), batch_rows[i])


@pytest.mark.parametrize("name", BATCHED_TASKS)
def test_batched_env_passes_check_env_specs(name):
    from torchrl.envs.utils import check_env_specs

    check_env_specs(BatchedEnv(*name.split("/"), num_envs=4, seed=0))


@pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device on this machine")
def test_cuda_device_returns_gpu_tensors():
    env = BatchedEnv("ship_landing", "vertical", num_envs=4, seed=0, device="cuda")
    assert env.reset()["relative_height"].device.type == "cuda"


@pytest.mark.parametrize("name", BATCHED_TASKS)
def test_gymnasium_make_vec_worlds_equal_single_envs(name):
    import gymnasium

    from mjland.gym_env import gym_id

    identifier = gym_id(*name.split("/"))
    vector = gymnasium.make_vec(
        identifier, num_envs=3, vectorization_mode="vector_entry_point", time_limit=_TIME_LIMIT
    )
    singles = [gymnasium.make(identifier, time_limit=_TIME_LIMIT) for _ in range(3)]
    observation, _ = vector.reset(seed=5)
    firsts = [env.reset(seed=5 + i)[0] for i, env in enumerate(singles)]
    random = np.random.RandomState(0)
    ended = 0
    for _ in range(70):
        for i, first in enumerate(firsts):
            for key, value in first.items():
                np.testing.assert_array_equal(observation[key][i], value)
        actions = np.stack([vector.single_action_space.sample() for _ in range(3)])
        actions = random.uniform(-1, 1, actions.shape).astype(actions.dtype)
        observation, reward, terminated, truncated, info = vector.step(actions)
        for i, env in enumerate(singles):
            single, single_reward, single_terminated, single_truncated, single_info = env.step(
                actions[i]
            )
            assert reward[i] == single_reward
            assert (terminated[i], truncated[i]) == (single_terminated, single_truncated)
            if single_terminated or single_truncated:
                ended += 1
                assert info["is_success"][i] == single_info["is_success"]
                single, _ = env.reset()
            firsts[i] = single
    assert ended > 0

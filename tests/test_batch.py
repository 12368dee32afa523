"""The batched env replays the dm_control tasks exactly, world by world."""

from __future__ import annotations

import numpy as np
import pytest
import torch

import mjland
from mjland.envs.batch import BatchedEnv
from mjland.tasks import base
from mjland.tasks.intercept.config import DEPTH_SIZE

BATCHED_TASKS = [f"{domain}/{task}" for domain, task in mjland.ALL_TASKS]
_TIME_LIMIT = 1.0  # (s) short episodes, so a run crosses several auto-resets
_STEPS = 120
# Tasks with long actions (intercept: 1 s, 100 physics steps and a render each) run episodes of
# a few actions and only a few of them per world: still several auto-resets, in seconds.
_LONG_ACTION = 0.1  # (s) control timesteps beyond this count as long
_LONG_EPISODE_ACTIONS = 3
_LONG_EPISODES = 6  # (per world)


def _plan(name, steps):
    """Returns (time limit in s, control steps) of a task's run of nominally `steps` steps."""
    env = mjland.load(*name.split("/"))
    control_timestep = env.control_timestep()
    env.physics.free()
    if control_timestep <= _LONG_ACTION:
        return _TIME_LIMIT, steps
    return _LONG_EPISODE_ACTIONS * control_timestep, _LONG_EPISODE_ACTIONS * _LONG_EPISODES


def _actions(spec, steps, num_worlds, seed):
    random = np.random.RandomState(seed)
    if hasattr(spec, "num_values"):
        return random.randint(spec.num_values, size=(steps, num_worlds))
    return random.uniform(spec.minimum, spec.maximum, size=(steps, num_worlds, *spec.shape))


def _dm_rollout(name, seed, actions, time_limit=_TIME_LIMIT, task_kwargs=None):
    """Observations, rewards, done flags and outcomes of a dm_control env, reset when done."""
    domain, task = name.split("/")
    env = mjland.load(
        domain, task, {**(task_kwargs or {}), "random": seed}, {"time_limit": time_limit}
    )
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
    env.physics.free()
    return rows


def _batched_rollout(name, seed, actions, num_worlds, time_limit=_TIME_LIMIT, task_kwargs=None):
    domain, task = name.split("/")
    env = BatchedEnv(
        domain,
        task,
        num_worlds,
        seed=seed,
        task_kwargs=task_kwargs,
        environment_kwargs={"time_limit": time_limit},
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
                "reason": base.REASONS[int(out["reason"][i])],
            }
            if row["done"]:
                row["reset_observation"] = {k: next_tensordict[k][i].numpy() for k in _keys(env)}
            rows[i].append(row)
        tensordict = next_tensordict
    env.close()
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
    time_limit, steps = _plan(name, _STEPS)
    actions = _actions(spec, steps, 1, seed=0)
    dm_rows = _dm_rollout(name, 11, actions[:, 0], time_limit)
    batch_rows = _batched_rollout(name, 11, actions, 1, time_limit)[0]
    assert sum(bool(row.get("done")) for row in dm_rows) >= 2  # the run crossed auto-resets
    _assert_same(dm_rows, batch_rows)


@pytest.mark.parametrize("name", BATCHED_TASKS)
def test_eight_batched_worlds_equal_eight_dm_control_envs(name):
    spec = mjland.load(*name.split("/")).action_spec()
    time_limit, steps = _plan(name, 60)
    actions = _actions(spec, steps, 8, seed=1)
    batch_rows = _batched_rollout(name, 20, actions, 8, time_limit)
    for i in range(8):
        _assert_same(_dm_rollout(name, 20 + i, actions[:, i], time_limit), batch_rows[i])


def test_intercept_episodes_ending_inside_an_action_replay_exactly():
    """A catch, touch or geofence exit freezes its world at that physics step, as in dm_control.

    The target starts 2 m ahead at the pursuer's height, so a forward action catches it half
    way; the pursuer starts 1.5 m over the geofence floor, so two descents leave it. The
    detector's noise draws from each world's RNG, after its episode draws, like the env's, and
    its latency starts afresh with each episode.
    """
    kwargs = {
        "target_distance": 2.0,
        "target_height": 0.0,
        "miss_rate": 0.3,
        "box_jitter": 0.2,
        "false_detection_rate": 0.2,
        "detector_latency_steps": 1,
    }
    random = np.random.RandomState(2)
    actions = random.choice(5, size=(12, 4), p=[0.3, 0.1, 0.1, 0.1, 0.4])
    batch_rows = _batched_rollout("intercept/depth", 30, actions, 4, 4.0, kwargs)
    reasons = set()
    for i in range(4):
        dm_rows = _dm_rollout("intercept/depth", 30 + i, actions[:, i], 4.0, kwargs)
        _assert_same(dm_rows, batch_rows[i])
        reasons |= {row["reason"] for row in dm_rows if row.get("done")}
    assert {"caught", "geofence"} <= reasons, reasons


def test_closing_a_batched_intercept_env_closes_its_renderers():
    env = BatchedEnv("intercept", "depth", num_envs=2, seed=0)
    env.reset()
    renderer = env.core.renderer(*DEPTH_SIZE)
    env.close()
    with pytest.raises(RuntimeError, match="closed"):
        renderer.depth(env.core.world(0)[1], "fpv")


@pytest.mark.parametrize("name", BATCHED_TASKS)
def test_batched_env_passes_check_env_specs(name):
    from torchrl.envs.utils import check_env_specs

    check_env_specs(BatchedEnv(*name.split("/"), num_envs=4, seed=0))


# Random rocket/discrete flights crash at different steps (partial resets); a time limit ends
# every world at once (full resets, where TorchRL's merge keeps what the reset does not give).
@pytest.mark.parametrize(
    ("name", "time_limit"),
    [("rocket/discrete", None), ("rocket/discrete", _TIME_LIMIT), ("ship_landing/full", 0.5)],
)
def test_fused_step_and_reset_gives_torchrls_pair(name, time_limit):
    """BatchedEnv's own step_and_maybe_reset gives what EnvBase's (a step, then a reset of the
    ended worlds merged in) gives: the same keys, dtypes, devices and values, on runs where
    some worlds end and the others go on, and where all of them end at once."""
    from torchrl.envs import EnvBase

    pairs = []
    for fused in (True, False):
        limit = {} if time_limit is None else {"time_limit": time_limit}
        env = BatchedEnv(*name.split("/"), num_envs=16, seed=3, environment_kwargs=limit)
        torch.manual_seed(0)
        tensordict, steps = env.reset(), []
        for _ in range(_STEPS):
            tensordict["action"] = env.action_spec.rand()
            if fused:
                out, tensordict = env.step_and_maybe_reset(tensordict)
            else:
                out, tensordict = EnvBase._step_and_maybe_reset(env, tensordict)
            steps.append((out.clone(), tensordict.clone()))  # the next step writes its action
        pairs.append(steps)
    ended = 0  # episodes that end inside the run (crashes, time limits)
    for ours, theirs in zip(*pairs, strict=True):
        for a, b in zip(ours, theirs, strict=True):
            assert set(a.keys(True, True)) == set(b.keys(True, True))
            assert a.device == b.device
            for key in a.keys(True, True):
                x, y = a.get(key), b.get(key)
                assert x.dtype == y.dtype and x.device == y.device, key
                torch.testing.assert_close(x, y, rtol=0, atol=0, equal_nan=True, msg=str(key))
        ended += int(ours[0]["next", "done"].sum())
    assert ended >= 10


@pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device on this machine")
def test_cuda_device_returns_gpu_tensors():
    env = BatchedEnv("ship_landing", "vertical", num_envs=4, seed=0, device="cuda")
    assert env.reset()["relative_height"].device.type == "cuda"


@pytest.mark.parametrize("name", BATCHED_TASKS)
def test_gymnasium_make_vec_worlds_equal_single_envs(name):
    import gymnasium

    from mjland.envs.gymnasium_env import gym_id

    identifier = gym_id(*name.split("/"))
    time_limit, steps = _plan(name, 70)
    vector = gymnasium.make_vec(
        identifier, num_envs=3, vectorization_mode="vector_entry_point", time_limit=time_limit
    )
    singles = [gymnasium.make(identifier, time_limit=time_limit) for _ in range(3)]
    observation, _ = vector.reset(seed=5)
    firsts = [env.reset(seed=5 + i)[0] for i, env in enumerate(singles)]
    random = np.random.RandomState(0)
    ended = 0
    for _ in range(steps):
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
    vector.close()
    for env in singles:
        env.unwrapped.dm_env.physics.free()

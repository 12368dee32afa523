"""Frame stacks (env.frame_stack): the policy stacks what the training env's CatFrames stacked."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from mjland import policies, tasks
from mjland.train import envs
from mjland.train.config import Env

_FRAMES = 3
_SEED = 40


@pytest.mark.parametrize(
    ("task", "steps", "limits"),
    [
        ("ship_landing/full", 30, {"time_limit": 0.2}),
        # images: depth (H, W) stacked to (H, W, k), rgb (H, W, 3) to (H, W, 3k); one camera
        # frame per control step
        ("ship_landing/vision", 12, {"time_limit": 0.4, "control_timestep": 0.1}),
    ],
)
def test_the_policy_stacks_what_the_training_envs_catframes_stacked_across_episodes(
    task, steps, limits, tiny_policy
):
    """World 0 of the training env (seeded S) and the dm_control env seeded S take the same
    actions over three short episodes: the policy's stacked observations are the env's."""
    cfg = Env(task=task, num_envs=2, frame_stack=_FRAMES, environment_kwargs=limits)
    train_env = envs.make_env(cfg, _SEED)
    keys = list(envs.observation_specs(task))
    random = np.random.RandomState(0)
    actions = random.uniform(-0.3, 0.3, size=(steps, 2, 4)).astype(np.float32)  # as sent
    stacked = []
    tensordict = train_env.reset()
    for t in range(steps):
        tensordict["action"] = torch.as_tensor(actions[t], dtype=torch.float32)
        out, tensordict = train_env.step_and_maybe_reset(tensordict)
        stacked.append((out[0].select(*keys), bool(out["next", "done"][0])))
    train_env.close()

    env = tasks.load(*tasks.split_name(task), {"random": _SEED}, limits)
    policy = tiny_policy(task, _FRAMES)
    time_step, episodes = env.reset(), 1
    policy.reset(env, _SEED)
    for t, (expected, done) in enumerate(stacked):
        ours = policy.stack(time_step.observation)
        for key in keys:
            mine = torch.as_tensor(ours[key])
            if mine.dtype == torch.float64:  # as the training env's DoubleToFloat
                mine = mine.float()
            shape = policies.stacked_shape(time_step.observation[key].shape, _FRAMES)
            assert list(mine.shape) == shape, key
            assert torch.equal(mine, expected[key]), (t, key)
        time_step = env.step(actions[t, 0])
        assert time_step.last() == done, t
        if done:
            time_step, episodes = env.reset(), episodes + 1
            policy.reset(env, _SEED)
    assert episodes >= 3


def test_the_first_observation_of_an_episode_fills_the_stack(tiny_policy):
    policy = tiny_policy("ship_landing/full", 2)
    env = tasks.load("ship_landing", "full", {"random": 1})
    time_step = env.reset()
    policy.reset(env, 1)
    first = policy.stack(time_step.observation)["attitude"]
    assert np.array_equal(first, np.tile(time_step.observation["attitude"], 2))
    second = env.step(np.zeros(4)).observation
    now = policy.stack(second)["attitude"]
    assert np.array_equal(
        now, np.concatenate([time_step.observation["attitude"], second["attitude"]])
    )


def test_demonstrations_are_stacked_as_the_env_stacks_them():
    values = np.arange(8.0).reshape(4, 2)
    stacked = envs.stacked_frames(values, 3)
    assert stacked.shape == (4, 6)
    np.testing.assert_array_equal(stacked[0], [0, 1, 0, 1, 0, 1])
    np.testing.assert_array_equal(stacked[3], [2, 3, 4, 5, 6, 7])
    assert envs.stacked_frames(values, 1) is values


@pytest.mark.parametrize("shape", [(5, 6), (5, 6, 3)])
def test_demonstration_images_are_stacked_as_the_policy_stacks_them(shape):
    """Row t of a recorded episode's stacked images is the policy's stack at step t."""
    values = np.random.default_rng(0).uniform(size=(4, *shape)).astype(np.float32)
    stacked = envs.stacked_frames(values, 2)
    assert list(stacked.shape[1:]) == policies.stacked_shape(shape, 2)
    for t in range(4):
        frames = [values[max(t - 1, 0)], values[t]]
        np.testing.assert_array_equal(stacked[t], policies.stack_frames(frames))
    np.testing.assert_array_equal(stacked[2][..., -1], values[2].reshape(5, 6, -1)[..., -1])


def test_a_policy_of_stacked_frames_refuses_an_env_of_other_shapes(tiny_policy):
    policy = tiny_policy("ship_landing/full", _FRAMES)
    other = policies.NetworkPolicy(
        policy.network, list(envs.vector_keys("ship_landing/full")), policy.action, frame_stack=2
    )
    env = tasks.load("ship_landing", "full", {"random": 1})
    policy.reset(env, 1)  # its own stack: accepted
    with pytest.raises(policies.PolicyError, match="2 of them stacked"):
        other.reset(env, 1)


def test_per_element_input_scales_repeat_over_the_stack():
    inputs = envs.network_inputs("ship_landing/vertical", {"deck_heave": [1.0, 2.0]}, None, 3)
    entries = {entry[0]: entry for entry in inputs}
    assert entries["deck_heave"][1:] == [[6], [1.0, 2.0] * 3]
    assert entries["relative_height"][1:] == [[3], 1.0]

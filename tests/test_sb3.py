"""Stable-Baselines3 on mjland's Gymnasium ids: its env checker, a short learn, save and load.

The ids go to SB3 as they are: SB3's MultiInputPolicy takes the Dict observation space (each
key flattened, then concatenated: the input mjland's own networks see), so no wrapper is
needed. `gymnasium.wrappers.FlattenObservation` with MlpPolicy works too; SB3's check_env
accepts both. Skipped without the extra: pip install 'mjland[sb3]'.
"""

from __future__ import annotations

import copy
import warnings

import gymnasium
import numpy as np
import pytest
import torch

pytest.importorskip("stable_baselines3", reason="optional: pip install 'mjland[sb3]'")

from stable_baselines3 import DDPG, DQN  # noqa: E402
from stable_baselines3.common.env_checker import check_env  # noqa: E402
from stable_baselines3.common.logger import Logger  # noqa: E402

import mjland  # noqa: E402, F401 - registers the mjland/ ids

# One continuous and one discrete task, each with the SB3 algorithm mjland's recipe uses.
_CASES = [("mjland/ShipLandingVertical-v0", DDPG), ("mjland/RocketDiscrete-v0", DQN)]
_STEPS = 300  # (frames) a few episodes; training starts after the first 64
_TINY = {
    "learning_starts": 64,
    "batch_size": 32,
    "buffer_size": 1000,
    "train_freq": 4,
    "policy_kwargs": {"net_arch": [32, 32]},
    "seed": 0,
}


@pytest.mark.parametrize("flatten", [False, True], ids=["dict", "flattened"])
@pytest.mark.parametrize("env_id", [env_id for env_id, _ in _CASES])
def test_sb3_env_checker_passes_without_warnings(env_id, flatten):
    env = gymnasium.make(env_id)
    if flatten:
        env = gymnasium.wrappers.FlattenObservation(env)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a warning is a rough edge every SB3 user would meet
        check_env(env)
    env.close()


@pytest.fixture(scope="module", params=_CASES, ids=lambda case: case[1].__name__)
def trained(request):
    """Returns (env, algorithm, untrained parameters, model after a short learn)."""
    env_id, algorithm = request.param
    env = gymnasium.make(env_id)
    # A copy: SB3's DDPG writes into the policy_kwargs it is given (n_critics).
    model = algorithm("MultiInputPolicy", env, **copy.deepcopy(_TINY))
    model.set_logger(Logger(folder=None, output_formats=[]))  # else SB3 leaves /tmp/SB3-* folders
    before = {k: v.clone() for k, v in model.policy.state_dict().items()}
    model.learn(total_timesteps=_STEPS)
    yield env, algorithm, before, model
    env.close()


def test_sb3_learn_updates_the_networks(trained):
    _, _, before, model = trained
    after = model.policy.state_dict()
    changed = [k for k in before if not torch.equal(before[k], after[k])]
    assert model.num_timesteps >= _STEPS
    assert changed, "no network weight changed during learn"


def test_sb3_greedy_action_is_in_the_action_space(trained):
    env, _, _, model = trained
    observation, _ = env.reset(seed=0)
    action, _ = model.predict(observation, deterministic=True)
    assert env.action_space.contains(action)


def test_sb3_model_round_trips_save_and_load(trained, tmp_path):
    env, algorithm, _, model = trained
    model.save(tmp_path / "model.zip")
    loaded = algorithm.load(tmp_path / "model.zip", env=env)
    saved = model.policy.state_dict()
    assert all(torch.equal(saved[k], v) for k, v in loaded.policy.state_dict().items())
    observation, _ = env.reset(seed=1)
    expected, _ = model.predict(observation, deterministic=True)
    actual, _ = loaded.predict(observation, deterministic=True)
    np.testing.assert_array_equal(actual, expected)

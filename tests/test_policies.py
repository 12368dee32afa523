"""Policy resolution and checkpoint I/O: atomic, pickle-free, clear errors."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
import torch

import mjland
from mjland import controllers, policies
from mjland.policies import PolicyError

_TASK = "ship_landing/vertical"


def _observation():
    env = mjland.load("ship_landing", "vertical", {"random": 0})
    return env.reset().observation


def _mlp_checkpoint(path, seed=0, kind="continuous"):
    torch.manual_seed(seed)
    keys = list(_observation())
    sizes = [6, 16, 1 if kind == "continuous" else 3]
    network = policies.build_mlp(sizes, "tanh")
    action = {"kind": "continuous", "low": [-1.0], "high": [1.0]}
    if kind == "discrete":
        action = {"kind": "discrete"}
    metadata = {
        "task": _TASK,
        "policy": {
            "observation_keys": keys,
            "network": {"sizes": sizes, "activation": "tanh"},
            "action": action,
        },
    }
    tensors = {f"policy.{k}": v for k, v in network.state_dict().items()}
    tensors["critic.weight"] = torch.zeros(2, 2)
    return policies.save_checkpoint(path, tensors, metadata), network


def test_baseline_names_resolve_to_the_tasks_controller():
    assert isinstance(policies.resolve("pid", _TASK), controllers.VerticalLandingPID)
    assert isinstance(policies.resolve("scripted", _TASK), controllers.VerticalLandingPID)


def test_random_policy_is_reproducible_per_episode_seed():
    env = mjland.load("ship_landing", "vertical", {"random": 0})
    observation = env.reset().observation
    first, second = policies.resolve("random", _TASK), policies.resolve("random", _TASK)
    first.reset(env, 3)
    second.reset(env, 3)
    a = [first(observation) for _ in range(5)]
    b = [second(observation) for _ in range(5)]
    np.testing.assert_array_equal(a, b)
    assert all(-1.0 <= x[0] <= 1.0 for x in a)


def test_module_callable_wraps_a_users_function():
    policy = policies.resolve("numpy:zeros_like", _TASK)
    assert isinstance(policy, policies.FunctionPolicy)


def test_checkpoint_round_trip_keeps_tensors_metadata_and_greedy_actions(tmp_path):
    path, network = _mlp_checkpoint(tmp_path / "policy.safetensors")
    tensors, metadata = policies.load_checkpoint(path)
    assert metadata["task"] == _TASK
    torch.testing.assert_close(tensors["policy.0.weight"], network.state_dict()["0.weight"])
    policy = policies.resolve(str(path), _TASK)
    observation = _observation()
    flat = torch.as_tensor(
        np.concatenate([np.ravel(v) for v in observation.values()]), dtype=torch.float32
    )
    expected = np.tanh(network(flat).detach().numpy())
    np.testing.assert_allclose(policy(observation), expected, rtol=1e-6)


def test_discrete_checkpoint_acts_with_argmax(tmp_path):
    path, network = _mlp_checkpoint(tmp_path / "q.safetensors", kind="discrete")
    observation = _observation()
    flat = torch.as_tensor(
        np.concatenate([np.ravel(v) for v in observation.values()]), dtype=torch.float32
    )
    action = policies.resolve(str(path), _TASK)(observation)
    assert int(action) == int(torch.argmax(network(flat)))


def test_checkpoint_file_holds_no_pickle(tmp_path):
    path, _ = _mlp_checkpoint(tmp_path / "policy.safetensors")
    header_size = int.from_bytes(path.read_bytes()[:8], "little")
    header = json.loads(path.read_bytes()[8 : 8 + header_size])
    assert "mjland" in header["__metadata__"]
    assert b"\x80\x04" not in path.read_bytes()[: 8 + header_size]  # no pickle protocol marker


def test_failed_write_leaves_the_previous_checkpoint_intact(tmp_path, monkeypatch):
    path, _ = _mlp_checkpoint(tmp_path / "policy.safetensors", seed=0)
    before = path.read_bytes()

    def crash(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", crash)
    with pytest.raises(OSError, match="disk full"):
        _mlp_checkpoint(tmp_path / "policy.safetensors", seed=1)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["policy.safetensors"]


def test_missing_checkpoint_is_a_clear_error(tmp_path):
    with pytest.raises(PolicyError, match="not found"):
        policies.resolve(str(tmp_path / "none.safetensors"), _TASK)


def test_truncated_checkpoint_is_a_clear_error(tmp_path):
    path, _ = _mlp_checkpoint(tmp_path / "policy.safetensors")
    path.write_bytes(path.read_bytes()[:-10])
    with pytest.raises(PolicyError, match="corrupt checkpoint"):
        policies.resolve(str(path), _TASK)


def test_checkpoint_for_another_task_is_refused(tmp_path):
    path, _ = _mlp_checkpoint(tmp_path / "policy.safetensors")
    with pytest.raises(PolicyError, match="is for task"):
        policies.CheckpointPolicy(path, "ship_landing/full")

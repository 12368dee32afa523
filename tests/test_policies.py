"""Policy resolution and checkpoint I/O: atomic, pickle-free, clear errors."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
import torch

import mjland
from mjland import policies
from mjland.policies import PolicyError
from mjland.tasks.ship_landing.baseline import VerticalLandingPID

_TASK = "ship_landing/vertical"


def _observation():
    env = mjland.load("ship_landing", "vertical", {"random": 0})
    return env.reset().observation


def _inputs(observation):
    return [torch.as_tensor(value) for value in observation.values()]


def _mlp_checkpoint(path, seed=0, kind="continuous"):
    torch.manual_seed(seed)
    observation = _observation()
    spec = {
        "inputs": [[key, list(value.shape), 1.0] for key, value in observation.items()],
        "hidden": [16],
        "activation": "tanh",
        "outputs": 1 if kind == "continuous" else 3,
    }
    network = policies.build_network(spec)
    action = {"kind": "continuous", "low": [-1.0], "high": [1.0]}
    if kind == "discrete":
        action = {"kind": "discrete"}
    metadata = {
        "task": _TASK,
        "policy": {"observation_keys": list(observation), "network": spec, "action": action},
    }
    tensors = {f"policy.{k}": v for k, v in network.state_dict().items()}
    tensors["critic.weight"] = torch.zeros(2, 2)
    return policies.save_checkpoint(path, tensors, metadata), network


def test_baseline_names_resolve_to_the_tasks_controller():
    assert isinstance(policies.resolve("pid", _TASK), VerticalLandingPID)
    assert isinstance(policies.resolve("scripted", _TASK), VerticalLandingPID)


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
    weight = "mlp.0.weight"
    torch.testing.assert_close(tensors[f"policy.{weight}"], network.state_dict()[weight])
    policy = policies.resolve(str(path), _TASK)
    observation = _observation()
    expected = np.tanh(network(*_inputs(observation)).detach().numpy())
    np.testing.assert_allclose(policy(observation), expected, rtol=1e-6)


def test_discrete_checkpoint_acts_with_argmax(tmp_path):
    path, network = _mlp_checkpoint(tmp_path / "q.safetensors", kind="discrete")
    observation = _observation()
    action = policies.resolve(str(path), _TASK)(observation)
    assert int(action) == int(torch.argmax(network(*_inputs(observation))))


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


def _depth_spec(head="dueling"):
    return {
        "inputs": [["depth", [84, 84], 0.05], ["target_offset", [3], 1.0], ["distance", [1], 1.0]],
        "cnn": {"channels": [8, 16], "kernels": [8, 4], "strides": [4, 2]},
        "hidden": [32],
        "activation": "relu",
        "head": head,
        "outputs": 5,
    }


def _depth_observation(seed=0):
    random = np.random.RandomState(seed)
    return {
        "depth": random.uniform(0, 20, (84, 84)).astype(np.float32),
        "target_offset": random.normal(size=3),
        "distance": np.array([8.0]),
    }


@pytest.mark.parametrize("head", ["linear", "dueling"])
def test_cnn_and_dueling_networks_are_rebuilt_from_checkpoint_metadata(tmp_path, head):
    torch.manual_seed(0)
    spec = _depth_spec(head)
    network = policies.build_network(spec)
    keys = [entry[0] for entry in spec["inputs"]]
    metadata = {
        "task": "intercept/depth",
        "policy": {"observation_keys": keys, "network": spec, "action": {"kind": "discrete"}},
    }
    tensors = {f"policy.{k}": v for k, v in network.state_dict().items()}
    path = policies.save_checkpoint(tmp_path / "q.safetensors", tensors, metadata)
    rebuilt = policies.resolve(str(path), "intercept/depth")
    original = policies.NetworkPolicy(network, keys, {"kind": "discrete"})
    for seed in range(5):
        observation = _depth_observation(seed)
        np.testing.assert_allclose(rebuilt.values(observation), original.values(observation))
        assert int(rebuilt(observation)) == int(original(observation))


def test_dueling_head_centres_the_advantages():
    network = policies.build_network(_depth_spec("dueling"))
    inputs = [torch.as_tensor(v)[None] for v in _depth_observation().values()]
    features = network.mlp(
        torch.cat([network.cnns[0](inputs[0].float()[:, None] * 0.05), *inputs[1:]], -1).float()
    )
    expected = network.value(features) + network.advantage(features)
    expected = expected - network.advantage(features).mean(-1, keepdim=True)
    torch.testing.assert_close(network(*inputs), expected)


def test_networks_keep_leading_batch_dimensions():
    network = policies.build_network(_depth_spec())
    batch = [torch.as_tensor(v).expand(2, 3, *np.shape(v)) for v in _depth_observation().values()]
    assert network(*batch).shape == (2, 3, 5)


def test_state_trees_round_trip_through_tensors_and_json():
    tree = {"step": 3, 0: {"exp_avg": torch.ones(2)}, "rng": ("MT19937", np.arange(3), 1.5)}
    encoded, tensors = policies.pack_state(tree, "s")
    json.dumps(encoded)  # the non-tensor side is plain JSON
    restored = policies.unpack_state(encoded, tensors)
    assert restored["step"] == 3 and restored["rng"][0] == "MT19937"
    torch.testing.assert_close(restored[0]["exp_avg"], torch.ones(2))
    np.testing.assert_array_equal(restored["rng"][1], np.arange(3))


def _constant_network(values):
    import torch

    class Constant(torch.nn.Module):
        def __init__(self):
            super().__init__()
            self.calls = 0

        def forward(self, x):
            self.calls += 1
            return torch.tensor(values, dtype=torch.float32)

    return Constant()


def test_a_policy_trained_at_a_longer_control_step_holds_each_action():
    from mjland import tasks

    env = tasks.load("rocket", "discrete", {"random": 0})  # 0.02 s control step
    network = _constant_network([0.0, 0.0, 0.0, 1.0])
    policy = policies.NetworkPolicy(network, ["pad"], {"kind": "discrete"}, "net", 0.06)
    time_step = env.reset()
    policy.reset(env, 0)
    actions = [int(policy(time_step.observation)) for _ in range(7)]
    assert actions == [3] * 7 and network.calls == 3  # acts at steps 0, 3, 6
    policy.reset(env, 1)
    policy(time_step.observation)
    assert network.calls == 4  # a new episode acts at once
    env.physics.free()


def test_a_control_step_that_is_not_a_whole_multiple_is_refused():
    from mjland import tasks

    env = tasks.load("rocket", "discrete", {"random": 0})
    policy = policies.NetworkPolicy(
        _constant_network([0.0, 1.0]), ["pad"], {"kind": "discrete"}, "net", 0.05
    )
    with pytest.raises(policies.PolicyError, match="whole multiple"):
        policy.reset(env, 0)
    env.physics.free()


def test_a_held_policy_also_resets_on_a_gymnasium_env():
    import gymnasium

    env = gymnasium.make("mjland/RocketDiscrete-v0")
    observation, _ = env.reset(seed=0)
    network = _constant_network([0.0, 0.0, 1.0, 0.0])
    policy = policies.NetworkPolicy(network, ["pad"], {"kind": "discrete"}, "net", 0.04)
    policy.reset(env, 0)
    assert [int(policy(observation)) for _ in range(4)] == [2] * 4 and network.calls == 2
    env.close()

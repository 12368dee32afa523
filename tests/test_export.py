"""Exported policies (ONNX, TorchScript): every shipped policy exported in both formats gives
the safetensors policy's outcomes on its card's first episodes, with actions within float32
rounding of the checkpoint's; the files carry their layout, match the card's checksums, and
bad files or requests get one clear error."""

import json
import subprocess
import sys

import numpy as np
import pytest
import torch

from mjland import evaluation, policies
from mjland.policies import export
from mjland.train import release

CARDS = sorted(release.PRETRAINED.glob("*.json"))
_EPISODES = 5  # (episodes) of each card replayed by each exported file
_ACTION_TOLERANCE = 1e-5  # float32 graph against the checkpoint's float32 net, float64 mapping


def _card(path):
    return json.loads(path.read_text())


# Cards whose closed loop runs through rendered images and a marginal policy: there a 1e-7
# difference of one action (TorchScript's) already flies another flight within an episode
# (measured: other outcomes in 2 of the first 5 episodes), so their files are held to the
# checkpoint's actions along the checkpoint's own flights instead of flying their own.
_CHAOTIC = {"ship_landing_vision"}


class _Compared:
    """Acts with an exported policy (or, `follow=True`, with the checkpoint's actions) and
    records how far the exported actions are from the checkpoint's on the same observations."""

    def __init__(self, exported, checkpoint, follow=False):
        self.exported, self.checkpoint, self.name = exported, checkpoint, exported.name
        self.largest, self.follow = 0.0, follow

    def reset(self, env, seed):
        self.exported.reset(env, seed)
        self.checkpoint.reset(env, seed)

    def __call__(self, observation):
        ours = self.exported(observation)
        theirs = self.checkpoint(observation)
        self.largest = max(self.largest, float(np.max(np.abs(np.asarray(ours, float) - theirs))))
        return theirs if self.follow else ours


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """Every shipped policy in both formats: {(card stem, format): (path, info)}."""
    folder = tmp_path_factory.mktemp("exported")
    files = {}
    for path in CARDS:
        card = _card(path)
        spec = release.policy_spec(card.get("variant"))
        for fmt, suffix in export.FORMATS.items():
            out = folder / f"{path.stem}{suffix}"
            source = policies.checkpoint_path(spec, card["task"])
            files[path.stem, fmt] = out, export.export(source, out, fmt, card["task"])
    return files


_CASES = [(path, fmt) for path in CARDS for fmt in export.FORMATS]


@pytest.mark.parametrize(("path", "fmt"), _CASES, ids=[f"{p.stem}-{f}" for p, f in _CASES])
def test_an_exported_policy_gives_the_checkpoints_outcomes_on_the_card_episodes(
    path, fmt, exported
):
    """The card's per-episode successes are the checkpoint's on these episodes (its replay is
    tests/test_pretrained.py); the exported file must give the same, acting on its own (a
    _CHAOTIC card's: along the checkpoint's flights, every action within the tolerance).
    benchmarks/export_latency.py prints the largest action differences."""
    card = _card(path)
    spec = release.policy_spec(card.get("variant"))
    file, _ = exported[path.stem, fmt]
    compared = _Compared(
        policies.resolve(str(file), card["task"]),
        policies.resolve(spec, card["task"]),
        follow=path.stem in _CHAOTIC,
    )
    seed = card["evaluation"]["seed"]
    report = evaluation.evaluate(card["task"], compared, episodes=_EPISODES, seed=seed)
    successes = "".join("1" if row["success"] else "0" for row in report["per_episode"])
    assert successes == card["evaluation"]["per_episode_success"][:_EPISODES]
    assert compared.largest < _ACTION_TOLERANCE, compared.largest


@pytest.mark.parametrize("path", CARDS, ids=[p.stem for p in CARDS])
def test_the_card_records_the_exports_checksums(path, exported):
    """ONNX export is reproducible byte for byte within a process; TorchScript's is from a
    fresh process (the CLI test below), since torch.jit renames a class traced twice."""
    recorded = _card(path)["exports"]
    assert set(recorded) == set(export.FORMATS)
    _, info = exported[path.stem, "onnx"]
    assert recorded["onnx"]["sha256"] == info["sha256"]
    assert recorded["onnx"]["file"] == f"{path.stem}.onnx"


def test_the_cli_exports_a_shipped_policy_as_its_card_says(tmp_path):
    card = _card(release.PRETRAINED / "rocket_gimbal.json")
    out = tmp_path / "rocket_gimbal.pt"
    command = [sys.executable, "-m", "mjland.cli", "export", "pretrained", "--task"]
    done = subprocess.run(
        [*command, "rocket/gimbal", "--format", "torchscript", "--out", str(out)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    assert export.file_sha256(out) == card["exports"]["torchscript"]["sha256"]
    assert card["exports"]["torchscript"]["sha256"] in done.stdout


@pytest.mark.parametrize("fmt", sorted(export.FORMATS))
def test_the_metadata_gives_the_observation_layout_units_and_action(fmt, exported):
    _, info = exported["rocket_gimbal", fmt]
    policy = policies.resolve(str(exported["rocket_gimbal", fmt][0]), "rocket/gimbal")
    assert policy.metadata == {k: v for k, v in info.items() if k not in ("format", "sha256")}
    layout = info["observation"]
    assert [entry["key"] for entry in layout] == ["rocket", "pad", "gimbal_angle"]
    assert [entry["start"] for entry in layout] == [0, 6, 8]
    assert info["observation_size"] == 9
    assert layout[0]["unit"] == "m, m/s, rad, rad/s"
    assert info["action"] == {
        "kind": "continuous",
        "low": [-1.0, -1.0],
        "high": [1.0, 1.0],
        "size": 2,
        "dtype": "float32",
    }
    assert info["control_timestep"] == 0.1  # held five of the task's 0.02 s steps
    assert len(info["source"]["tensors_sha256"]) == 64


@pytest.mark.parametrize("fmt", sorted(export.FORMATS))
def test_a_batch_of_observations_gives_a_batch_of_actions(fmt, exported):
    file, info = exported["rocket_discrete", fmt]
    run = policies.resolve(str(file), "rocket/discrete").graph
    batch = np.random.default_rng(0).normal(size=(5, info["observation_size"])).astype(np.float32)
    actions = run(batch)
    assert actions.shape == (5,) and actions.dtype == np.int64
    assert [int(run(row[None])[0]) for row in batch] == actions.tolist()


def test_bad_requests_and_files_raise_policy_errors(tmp_path, exported):
    with pytest.raises(policies.PolicyError, match="needs --task"):
        policies.checkpoint_path("pretrained")
    with pytest.raises(policies.PolicyError, match="unknown export format"):
        export.export(str(release.PRETRAINED / "rocket_gimbal.safetensors"), tmp_path / "x.bin")
    with pytest.raises(policies.PolicyError, match="checkpoint not found"):
        policies.checkpoint_path(str(tmp_path / "missing"))
    with pytest.raises(policies.PolicyError, match="is for task 'rocket/gimbal'"):
        export.export(
            release.PRETRAINED / "rocket_gimbal.safetensors",
            tmp_path / "x.onnx",
            task="rocket/discrete",
        )
    for suffix in export.FORMATS.values():
        garbage = tmp_path / f"garbage{suffix}"
        garbage.write_bytes(b"not a model")
        with pytest.raises(policies.PolicyError, match="corrupt exported policy"):
            policies.resolve(str(garbage), "rocket/gimbal")
    with pytest.raises(policies.PolicyError, match="is for task 'rocket/gimbal'"):
        policies.resolve(str(exported["rocket_gimbal", "onnx"][0]), "rocket/discrete")


def test_the_cli_reports_bad_export_requests_in_one_line(tmp_path, capsys):
    from mjland import cli

    status = cli.main(["export", "pretrained", "--format", "onnx", "--out", str(tmp_path / "a")])
    assert status == 2
    assert capsys.readouterr().err.count("\n") == 1


def _checkpoint(path, task, spec, action):
    """A checkpoint of a fresh network of `spec` for `task` (seeded weights)."""
    torch.manual_seed(0)
    network = policies.build_network(spec)
    metadata = {
        "task": task,
        "policy": {
            "observation_keys": [entry[0] for entry in spec["inputs"]],
            "network": spec,
            "action": action,
        },
    }
    tensors = {f"policy.{k}": v for k, v in network.state_dict().items()}
    return policies.save_checkpoint(path, tensors, metadata)


_GAUSSIAN = {  # SAC's and PPO's head, with per-element offsets and scales
    "inputs": [
        ["rocket", [6], [1, 2, 3, 4, 5, 6], [0.5] * 6],
        ["pad", [2], 0.1],
        ["gimbal_angle", [1], 2.0],
    ],
    "hidden": [32, 32],
    "activation": "elu",
    "head": "gaussian",
    "outputs": 2,
}
_COLOUR = {  # a CNN on a colour image beside a depth image and a vector (the vision task)
    "inputs": [["rgb", [64, 64, 3], 1 / 255], ["depth", [64, 64], 0.025], ["attitude", [3], 1.0]],
    "cnn": {"channels": [8, 8], "kernels": [8, 4], "strides": [4, 2]},
    "hidden": [32],
    "outputs": 4,
}


@pytest.mark.parametrize("fmt", sorted(export.FORMATS))
@pytest.mark.parametrize(
    ("task", "spec", "low"),
    [("rocket/gimbal", _GAUSSIAN, [-1.0, -0.5]), ("ship_landing/vision", _COLOUR, [-1.0] * 4)],
    ids=["gaussian-head", "colour-cnn"],
)
def test_other_networks_export_with_the_checkpoints_actions(tmp_path, fmt, task, spec, low):
    action = {"kind": "continuous", "low": low, "high": [1.0] * len(low)}
    source = _checkpoint(tmp_path / "policy.safetensors", task, spec, action)
    out = tmp_path / f"policy{export.FORMATS[fmt]}"
    export.export(source, out, fmt)
    exported, checkpoint = policies.resolve(str(out), task), policies.resolve(str(source), task)
    rng = np.random.default_rng(1)
    for _ in range(5):
        observation = {
            key: (
                rng.integers(0, 256, shape, dtype=np.uint8)
                if key == "rgb"
                else rng.normal(size=shape) * 3
            )
            for key, shape, *_ in spec["inputs"]
        }
        ours, theirs = exported.act(observation), checkpoint.act(observation)
        assert np.max(np.abs(ours - theirs)) < _ACTION_TOLERANCE
        assert np.all(ours >= low) and np.all(ours <= 1.0)

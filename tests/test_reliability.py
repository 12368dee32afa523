"""Reliability: every bad input one clear error, divergence a defined ending, files whole.

The bad-input classes below are the ones docs/reliability.md lists (a test checks that the two
agree): each is a command line or a call and the one line, or the error, it must give.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import gymnasium
import numpy as np
import pytest
import torch

import mjland
from mjland import cli, evaluation, policies, tasks
from mjland.envs.batch import BatchedEnv
from mjland.tasks.base import REASONS

ROOT = Path(__file__).resolve().parents[1]
PRETRAINED = ROOT / "train" / "pretrained"
_TINY = [  # a run of one batch, one update and one evaluation episode
    "collector.total_frames=1024",
    "collector.frames_per_batch=1024",
    "collector.init_random_frames=0",
    "replay_buffer.batch_size=32",
    "optim.updates_per_batch=1",
    "demonstrations.episodes=0",
    "eval.episodes=1",
    "eval.interval=0",
    "logger.tensorboard=false",
]


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """The files the bad-input cases point at: corrupt policies, a finished run, a plain file."""
    folder = tmp_path_factory.mktemp("bad")
    rng = np.random.default_rng(0)
    (folder / "random.safetensors").write_bytes(rng.bytes(4096))
    (folder / "json.safetensors").write_text(json.dumps({"weights": [1, 2, 3]}))
    (folder / "random.onnx").write_bytes(rng.bytes(4096))
    (folder / "random.pt").write_bytes(rng.bytes(4096))
    flipped = bytearray((PRETRAINED / "rocket_gimbal.safetensors").read_bytes())
    flipped[-100] ^= 0x01  # one bit of the last layer's weights
    (folder / "flipped.safetensors").write_bytes(bytes(flipped))
    tensors, metadata = policies.load_checkpoint(PRETRAINED / "rocket_gimbal.safetensors")
    policies.save_checkpoint(folder / "list.safetensors", tensors, {"policy": metadata["policy"]})
    header = metadata["policy"]
    del header["action"]["low"]
    policies.save_checkpoint(folder / "nobounds.safetensors", tensors, {"policy": header})
    # Checkpoints whose task is relabelled: what a user's hand-edited or mixed-up file holds.
    for source, task, name in (
        ("intercept_depth", "intercept/depth_wide", "other_observation"),
        ("rocket_discrete", "rocket/gimbal", "other_action"),
    ):
        tensors, metadata = policies.load_checkpoint(PRETRAINED / f"{source}.safetensors")
        policies.save_checkpoint(
            folder / f"{name}.safetensors", tensors, {**metadata, "task": task}
        )
    (folder / "plain").write_text("not a folder\n")
    run = folder / "run"
    cli.main(["train", "rocket_gimbal_ddpg", "--out", str(run), *_TINY])
    corrupt = folder / "corrupt_run"
    shutil.copytree(run, corrupt)
    (corrupt / "checkpoint.safetensors").write_bytes(rng.bytes(2048))
    (folder / "policy_raises.py").write_text(
        "def act(observation):\n    raise ZeroDivisionError('the policy divided by zero')\n"
    )
    return folder


def _list_metadata_checkpoint(folder: Path) -> Path:
    """A checkpoint whose metadata JSON is a list (written by hand: mjland refuses to)."""
    from safetensors.torch import save_file

    path = folder / "listmeta.safetensors"
    tensors, _ = policies.load_checkpoint(PRETRAINED / "rocket_gimbal.safetensors")
    if not path.exists():
        save_file(tensors, path, metadata={"mjland": json.dumps([1, 2])})
    return path


# (class, argv with {tmp} for the files folder, the fragment the one line holds)
BAD_COMMAND_LINES = [
    ("unknown command", ["fly"], "invalid choice"),
    ("unknown domain", ["eval", "boat/vertical"], "unknown domain 'boat'"),
    ("unknown task", ["eval", "ship_landing/vert"], "unknown task 'ship_landing/vert'"),
    ("task name without a slash", ["eval", "rocket"], "DOMAIN/TASK"),
    ("unknown task kwarg", ["eval", "rocket/gimbal", "--task-kwarg", "waves=3"], "unknown"),
    ("task kwarg not KEY=VALUE", ["eval", "rocket/gimbal", "--task-kwarg", "wind"], "KEY=VALUE"),
    (
        "task kwarg of the wrong type",
        ["eval", "ship_landing/vertical", "--task-kwarg", "hs=tall"],
        "hs must be a number",
    ),
    (
        "task kwarg out of range",
        ["eval", "rocket/gimbal", "--task-kwarg", "pad_speed=1e9"],
        "pad_speed must be a number within [0, 5], got 1000000000.0",
    ),
    (
        "task kwarg not finite",
        ["eval", "rocket/gimbal", "--task-kwarg", "mass_scale=.nan"],
        "mass_scale must be a number within",
    ),
    (
        "integer task kwarg given a fraction",
        ["eval", "intercept/state", "--task-kwarg", "obstacles=2.5"],
        "obstacles must be an integer",
    ),
    (
        "task kwarg choice unknown",
        ["eval", "intercept/state", "--task-kwarg", "target=orbit"],
        "target must be one of hover, waypoints, evade",
    ),
    ("unknown policy", ["eval", "rocket/gimbal", "--policy", "greedy"], "unknown policy"),
    (
        "policy file missing",
        ["eval", "rocket/gimbal", "--policy", "no/such.safetensors"],
        "not found",
    ),
    (
        "policy file of random bytes",
        ["eval", "rocket/gimbal", "--policy", "{tmp}/random.safetensors"],
        "corrupt checkpoint",
    ),
    (
        "policy file that is JSON",
        ["eval", "rocket/gimbal", "--policy", "{tmp}/json.safetensors"],
        "corrupt checkpoint",
    ),
    (
        "policy file with a flipped bit",
        ["eval", "rocket/gimbal", "--policy", "{tmp}/flipped.safetensors"],
        "do not match the checksum",
    ),
    (
        "policy metadata that is a list",
        ["eval", "rocket/gimbal", "--policy", "{tmp}/listmeta.safetensors"],
        "corrupt checkpoint",
    ),
    (
        "policy without its action bounds",
        ["eval", "rocket/gimbal", "--policy", "{tmp}/nobounds.safetensors"],
        "low",
    ),
    (
        "policy of another task",
        ["eval", "rocket/gimbal", "--policy", str(PRETRAINED / "rocket_discrete.safetensors")],
        "is for task 'rocket/discrete', not 'rocket/gimbal'",
    ),
    (
        "policy of another observation size",
        ["eval", "intercept/depth_wide", "--policy", "{tmp}/other_observation.safetensors"],
        "reads 'depth' of shape [84, 84], this task observes [144, 256]",
    ),
    (
        "policy of another action kind",
        ["eval", "rocket/gimbal", "--policy", "{tmp}/other_action.safetensors"],
        "gives discrete actions",
    ),
    (
        "exported policy file of random bytes",
        ["eval", "rocket/gimbal", "--policy", "{tmp}/random.onnx"],
        "corrupt exported policy",
    ),
    (
        "TorchScript file of random bytes",
        ["eval", "rocket/gimbal", "--policy", "{tmp}/random.pt"],
        "corrupt exported policy",
    ),
    ("exported policy missing", ["eval", "rocket/gimbal", "--policy", "no/such.onnx"], "not found"),
    (
        "export of a shipped policy without its task",
        ["export", "pretrained", "--format", "onnx", "--out", "{tmp}/a.onnx"],
        "pretrained needs --task",
    ),
    (
        "export path of another kind",
        [
            "export",
            "pretrained",
            "--task",
            "rocket/gimbal",
            "--format",
            "onnx",
            "--out",
            "{tmp}/a.pt",
        ],
        "expected .onnx",
    ),
    (
        "export of an unknown format",
        ["export", "pretrained", "--task", "rocket/gimbal", "--format", "tflite", "--out", "a"],
        "invalid choice",
    ),
    (
        "no pretrained policy",
        ["eval", "intercept/depth_wide", "--policy", "pretrained"],
        "pretrained",
    ),
    (
        "policy module missing",
        ["eval", "rocket/gimbal", "--policy", "nosuchmodule:act"],
        "cannot import",
    ),
    ("episodes zero", ["eval", "rocket/gimbal", "--episodes", "0"], "episodes must be >= 1"),
    ("episodes not a number", ["eval", "rocket/gimbal", "--episodes", "many"], "invalid int"),
    ("seed negative", ["eval", "rocket/gimbal", "--seed", "-1"], "seed must be >= 0"),
    (
        "seeds past numpy's range",
        ["eval", "rocket/gimbal", "--seed", str(2**32 - 60), "--episodes", "100"],
        "run past numpy's last seed",
    ),
    (
        "report path of another kind",
        ["eval", "rocket/gimbal", "--out", "{tmp}/out.txt"],
        "expected .json or a folder",
    ),
    (
        "report folder that is a file",
        ["eval", "rocket/gimbal", "--out", "{tmp}/plain"],
        "is an existing file",
    ),
    (
        "video path of another kind",
        ["render", "rocket/gimbal", "--out", "{tmp}/a.avi"],
        "expected .mp4 or .gif",
    ),
    ("video path that is a folder", ["render", "rocket/gimbal", "--out", "{tmp}/run.mp4"], ""),
    (
        "still path of another kind",
        ["render", "rocket/gimbal", "--out", "{tmp}/a.mp4", "--still", "{tmp}/a.jpg"],
        "expected .png",
    ),
    (
        "output folder not writable",
        ["render", "rocket/gimbal", "--out", "{tmp}/a.mp4", "--still", "/proc/a.png"],
        "cannot write in /proc",
    ),
    (
        "output below a file",
        ["render", "rocket/gimbal", "--out", "{tmp}/plain/a.mp4"],
        "is a file, not a folder",
    ),
    ("frame rate zero", ["render", "rocket/gimbal", "--fps", "0"], "--fps must be a positive"),
    ("frame rate infinite", ["render", "rocket/gimbal", "--fps", "inf"], "--fps must be"),
    ("image size out of range", ["render", "rocket/gimbal", "--width", "0"], "--width must be"),
    ("unknown camera", ["render", "rocket/gimbal", "--camera", "nose"], "unknown camera 'nose'"),
    ("unknown recipe", ["train", "rocket_gimbal_a2c"], "unknown recipe"),
    ("recipe file missing", ["train", "no/such.yaml"], "recipe file not found"),
    ("unknown recipe key", ["train", "rocket_gimbal_ddpg", "optim.momentum=0.9"], "unknown"),
    ("override not KEY=VALUE", ["train", "rocket_gimbal_ddpg", "optim.lr"], "KEY=VALUE"),
    (
        "recipe value of the wrong type",
        ["train", "rocket_gimbal_ddpg", "optim.actor_lr=fast"],
        "optim.actor_lr must be a number",
    ),
    (
        "recipe value out of range",
        ["train", "rocket_discrete_dqn", "loss.gamma=5"],
        "loss.gamma must be >= 0 and <= 1",
    ),
    (
        "recipe integer given a fraction",
        ["train", "rocket_discrete_dqn", "collector.total_frames=1.5"],
        "collector.total_frames must be an integer",
    ),
    (
        "recipe switch not true or false",
        ["train", "rocket_discrete_dqn", "loss.double=maybe"],
        "loss.double must be true or false",
    ),
    (
        "recipe choice unknown",
        ["train", "rocket_discrete_dqn", "collector.backend=mpi"],
        "collector.backend must be one of local, ray",
    ),
    ("no recipe named", ["train"], "name a recipe"),
    (
        "shaping discount unlike the learner's",
        ["train", "rocket_gimbal_ddpg", "env.task_kwargs={reward: potential, discount: 0.9}"],
        "env.task_kwargs.discount (0.9) must equal loss.gamma",
    ),
    (
        "recipe count zero",
        ["train", "rocket_discrete_dqn", "collector.frames_per_batch=0"],
        "collector.frames_per_batch must be >= 1",
    ),
    (
        "recipe layer of no units",
        ["train", "rocket_discrete_dqn", "network.hidden=[0]"],
        "network.hidden must be >= 1 (each element)",
    ),
    ("unknown network preset", ["train", "rocket_discrete_dqn", "network.hidden=V9"], "preset"),
    (
        "training seed among the evaluation seeds",
        ["train", "rocket_discrete_dqn", "seed=5"],
        "seed must be >= 1073741824",
    ),
    (
        "recipe evaluation of no episodes",
        ["train", "rocket_discrete_dqn", "eval.episodes=0"],
        "eval.episodes must be >= 1",
    ),
    (
        "--out beside --resume",
        ["train", "--resume", "{tmp}/run", "--out", "{tmp}/elsewhere"],
        "--out cannot be used with --resume",
    ),
    ("resume a folder that is no run", ["train", "--resume", "{tmp}"], "cannot resume"),
    ("resume a finished run", ["train", "--resume", "{tmp}/run"], "already trained 1024 frames"),
    (
        "resume a corrupt checkpoint",
        ["train", "--resume", "{tmp}/corrupt_run", "collector.total_frames=4096"],
        "corrupt checkpoint",
    ),
    (
        "train into a folder that holds a run",
        ["train", "rocket_gimbal_ddpg", "--out", "{tmp}/run"],
        "already holds a run",
    ),
    (
        "init-from a missing run",
        ["train", "rocket_discrete_dqn", "--init-from", "{tmp}/nothing"],
        "no such run folder or checkpoint file",
    ),
    (
        "init-from beside --resume",
        ["train", "--resume", "{tmp}/run", "--init-from", "pretrained"],
        "--init-from starts a new run",
    ),
    ("suite task unknown", ["suite", "--tasks", "rocket/nope"], "unknown task 'rocket/nope'"),
    ("suite policy kind unknown", ["suite", "--policies", "pid"], "unknown suite policy 'pid'"),
    (
        "suite condition unknown",
        ["suite", "--conditions", "storm"],
        "no selected task has the condition 'storm'",
    ),
    (
        "suite comparison that is no suite",
        ["suite", "--compare", "{tmp}/json.safetensors", "--results", "{tmp}/json.safetensors"],
        "is not a suite.json",
    ),
    (
        "suite results without --compare",
        ["suite", "--results", "{tmp}/json.safetensors"],
        "give --compare too",
    ),
    (
        "suite update with no suite to update",
        ["suite", "--tasks", "rocket/gimbal", "--out", "{tmp}/empty", "--update"],
        "no suite results at",
    ),
    ("unknown paper", ["reproduce", "rocketry"], "invalid choice: 'rocketry'"),
    ("two reproduction budgets", ["reproduce", "shipboard", "--train", "--quick"], "two budgets"),
]


@pytest.mark.parametrize(
    "argv, expected",
    [case[1:] for case in BAD_COMMAND_LINES],
    ids=[c[0] for c in BAD_COMMAND_LINES],
)
def test_bad_command_lines_exit_2_with_one_line(files, capsys, argv, expected):
    _list_metadata_checkpoint(files)
    (files / "run.mp4").mkdir(exist_ok=True)
    status = cli.main([part.replace("{tmp}", str(files)) for part in argv])
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert status == 2, err
    assert len(lines) == 1 and lines[0].startswith("mjland: error: "), err
    assert expected in lines[0]


def test_bad_input_fails_before_any_work(files, capsys):
    """An argument checked late would have written something first: nothing is written."""
    before = sorted(p.name for p in files.iterdir())
    for argv in (["render", "rocket/gimbal", "--out", f"{files}/v.mp4", "--still", "/proc/a.png"],):
        assert cli.main(argv) == 2
    assert sorted(p.name for p in files.iterdir()) == before


# -- Bad calls of the Python API. --------------------------------------------------------------


def _gimbal():
    env = tasks.load("rocket", "gimbal", {"random": 0})
    env.reset()
    return env


def _discrete():
    env = tasks.load("rocket", "discrete", {"random": 0})
    env.reset()
    return env


def _batched(num_envs=3, task="gimbal"):
    return BatchedEnv("rocket", task, num_envs, seed=0)


def _vector():
    env = gymnasium.make_vec(
        "mjland/RocketGimbal-v0", num_envs=2, vectorization_mode="vector_entry_point"
    )
    env.reset(seed=0)
    return env


def _step_batched(env, action):
    td = env.reset()
    td["action"] = action
    return env.step(td)


BAD_CALLS = [
    ("action of the wrong shape", lambda: _gimbal().step(np.zeros(5)), "shape (2,)"),
    ("action of two rows", lambda: _gimbal().step(np.zeros((2, 2))), "got shape (2, 2)"),
    ("action of text", lambda: _gimbal().step("up"), "expected an action of shape (2,)"),
    ("discrete action past the last", lambda: _discrete().step(7), "integer action 0-3"),
    ("discrete action negative", lambda: _discrete().step(-1), "got -1"),
    ("discrete action a fraction", lambda: _discrete().step(1.9), "got 1.9"),
    (
        "batched action of the wrong shape",
        lambda: _step_batched(_batched(), torch.zeros(3, 5)),
        "got shape (3, 5)",
    ),
    (
        "vector action of the wrong shape",
        lambda: _vector().step(np.zeros((4, 5))),
        "got shape (4, 5)",
    ),
    (
        "one-hot action all zeros",
        lambda: _step_batched(_batched(2, "discrete"), torch.zeros(2, 4)),
        "one 1 and 3 zeros",
    ),
    (
        "step a batched env before reset",
        lambda: _unreset_batched_step(),
        "call reset() before step()",
    ),
    (
        "step a vector env before reset",
        lambda: gymnasium.make_vec(
            "mjland/RocketGimbal-v0", num_envs=2, vectorization_mode="vector_entry_point"
        ).step(np.zeros((2, 2))),
        "call reset() before step()",
    ),
    ("zero worlds", lambda: _batched(0), "num_envs must be >= 1"),
    (
        "unknown environment kwarg",
        lambda: tasks.load("rocket", "gimbal", environment_kwargs={"time_limits": 3}),
        "time_limits",
    ),
    (
        "time limit not positive",
        lambda: tasks.load("rocket", "gimbal", environment_kwargs={"time_limit": -1}),
        "time_limit",
    ),
    (
        "evaluation seed as a task kwarg",
        lambda: mjland.evaluate("rocket/gimbal", "scripted", 1, task_kwargs={"random": 3}),
        "seed=",
    ),
    (
        "evaluation of a fractional episode count",
        lambda: mjland.evaluate("rocket/gimbal", "scripted", episodes=2.5),
        "episodes must be an integer",
    ),
    (
        "policy object for another task",
        lambda: mjland.evaluate(
            "ship_landing/vertical",
            policies.CheckpointPolicy(PRETRAINED / "rocket_gimbal.safetensors"),
            1,
        ),
        "does not observe",
    ),
]


def _unreset_batched_step():
    env = _batched()
    td = env.full_action_spec.zero()
    return env.step(td.update(env.full_observation_spec.zero()))


@pytest.mark.parametrize(
    "call, expected", [case[1:] for case in BAD_CALLS], ids=[c[0] for c in BAD_CALLS]
)
def test_bad_calls_raise_one_clear_error(call, expected):
    with pytest.raises((ValueError, RuntimeError)) as raised:
        call()
    assert expected in str(raised.value)
    assert not isinstance(raised.value, (AttributeError, IndexError, KeyError, TypeError))


def test_the_bad_input_classes_are_the_ones_the_docs_list():
    text = (ROOT / "docs" / "reliability.md").read_text()
    section = text.split("## Bad input", 1)[1].split("\n## ", 1)[0]
    listed = re.findall(r"^\| ([^|]+?) \|", section, flags=re.MULTILINE)
    listed = [name for name in listed if name not in ("class", "---")]
    classes = [case[0] for case in (*BAD_COMMAND_LINES, *BAD_CALLS)]
    assert sorted(listed) == sorted(classes)
    assert len(classes) >= 30


def test_evaluation_arguments_are_checked_before_any_episode():
    calls = []

    class Counting:
        name = "counting"

        def reset(self, env, seed):
            calls.append(seed)

        def __call__(self, observation):
            return np.zeros(2)

    with pytest.raises(evaluation.EvaluationError, match="run past numpy's last seed"):
        mjland.evaluate("rocket/gimbal", Counting(), episodes=100, seed=2**32 - 60)
    assert calls == []


def test_train_takes_its_overrides_before_or_after_its_options():
    before = cli._parse(["train", "rocket_gimbal_ddpg", "seed=1073741825", "--out", "r"])
    after = cli._parse(["train", "rocket_gimbal_ddpg", "--out", "r", "seed=1073741825"])
    assert before.overrides == after.overrides == ["seed=1073741825"]
    assert str(before.out) == str(after.out) == "r"


def test_numbers_users_write_are_numbers():
    from mjland.train import run as training

    _, recipe = training.load_recipe("rocket_gimbal_ddpg", ["optim.actor_lr=1e-4"])
    assert recipe.optim.actor_lr == 1e-4
    env = tasks.load("rocket", "gimbal", {"pad_speed": np.float32(0.5), "mass_scale": np.int64(2)})
    assert env.task.config.pad_speed == 0.5 and type(env.task.config.mass_scale) is float
    env.close()
    assert cli._task_kwargs(["pad_speed=1e0", "reward=plain"]) == {
        "pad_speed": 1.0,
        "reward": "plain",
    }


def test_evaluate_works_when_called_twice():
    for _ in range(2):
        assert mjland.evaluate("rocket/gimbal", "scripted", episodes=1)["episodes"] == 1


# -- Divergence: a defined ending. ----------------------------------------------------------


def _assert_finite(observation):
    for key, value in observation.items():
        assert np.all(np.isfinite(np.asarray(value, dtype=np.float64))), key


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_a_non_finite_action_ends_the_episode_as_diverged(value):
    env = _gimbal()
    time_step = env.step(np.array([0.5, value]))
    assert time_step.last() and time_step.discount == 0.0
    assert env.task.outcome(env.physics)["reason"] == "physics_diverged"
    _assert_finite(time_step.observation)
    time_step = env.reset()
    assert time_step.first()
    _assert_finite(env.step(np.zeros(2)).observation)
    env.close()


def test_a_nan_discrete_action_ends_the_episode_as_diverged():
    env = _discrete()
    time_step = env.step(np.nan)
    assert time_step.last() and time_step.discount == 0.0
    assert env.task.outcome(env.physics)["reason"] == "physics_diverged"
    env.close()


def test_a_blown_up_state_ends_the_episode_as_diverged():
    env = tasks.load("ship_landing", "full", {"random": 0})
    env.reset()
    env.physics.data.qvel[:] = 1e11
    time_step = env.step(np.zeros(env.action_spec().shape))
    assert time_step.last() and time_step.discount == 0.0
    assert env.task.outcome(env.physics)["reason"] == "physics_diverged"
    _assert_finite(time_step.observation)
    assert env.reset().first()
    env.close()


def test_a_nan_model_parameter_ends_the_episode_as_diverged():
    env = tasks.load("intercept", "state", {"random": 0})
    env.reset()
    env.physics.model.body_mass[1] = np.nan
    time_step = env.step(0)
    assert time_step.last() and time_step.discount == 0.0
    assert env.task.outcome(env.physics)["reason"] == "physics_diverged"
    _assert_finite(time_step.observation)
    env.close()


def test_gymnasium_and_torchrl_report_a_nan_action_as_diverged():
    gym_env = gymnasium.make("mjland/RocketGimbal-v0")
    gym_env.reset(seed=0)
    observation, _, terminated, truncated, info = gym_env.step(np.array([np.nan, 0.0]))
    assert terminated and not truncated and info["outcome"]["reason"] == "physics_diverged"
    _assert_finite(observation)
    gym_env.close()
    for env in (
        mjland.make_torchrl("rocket", "gimbal"),
        mjland.make_torchrl("rocket", "gimbal", num_envs=2, backend="dm_control"),
    ):
        td = env.reset()
        td["action"] = torch.full(env.action_spec.shape, float("nan"))
        out = env.step(td)["next"]
        assert out["terminated"].all() and out["done"].all()
        assert {REASONS[int(r)] for r in out["reason"].reshape(-1)} == {"physics_diverged"}
        assert torch.isfinite(out["rocket"]).all()
        env.close()


def test_one_diverged_world_ends_alone_in_the_batched_env():
    env = _batched(3)
    td = env.reset()
    action = torch.zeros(3, 2)
    action[1, 0] = float("nan")
    td["action"] = action
    out = env.step(td)["next"]
    assert out["terminated"].reshape(-1).tolist() == [False, True, False]
    assert REASONS[int(out["reason"][1])] == "physics_diverged"
    assert torch.isfinite(out["rocket"]).all()
    td = env.reset()
    env.core.sim.qvel[2] = 1e11  # the third world blows up in the next step
    td["action"] = torch.zeros(3, 2)
    out = env.step(td)["next"]
    assert out["terminated"].reshape(-1).tolist() == [False, False, True]
    assert torch.isfinite(out["rocket"]).all()
    env.close()


def test_continuous_actions_out_of_range_are_clipped_to_the_spec():
    clipped, held = _gimbal(), _gimbal()
    a = clipped.step(np.array([7.0, -3.0])).observation
    b = held.step(np.array([1.0, -1.0])).observation
    for key in a:
        np.testing.assert_array_equal(a[key], b[key])


# -- Files: whole, readable, cleaned up. --------------------------------------------------------


def _write_limited(argv: list[str], limit: int, cwd: Path) -> subprocess.CompletedProcess:
    """Runs the command with files limited to `limit` bytes (what a full disk does to a write)."""
    script = textwrap.dedent(
        f"""
        import resource, signal, sys
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, ({limit}, {limit}))
        from mjland import cli
        sys.exit(cli.main({argv!r}))
        """
    )
    return subprocess.run(
        [sys.executable, "-c", script], cwd=cwd, capture_output=True, text=True, timeout=300
    )


def test_a_failed_write_is_one_line_naming_the_file_and_leaves_nothing(tmp_path):
    result = _write_limited(
        ["eval", "rocket/gimbal", "--policy", "scripted", "--episodes", "2", "--out", "r.json"],
        20000,
        tmp_path,
    )
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 1, result.stderr
    assert len(lines) == 1 and "cannot write" in lines[0] and "File too large" in lines[0]
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_a_failed_checkpoint_write_stops_training_with_one_line(tmp_path):
    result = _write_limited(
        ["train", "rocket_gimbal_ddpg", *_TINY, "--out", "run"], 200_000, tmp_path
    )
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 1, result.stderr
    assert re.search(r"cannot write run/\S+\.safetensors: .*File too large", lines[-1]), lines
    assert not [p for p in (tmp_path / "run").iterdir() if ".tmp" in p.name]


def test_a_loss_that_becomes_infinite_stops_training_with_one_line(tmp_path, capsys):
    argv = ["train", "rocket_gimbal_ddpg", *_TINY, "env.reward_scale=1e300"]
    assert cli.main([*argv, "--out", str(tmp_path / "run")]) == 1
    line = capsys.readouterr().err.strip().splitlines()[-1]
    assert "the loss became inf at 1024 frames: training diverged" in line


def test_outputs_take_the_users_umask(tmp_path, capsys):
    old = os.umask(0o022)
    try:
        argv = ["eval", "rocket/gimbal", "--policy", "scripted", "--episodes", "1"]
        assert cli.main([*argv, "--out", str(tmp_path / "r.json")]) == 0
        render_argv = ["render", "rocket/gimbal", "--policy", "scripted", "--fps", "5"]
        render_argv += ["--width", "64", "--height", "48"]
        video, still = tmp_path / "v.mp4", tmp_path / "s.png"
        assert cli.main([*render_argv, "--out", str(video), "--still", str(still)]) == 0
    finally:
        os.umask(old)
    for path in tmp_path.iterdir():
        assert path.stat().st_mode & 0o777 == 0o644, path


def test_a_module_policy_is_found_in_the_current_folder_and_its_errors_are_its_own(files):
    (files / "steady.py").write_text(
        "import numpy\ndef act(observation):\n    return numpy.zeros(2)\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    argv = ["eval", "rocket/gimbal", "--episodes", "1"]
    ok = subprocess.run(
        [sys.executable, "-m", "mjland.cli", *argv, "--policy", "steady:act"],
        cwd=files,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert ok.returncode == 0, ok.stderr
    bad = subprocess.run(
        [sys.executable, "-m", "mjland.cli", *argv, "--policy", "policy_raises:act"],
        cwd=files,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    lines = bad.stderr.strip().splitlines()
    assert bad.returncode == 1 and len(lines) == 1, bad.stderr
    assert "policy_raises:act raised ZeroDivisionError: the policy divided by zero" in lines[0]


def test_help_documents_debug_tracebacks_and_exit_statuses(capsys):
    with pytest.raises(SystemExit):
        cli.main(["--help"])
    out = capsys.readouterr().out
    assert "MJLAND_DEBUG=1" in out and "2 bad input" in out and "module:callable" in out


def test_closing_an_image_env_frees_its_renderers():
    dm = tasks.load("intercept", "depth", {"random": 0})
    gym_env = gymnasium.make("mjland/InterceptDepth-v0")
    torchrl_env = mjland.make_torchrl("intercept", "depth")
    for env, physics in (
        (dm, dm.physics),
        (gym_env, gym_env.unwrapped.dm_env.physics),
        (torchrl_env, torchrl_env._env.physics),
    ):
        env.reset()
        renderers = list(physics._renderers.values())
        assert renderers, "the depth task renders on reset"
        env.close()
        env.close()  # twice is harmless
        assert physics._renderers is None
        assert all(renderer.closed for renderer in renderers)

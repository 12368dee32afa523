"""DAgger from a privileged teacher: the teacher reads the true state from the physics, a round
labels every state flown with the teacher's action, and the recipe's actor learns from them."""

from __future__ import annotations

import csv

import numpy as np
import pytest
import torch
from tensordict.nn import TensorDictModule, TensorDictSequential
from torchrl.modules import TanhModule

from mjland import cli, tasks
from mjland.tasks.ship_landing import baseline
from mjland.train import dagger, ddpg, run
from mjland.train.config import Run

_TASK = "ship_landing/vision"
_SHORT = {"time_limit": 2.0, "control_timestep": 0.1}  # 20 decisions
_SEED = 12


class _GentleFullPID(baseline.FullLandingPID):
    """The full task's PID within the teacher's limits, on the observations it is given."""

    _MAX_TILT = baseline.TeacherLandingPID._MAX_TILT
    _MAX_VXY = baseline.TeacherLandingPID._MAX_VXY


def _run(tmp_path, overrides=()) -> Run:
    _, cfg = run.load_recipe(
        "ship_landing_vision_ddpg",
        ["env.environment_kwargs={time_limit: 2.0, control_timestep: 0.1}", *overrides],
    )
    return Run("ship_landing_vision_ddpg", cfg, tmp_path, torch.device("cpu"))


def test_the_teacher_flies_the_vision_task_as_the_pid_flies_the_full_task_it_hides():
    """Seeded alike, ship_landing/vision and ship_landing/full hold the same physics; the
    teacher on the vision env (images, no relative fix) acts as the PID does on the full
    task's observations: it reads them from the physics, not from what it is given."""
    vision = tasks.load("ship_landing", "vision", {"random": _SEED}, _SHORT)
    full = tasks.load("ship_landing", "full", {"random": _SEED}, _SHORT)
    teacher, pid = tasks.teacher("ship_landing", "vision"), _GentleFullPID()
    seen, known = vision.reset(), full.reset()
    teacher.reset(vision, _SEED)
    pid.reset(full, _SEED)
    assert "relative_position" not in seen.observation
    steps = 0
    while not seen.last():
        action = teacher({})  # nothing given: the physics is what it reads
        np.testing.assert_array_equal(action, pid(known.observation))
        seen, known = vision.step(action), full.step(action)
        steps += 1
    assert steps == 20 and known.last()


def test_tasks_without_a_teacher_say_which_have_one(capsys):
    with pytest.raises(ValueError, match="rocket/gimbal has no teacher.*ship_landing/vision"):
        tasks.teacher("rocket", "gimbal")
    assert cli.main(["eval", "rocket/gimbal", "--policy", "teacher", "--episodes", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no teacher" in err[0], err


def test_a_recipe_asking_for_a_teacher_the_task_lacks_fails_before_writing(tmp_path, capsys):
    folder = tmp_path / "run"
    argv = ["train", "rocket_gimbal_ddpg", "demonstrations.dagger_rounds=1", "--out", str(folder)]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "demonstrations: rocket/gimbal has no teacher" in err[0], err
    assert not folder.exists()


def test_a_teacher_round_follows_the_teacher_and_an_actor_round_labels_the_actors_states(
    tmp_path, tiny_policy
):
    """Round 0 flies the teacher's own flight (the same outcome as the teacher evaluated on
    that seed); a later round flies the actor, each of its states labelled with what the
    teacher would do there, not with what the actor did."""
    torch.manual_seed(0)
    recipe = _run(tmp_path)
    student = tiny_policy(_TASK, 2)
    labels = dagger.Labels(student.keys, torch.float16, ["depth"])
    own = dagger.fly(recipe, _SEED, student, labels, teacher_flies=True)
    env = tasks.load("ship_landing", "vision", {"random": _SEED, "reward": "scaled"}, _SHORT)
    teacher, time_step, steps = tasks.teacher("ship_landing", "vision"), env.reset(), 0
    teacher.reset(env, _SEED)
    while not time_step.last():
        time_step, steps = env.step(teacher(time_step.observation)), steps + 1
    assert own == env.task.outcome(env.physics)
    assert len(labels) == steps

    flown = dagger.fly(recipe, _SEED, student, labels, teacher_flies=False)
    batch = labels.sample(4096, torch.Generator().manual_seed(0))
    assert steps < len(labels) <= steps + 20  # the actor's flight: at most 20 decisions
    assert flown["reason"] in ("timeout", "crashed", "out_of_bounds")
    assert batch["depth"].dtype == torch.float32 and batch["depth"].shape[1:] == (64, 64, 2)
    assert batch["rgb"].dtype == torch.uint8 and batch["label"].shape[1:] == (4,)
    # every state of the actor's flight is labelled with the teacher's action, not its own
    actor_only = dagger.Labels(student.keys, torch.float16, ["depth"])
    dagger.fly(recipe, _SEED, student, actor_only, teacher_flies=False)
    rows = actor_only.sample(4 * len(actor_only), torch.Generator().manual_seed(0))
    for i in range(rows.shape[0]):
        acted = student.act({k: rows[k][i].numpy() for k in actor_only.keys})
        assert np.abs(acted - rows["label"][i].numpy()).max() > 1e-3


def test_training_on_the_labels_brings_the_actor_toward_the_teacher(tmp_path, tiny_policy):
    torch.manual_seed(0)
    recipe, student = _run(tmp_path), tiny_policy(_TASK, 2)
    labels = dagger.Labels(student.keys, torch.float16, ["depth"])
    dagger.fly(recipe, _SEED, student, labels, teacher_flies=True)
    actor = TensorDictSequential(
        TensorDictModule(student.network, in_keys=student.keys, out_keys=["param"]),
        TanhModule(in_keys=["param"], out_keys=["action"], low=-1.0, high=1.0),
    )
    # states from the labels the actor trains on: this measures the fit to them
    fitted = labels.sample(256, torch.Generator().manual_seed(1))

    def error() -> float:
        with torch.no_grad():
            action = actor(fitted.select(*student.keys))["action"]
        return float((action - fitted["label"]).pow(2).sum(dim=-1).mean())

    before = error()
    optimizer = torch.optim.Adam(student.network.parameters(), lr=1e-3)
    dagger.train_actor(actor, optimizer, labels, 200, 64, torch.Generator().manual_seed(0), "cpu")
    assert error() < 0.5 * before


def test_ddpg_starts_its_target_actor_from_what_dagger_made(tmp_path):
    """After DAgger the target actor holds the trained actor's weights, so DDPG's first value
    targets bootstrap from the policy DAgger made, not from the random initial one."""
    torch.manual_seed(0)
    overrides = [
        "demonstrations.dagger_rounds=1",
        "demonstrations.dagger_episodes=1",
        "demonstrations.dagger_updates=3",
    ]
    learner = ddpg.Learner(_run(tmp_path, overrides))
    loss = learner.loss
    initial = loss.actor_network_params.detach().clone()
    assert (loss.target_actor_network_params == initial).all()
    learner.pretrain(None)
    trained = loss.actor_network_params.detach()
    assert not (trained == initial).all()  # DAgger's updates moved the actor
    assert (loss.target_actor_network_params == trained).all()


def test_the_recipe_runs_dagger_before_its_first_frame_and_evaluates_what_it_made(tmp_path):
    folder = tmp_path / "run"
    argv = [
        "train",
        "ship_landing_vision_ddpg",
        "env.num_envs=2",
        "env.environment_kwargs={time_limit: 2.0, control_timestep: 0.1}",
        "collector.frames_per_batch=32",
        "collector.total_frames=32",
        "optim.updates_per_batch=1",
        "replay_buffer.batch_size=16",
        "replay_buffer.size=500",
        "eval.episodes=1",
        "demonstrations.episodes=1",
        "demonstrations.dagger_rounds=2",
        "demonstrations.dagger_episodes=1",
        "demonstrations.dagger_updates=2",
        "--out",
        str(folder),
    ]
    assert cli.main(argv) == 0
    scalars = folder / "logs" / "scalars"

    def rows(name):
        return [(int(s), float(v)) for s, v in csv.reader((scalars / f"{name}.csv").open())]

    # the teacher's flight of 20 decisions, then the actor's of at most 20
    ((step, count),) = rows("pretrain/dagger_labels")
    assert step == 0 and 20 < count <= 40
    assert [step for step, _ in rows("eval/success_rate")] == [0, 32]

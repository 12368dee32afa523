"""Training: every recipe trains on a tiny budget; checkpoints, resume, DQfD, PER, Ray."""

from __future__ import annotations

import copy
import csv
import math
import os
import shutil
import signal
import time

import numpy as np
import pytest
import torch
import yaml
from tensordict import TensorDict

from mjland import cli, evaluation, policies, tasks
from mjland.train import checkpoints, collect, config, ddpg, dqn, envs, loop, ppo, replay, run
from mjland.train.config import RecipeError, Run, TrainingError

# A few hundred frames and a handful of updates: enough to go through every stage of a run.
_TINY = [
    "collector.frames_per_batch=64",
    "collector.total_frames=192",
    "collector.init_random_frames=64",
    "optim.updates_per_batch=3",
    "replay_buffer.batch_size=16",
    "replay_buffer.size=2000",
    "eval.episodes=1",
    "logger.checkpoint_interval=128",
]
_TINY_BY_DOMAIN = {
    # intercept renders depth at about 60 frames/s: fewer frames
    "intercept": [
        "env.num_envs=2",
        "env.environment_kwargs={time_limit: 20.0}",
        "collector.frames_per_batch=32",
        "collector.total_frames=96",
        "collector.init_random_frames=32",
        "logger.checkpoint_interval=64",
    ],
    "rocket": ["env.num_envs=4"],
    "ship_landing": ["env.num_envs=4", "env.environment_kwargs={time_limit: 4.0}"],
}
_TINY_DQFD = ["dqfd.demo_episodes=1", "dqfd.pretrain_updates=3"]
_TINY_DDPGFD = ["demonstrations.episodes=1"]
_TINY_DAGGER = [
    "demonstrations.dagger_rounds=2",
    "demonstrations.dagger_episodes=1",
    "demonstrations.dagger_updates=2",
]


def _tiny(recipe: str) -> list[str]:
    _, cfg = run.load_recipe(recipe)
    domain = cfg.env.task.split("/")[0]
    extra = _TINY_DQFD if cfg.algorithm == "dqn" and cfg.dqfd.enabled else []
    if cfg.algorithm == "ddpg" and cfg.demonstrations.episodes:
        extra = _TINY_DDPGFD
    if cfg.algorithm == "ddpg" and cfg.demonstrations.dagger_rounds:
        extra = [*extra, *_TINY_DAGGER]
    if cfg.algorithm == "ppo":  # on-policy: no random frames, a buffer of one batch
        batch = 32 if domain == "intercept" else 64
        extra = ["collector.init_random_frames=0", f"replay_buffer.size={batch}"]
    return [*_TINY, *_TINY_BY_DOMAIN[domain], *extra]


def _scalars(run_dir, name):
    path = run_dir / "logs" / "scalars" / f"{name}.csv"
    return [(int(step), float(value)) for step, value in csv.reader(path.open())]


def _assert_demonstrations_kept(run_dir, collected):
    """The saved buffer starts with its protected demonstrations, then the collected frames."""
    tensors, metadata = policies.load_checkpoint(run_dir / "buffer.safetensors")
    demos = metadata["protected"]
    assert demos > 0 and metadata["length"] == demos + collected
    assert tensors["data/demo"][:demos].all() and not tensors["data/demo"][demos:].any()


def _one_line_error(capsys, argv, expected):
    status = cli.main(argv)
    err = capsys.readouterr().err
    assert status == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert expected in lines[0], lines[0]


REQUIRED_RECIPES = (
    "ship_landing_vertical_ddpg",
    "ship_landing_vertical_sac",
    "ship_landing_vertical_ppo",
    "ship_landing_vertical_ddpgfd",
    "ship_landing_full_ddpg",
    "ship_landing_vision_ddpg",
    "rocket_discrete_dqn",
    "rocket_discrete_double",
    "rocket_discrete_dueling",
    "rocket_discrete_per",
    "rocket_gimbal_ddpg",
    "rocket_gimbal_td3",
    "rocket_discrete_potential",
    "intercept_state_dqn",
    "intercept_depth_dqn",
    "intercept_depth_dqfd",
    "intercept_state_dqfd",
    "rocket_discrete_dqfd",
)


# -- Recipes. --------------------------------------------------------------------------------


def test_every_required_recipe_ships_and_validates():
    assert set(REQUIRED_RECIPES) <= set(run.recipe_names())
    for name in run.recipe_names():
        _, cfg = run.load_recipe(name)
        assert cfg.seed >= 2**30
        sections = {"env", "collector", "replay_buffer", "optim", "network", "logger", "eval"}
        assert sections <= set(config.to_mapping(cfg))


def test_recipe_switches_select_the_dqn_variants():
    flags = {
        name: run.load_recipe(name)[1]
        for name in ("rocket_discrete_double", "rocket_discrete_dueling", "rocket_discrete_per")
    }
    assert flags["rocket_discrete_double"].loss.double
    assert flags["rocket_discrete_dueling"].network.dueling
    assert flags["rocket_discrete_per"].replay_buffer.prioritized
    depth = run.load_recipe("intercept_depth_dqn")[1]
    assert depth.network.dueling and depth.replay_buffer.prioritized
    dqfd = run.load_recipe("intercept_depth_dqfd")[1]
    assert dqfd.dqfd.enabled and dqfd.loss.n_steps == 10
    assert dqfd.dqfd.margin == 0.8


def test_each_dqn_variant_recipe_is_the_dqn_recipe_with_its_one_switch():
    plain = config.to_mapping(run.load_recipe("rocket_discrete_dqn")[1])
    for name, switches in (
        ("rocket_discrete_double", [("loss", "double", False)]),
        ("rocket_discrete_dueling", [("network", "dueling", False)]),
        # prioritized replay and its beta schedule (which only prioritized replay reads)
        (
            "rocket_discrete_per",
            [("replay_buffer", "prioritized", False), ("replay_buffer", "beta_end", None)],
        ),
    ):
        variant = config.to_mapping(run.load_recipe(name)[1])
        for section, key, plain_value in switches:
            variant[section][key] = plain_value
        assert variant == plain, name


@pytest.mark.parametrize(
    "preset, sizes", [("V1", [128, 128]), ("V2", [256, 256]), ("V4", [512, 256, 128])]
)
def test_network_presets_are_the_rocket_papers_sizes(preset, sizes):
    _, cfg = run.load_recipe("rocket_discrete_dqn", [f"network.hidden={preset}"])
    assert config.hidden_sizes(cfg.network.hidden) == sizes


# -- Every recipe, end to end. ---------------------------------------------------------------


@pytest.mark.parametrize("recipe", REQUIRED_RECIPES)
def test_recipe_trains_on_a_tiny_budget_and_its_policy_evaluates(recipe, tmp_path, capsys):
    run_dir = tmp_path / "run"
    status = cli.main(["train", recipe, *_tiny(recipe), "--out", str(run_dir)])
    out = capsys.readouterr().out
    assert status == 0, out
    assert "frames/s" in out and "updates/s" in out
    saved = yaml.safe_load((run_dir / "recipe.yaml").read_text())
    frames = saved["collector"]["total_frames"]
    assert saved["recipe"] == recipe and frames in (96, 192)
    assert (run_dir / "learning_curve.png").stat().st_size > 1000
    losses = _scalars(run_dir, "train/loss")
    assert losses and all(math.isfinite(v) for _, v in losses)
    for name in ("success_rate", "return", "return_min", "return_max", "steps"):
        assert _scalars(run_dir, f"eval/{name}"), name
    _, metadata = policies.load_checkpoint(run_dir / "checkpoint.safetensors")
    assert metadata["frames"] == frames and metadata["task"] == saved["env"]["task"]
    assert metadata["fingerprint"] and metadata["versions"]["torchrl"]
    task = saved["env"]["task"]
    policy = str(run_dir / "policy.safetensors")
    status = cli.main(["eval", task, "--policy", policy, "--episodes", "1", "--seed", "3"])
    assert status == 0
    assert "success rate" in capsys.readouterr().out


@pytest.mark.parametrize(
    "recipe",
    [
        "ship_landing_vertical_ddpg",  # TD3
        "ship_landing_vertical_ddpgfd",  # demonstrations, stacked as the env stacks
        "rocket_discrete_dqn",
        "rocket_discrete_dqfd",
        "rocket_gimbal_sac",
        "rocket_gimbal_ppo",
    ],
)
def test_a_recipe_trains_on_a_frame_stack_and_its_checkpoint_stacks_too(recipe, tmp_path, capsys):
    frames = 3
    run_dir = tmp_path / "run"
    argv = ["train", recipe, *_tiny(recipe), f"env.frame_stack={frames}", "--out", str(run_dir)]
    assert cli.main(argv) == 0, capsys.readouterr().out
    capsys.readouterr()
    policy = policies.CheckpointPolicy(run_dir / "policy.safetensors")
    assert policy.frame_stack == frames
    task = policy.metadata["task"]
    widths = {key: shape for key, shape, _ in policy.network.inputs}
    for key, spec in envs.observation_specs(task).items():
        assert widths[key] == [frames * spec.shape[0]], key
    report = evaluation.evaluate(task, str(run_dir / "policy.safetensors"), episodes=2, seed=3)
    batched = evaluation.evaluate_batched(task, policy, episodes=2, seed=3)
    assert report["per_episode"] == batched["per_episode"]
    if recipe == "ship_landing_vertical_ddpg":  # an exported file stacks the same way
        pytest.importorskip("onnxruntime", reason="pip install 'mjland[export]'")
        info = policies.export.export(run_dir / "policy.safetensors", tmp_path / "policy.onnx")
        assert info["frame_stack"] == frames
        exported = evaluation.evaluate(task, str(tmp_path / "policy.onnx"), episodes=2, seed=3)
        reasons = [row["reason"] for row in report["per_episode"]]
        assert [row["reason"] for row in exported["per_episode"]] == reasons


def test_ddpg_with_gaussian_noise_and_prioritized_replay_trains(tmp_path, capsys):
    run_dir = tmp_path / "run"
    recipe = "ship_landing_vertical_ddpg"  # a TD3 recipe: DDPG itself here
    extra = ["loss.td3=false", "exploration.noise=gaussian", "replay_buffer.prioritized=true"]
    assert cli.main(["train", recipe, *_tiny(recipe), *extra, "--out", str(run_dir)]) == 0
    capsys.readouterr()
    assert all(math.isfinite(v) for _, v in _scalars(run_dir, "train/loss_actor"))
    tensors, _ = policies.load_checkpoint(run_dir / "buffer.safetensors")
    assert tensors["sum_tree"].unique().numel() > 1  # priorities moved off their initial value


def test_dqfd_keeps_its_demonstrations_through_training(tmp_path, capsys):
    run_dir = tmp_path / "run"
    recipe = "rocket_discrete_per"
    extra = ["dqfd.enabled=true", "loss.n_steps=10", *_TINY_DQFD]
    assert cli.main(["train", recipe, *_tiny(recipe), *extra, "--out", str(run_dir)]) == 0
    capsys.readouterr()
    # 192 frames collected; the last n - 1 = 9 steps of each of the 4 worlds wait for a batch.
    _assert_demonstrations_kept(run_dir, collected=192 - 9 * 4)
    assert _scalars(run_dir, "pretrain/loss_margin")
    margins = _scalars(run_dir, "train/loss_margin")
    assert margins and all(math.isfinite(v) and v >= 0 for _, v in margins)


@pytest.mark.parametrize("q_filter", [True, False])
def test_ddpg_demonstrations_stay_in_the_buffer_and_feed_behaviour_cloning(
    tmp_path, capsys, q_filter
):
    run_dir = tmp_path / "run"
    recipe = "ship_landing_vertical_ddpgfd"
    extra = [
        "demonstrations.episodes=1",
        "demonstrations.bc_weight=1.0",
        f"demonstrations.q_filter={str(q_filter).lower()}",
    ]
    assert cli.main(["train", recipe, *_tiny(recipe), *extra, "--out", str(run_dir)]) == 0
    capsys.readouterr()
    _assert_demonstrations_kept(run_dir, collected=192)
    cloning = [v for _, v in _scalars(run_dir, "train/loss_bc")]
    assert cloning and all(math.isfinite(v) and v >= 0 for v in cloning)
    if not q_filter:  # an untrained actor is never exactly the PID
        assert max(cloning) > 0


def test_behaviour_cloning_is_filtered_by_the_critic():
    from tensordict import TensorDict
    from tensordict.nn import TensorDictModule

    from mjland.train import ddpg

    class Fixed(torch.nn.Module):  # the actor always outputs 0
        def forward(self, x):
            return torch.zeros(x.shape[0], 1)

    class Critic(torch.nn.Module):  # Q(s, a) = a: prefers larger actions
        def forward(self, x, a):
            return a

    actor = TensorDictModule(Fixed(), in_keys=["x"], out_keys=["action"])
    critic = ddpg.ValueOperator(Critic(), in_keys=["x", "action"])
    sample = TensorDict(
        {
            "x": torch.zeros(4, 1),
            "action": torch.tensor([[1.0], [-1.0], [0.5], [2.0]]),
            "demo": torch.tensor([[True], [True], [True], [False]]),
        },
        batch_size=[4],
    )
    # Demonstrations 1.0 and 0.5 beat the actor's 0 (squared errors 1, 0.25); -1 does not.
    filtered = ddpg.behaviour_cloning(actor, critic, sample, ["x"], q_filter=True)
    assert float(filtered) == pytest.approx((1.0 + 0.25) / 3)
    plain = ddpg.behaviour_cloning(actor, critic, sample, ["x"], q_filter=False)
    assert float(plain) == pytest.approx((1.0 + 1.0 + 0.25) / 3)


def test_runs_keep_their_best_policy_by_the_eval_seeds(tmp_path, capsys):
    run_dir = tmp_path / "run"
    recipe = "rocket_discrete_dqn"
    extra = ["eval.interval=64"]
    assert cli.main(["train", recipe, *_tiny(recipe), *extra, "--out", str(run_dir)]) == 0
    capsys.readouterr()
    rates = [v for _, v in _scalars(run_dir, "eval/success_rate")]
    _, best = policies.load_checkpoint(run_dir / "best_policy.safetensors")
    assert best["evaluation"]["success_rate"] == max(rates)
    assert best["evaluation"]["seed"] == 0 and best["wall_s"] > 0 and best["machine"]
    walls = [v for _, v in _scalars(run_dir, "eval/wall_s")]
    assert walls == sorted(walls) and len(walls) == len(rates)


def test_an_override_below_a_mapping_sets_one_entry_and_keeps_the_others():
    _, cfg = run.load_recipe("ship_landing_full_td3", ["env.task_kwargs.step_cost=0.0005"])
    _, base = run.load_recipe("ship_landing_full_td3")
    assert cfg.env.task_kwargs == {**base.env.task_kwargs, "step_cost": 0.0005}
    assert base.env.task_kwargs["step_cost"] != 0.0005
    _, cfg = run.load_recipe("ship_landing_full_td3", ["env.task_kwargs={sea_state: 3}"])
    assert cfg.env.task_kwargs == {"sea_state": 3}  # the whole mapping still replaces it
    with pytest.raises(RecipeError, match="unknown recipe key env.task_kwargs.a.b"):
        run.load_recipe("ship_landing_full_td3", ["env.task_kwargs.a.b=1"])
    with pytest.raises(RecipeError, match="unknown recipe key collector.total_frames.x"):
        run.load_recipe("ship_landing_full_td3", ["collector.total_frames.x=1"])


def test_input_scales_enter_the_network_spec_and_bad_ones_are_refused():
    inputs = envs.network_inputs("rocket/discrete", {"rocket": [1, 2, 3, 4, 5, 6], "pad": 0.5})
    assert dict((key, scale) for key, _, scale in inputs) == {
        "rocket": [1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
        "pad": 0.5,
    }
    with pytest.raises(RecipeError, match="not observations"):
        envs.network_inputs("rocket/discrete", {"altitude": 0.1})
    with pytest.raises(RecipeError, match="has 2 factors"):
        envs.network_inputs("rocket/discrete", {"rocket": [1.0, 2.0]})


def test_resume_continues_frames_optimizer_and_buffer(tmp_path, capsys):
    run_dir = tmp_path / "run"
    argv = ["train", "rocket_discrete_per", *_tiny("rocket_discrete_per"), "--out", str(run_dir)]
    assert cli.main(argv) == 0
    tensors, before = policies.load_checkpoint(run_dir / "checkpoint.safetensors")
    _, buffer_before = policies.load_checkpoint(run_dir / "buffer.safetensors")
    assert buffer_before["length"] == 192
    assert cli.main(["train", "--resume", str(run_dir), "collector.total_frames=320"]) == 0
    capsys.readouterr()
    resumed, after = policies.load_checkpoint(run_dir / "checkpoint.safetensors")
    _, buffer_after = policies.load_checkpoint(run_dir / "buffer.safetensors")
    assert after["frames"] == 320
    assert buffer_after["length"] == 320  # the saved transitions plus the new ones
    steps = [k for k in tensors if k.startswith("optim.") and k.endswith(".step")]
    assert steps and all(resumed[k] > tensors[k] for k in steps)  # Adam's count went on
    status = cli.main(["train", "--resume", str(run_dir)])
    assert status == 2 and "already trained 320 frames" in capsys.readouterr().err
    epsilon = _scalars(run_dir, "train/epsilon")
    assert [s for s, _ in epsilon] == sorted(s for s, _ in epsilon)  # one curve, in order
    assert epsilon[-1][1] < epsilon[0][1]


def _restored(folder):
    """A fresh learner and buffer of a run folder, restored from its checkpoint."""
    resumed = run.start_run(None, ["collector.total_frames=1000000000"], resume=folder)
    learner = run.ALGORITHMS[resumed.cfg.algorithm].Learner(resumed)
    buffer = replay.make_replay_buffer(resumed.cfg.replay_buffer)
    checkpoints.restore_training(resumed, learner.modules, learner.optimizers, buffer)
    return resumed, learner, buffer


def _updated(learner, buffer, updates):
    for _ in range(updates):
        learner.update(buffer.sample(), buffer)
    return learner


def _state(learner):
    tensors = {f"{k}.{n}": v for k, m in learner.modules.items() for n, v in m.state_dict().items()}
    packed, optim = policies.pack_state(
        {k: o.state_dict() for k, o in learner.optimizers.items()}, "o"
    )
    return {**tensors, **optim}, packed


_TD3 = ["loss.td3=true", "demonstrations.episodes=0", "demonstrations.bc_weight=0"]


@pytest.mark.parametrize(
    "recipe, overrides",
    [("rocket_gimbal_ddpg", []), ("rocket_gimbal_ddpg", _TD3), ("rocket_discrete_per", [])],
    ids=["ddpg", "td3", "dqn-per"],
)
def test_updates_split_by_a_checkpoint_equal_updates_straight(recipe, overrides, tmp_path, capsys):
    """K updates from a checkpoint == K/2, checkpoint, restore into new objects, K/2 (CPU).

    Covers what a checkpoint must carry for this: networks and targets, optimizers, the torch
    RNG (uniform sampling) and numpy's global one (TorchRL's PrioritizedSampler), the buffer
    with its priorities. Collection is not part of it: a resumed run's worlds start fresh
    episodes (seeded seed + frames) instead of continuing the ones cut off.
    """
    folder = tmp_path / "run"
    assert cli.main(["train", recipe, *_tiny(recipe), *overrides, "--out", str(folder)]) == 0
    capsys.readouterr()
    half = tmp_path / "half"
    shutil.copytree(folder, half)
    updates = 8
    _, straight, buffer = _restored(folder)
    _updated(straight, buffer, updates)
    split_run, split, buffer = _restored(half)
    _updated(split, buffer, updates // 2)
    section = checkpoints.policy_metadata(split_run, split.network_spec, split.action)
    checkpoints.save_training(
        split_run,
        split_run.frames,
        split.modules,
        split.optimizers,
        (split.network, section),
        buffer,
    )
    _, resumed, buffer = _restored(half)
    _updated(resumed, buffer, updates - updates // 2)
    (expected, expected_json), (got, got_json) = _state(straight), _state(resumed)
    assert expected_json == got_json and sorted(expected) == sorted(got)
    for name, value in expected.items():
        assert torch.equal(value, got[name]), name
    first, _ = _state(_restored(folder)[1])
    assert any(not torch.equal(first[k], expected[k]) for k in first)  # the updates did change it


def test_auto_input_statistics_divide_by_no_less_than_the_declared_spreads():
    """Random actions end a ship landing before the deck moves: the deck inputs' measured
    spreads fall below the task's declared ones, which then stand in (a measured spread would
    not match one to the digit)."""
    _, cfg = run.load_recipe("ship_landing_full_td3", _tiny("ship_landing_full_td3"))
    declared = tasks.input_spreads("ship_landing", "full")
    statistics = envs.input_statistics(cfg.env, cfg.seed)
    for key, spreads in declared.items():
        assert statistics[key][1] == pytest.approx(list(spreads)), key


def test_auto_input_statistics_are_measured_once_stored_and_restored(tmp_path, capsys):
    """network.input_scales=auto: (x - mean) / std from TorchRL's ObservationNorm over random
    steps, frozen into the network spec; the shipped policy and a resume use the same."""
    overrides = [*_tiny("rocket_gimbal_ddpg"), "network.input_scales=auto"]
    _, cfg = run.load_recipe("rocket_gimbal_ddpg", overrides)
    first = envs.input_statistics(cfg.env, cfg.seed)
    assert first == envs.input_statistics(cfg.env, cfg.seed)  # the seed alone decides them
    assert first != envs.input_statistics(cfg.env, cfg.seed + 1)
    mean, std = first["rocket"]
    assert len(mean) == len(std) == 6 and min(std) >= 1e-3
    run_dir = tmp_path / "run"
    assert cli.main(["train", "rocket_gimbal_ddpg", *overrides, "--out", str(run_dir)]) == 0
    _, metadata = policies.load_checkpoint(run_dir / "policy.safetensors")
    inputs = {entry[0]: entry for entry in metadata["policy"]["network"]["inputs"]}
    key, shape, scale, offset = inputs["rocket"]
    assert offset == pytest.approx(mean) and scale == pytest.approx([1 / s for s in std])
    spec = {"inputs": [["x", [2], [2.0, 0.5], [1.0, -1.0]]], "hidden": [], "outputs": 1}
    shifted = policies.build_network(spec)
    plain = policies.build_network({**spec, "inputs": [["x", [2], 1.0]]})
    plain.load_state_dict(shifted.state_dict())
    x = torch.tensor([[3.0, 1.0]])
    assert torch.equal(shifted(x), plain(torch.tensor([[(3.0 - 1.0) * 2.0, (1.0 + 1.0) * 0.5]])))
    assert cli.main(["train", "--resume", str(run_dir), "collector.total_frames=256"]) == 0
    capsys.readouterr()
    _, resumed = policies.load_checkpoint(run_dir / "policy.safetensors")
    assert resumed["policy"]["network"]["inputs"] == metadata["policy"]["network"]["inputs"]


def test_a_run_sets_torchs_threads_from_its_recipe(tmp_path, capsys):
    recipe = "ship_landing_vertical_ppo"
    before = torch.get_num_threads()
    try:
        for threads, expected in (("2", 2), ("1", 1), ("0", loop._DEFAULT_THREADS)):
            argv = ["train", recipe, *_tiny(recipe), f"threads={threads}"]
            assert cli.main([*argv, "--out", str(tmp_path / threads)]) == 0
            assert torch.get_num_threads() == expected
    finally:
        torch.set_num_threads(before)
    capsys.readouterr()


def test_sac_tunes_its_temperature(tmp_path, capsys):
    run_dir = tmp_path / "run"
    recipe = "ship_landing_vertical_sac"
    assert cli.main(["train", recipe, *_tiny(recipe), "--out", str(run_dir)]) == 0
    capsys.readouterr()
    alphas = [v for _, v in _scalars(run_dir, "train/alpha")]
    assert alphas[0] == 1.0 and alphas[-1] < 1.0  # 6 updates at lr 3e-4 moved log alpha
    assert all(math.isfinite(v) for _, v in _scalars(run_dir, "train/entropy"))
    _, metadata = policies.load_checkpoint(run_dir / "policy.safetensors")
    assert metadata["policy"]["network"]["head"] == "gaussian"


def test_ppo_learns_on_policy_from_whole_batches(tmp_path, capsys):
    run_dir = tmp_path / "run"
    recipe = "ship_landing_vertical_ppo"
    argv = ["train", recipe, *_tiny(recipe), "optim.updates_per_batch=0", "optim.epochs=2"]
    assert cli.main([*argv, "--out", str(run_dir)]) == 0
    capsys.readouterr()
    assert len(_scalars(run_dir, "train/loss")) == 3  # a row per batch of 64 frames
    _, cfg = run.load_recipe(recipe, argv[2:])
    assert ppo.updates_per_batch(cfg) == 2 * 4  # 2 epochs x 4 minibatches of 16
    saved = yaml.safe_load((run_dir / "recipe.yaml").read_text())
    assert saved["replay_buffer"]["size"] == saved["collector"]["frames_per_batch"]
    for bad, expected in (
        ("replay_buffer.size=128", "must equal collector.frames_per_batch"),
        ("collector.init_random_frames=64", "init_random_frames must be 0"),
    ):
        _one_line_error(capsys, [*argv, bad, "--out", str(tmp_path / "bad")], expected)


def test_compile_switch_compiles_the_loss_and_leaves_the_checkpoint_as_it_was(tmp_path):
    """compile=true hands the loss to torch.compile (lazily: nothing compiles here) while the
    optimizers and the saved state stay those of the plain module."""
    states = {}
    for flag in ("false", "true"):
        started = run.start_run(
            "rocket_discrete_dqn", [f"compile={flag}"], out=tmp_path / f"compile-{flag}"
        )
        learner = dqn.Learner(started)
        compiled = isinstance(learner.loss_fn, torch._dynamo.eval_frame.OptimizedModule)
        assert compiled == (flag == "true")
        assert learner.optimizer.defaults["fused"]
        states[flag] = learner.loss.state_dict().keys()
    assert list(states["true"]) == list(states["false"])


@pytest.mark.parametrize("recipe", ["rocket_discrete_dqn", "ship_landing_vertical_ddpg"])
def test_fused_soft_update_moves_targets_as_torchrls_does_and_after_a_load(recipe, tmp_path):
    """One torch._foreach_lerp_ over every pair gives TorchRL's SoftUpdate bit for bit, and
    the targets it holds are the module's own: a state loaded in place is stepped from."""
    from torchrl.objectives import SoftUpdate

    learner = dqn.Learner if "dqn" in recipe else ddpg.Learner
    loss = learner(run.start_run(recipe, [], out=tmp_path / "run")).loss
    twin = copy.deepcopy(loss)
    fused, plain = loop.FusedSoftUpdate(loss, tau=0.05), SoftUpdate(twin, tau=0.05)

    def nudge(module, by):
        with torch.no_grad():
            for parameter in module.parameters():
                parameter.add_(by)

    for step in range(4):
        nudge(loss, 0.01 * (step + 1))
        nudge(twin, 0.01 * (step + 1))
        fused.step()
        plain.step()
        if step == 1:  # a checkpoint load in between (in place, as checkpoints.restore does)
            state = {k: v + 0.5 for k, v in loss.state_dict().items()}
            loss.load_state_dict(state)
            twin.load_state_dict(state)
    ours, theirs = loss.state_dict(), twin.state_dict()
    assert any("target" in key for key in ours)
    assert all(torch.equal(ours[key], theirs[key]) for key in ours)


def test_td3_trains_twin_critics_and_delays_its_actor(tmp_path, capsys):
    run_dir = tmp_path / "run"
    argv = [
        "train",
        "rocket_gimbal_ddpg",
        *_tiny("rocket_gimbal_ddpg"),
        *_TD3,
        "loss.policy_delay=3",
    ]
    assert cli.main([*argv, "--out", str(run_dir)]) == 0
    capsys.readouterr()
    tensors, _ = policies.load_checkpoint(run_dir / "checkpoint.safetensors")
    assert tensors["loss.qvalue_network_params.module.head.weight"].shape[0] == 2  # twins
    critic_updates = int(tensors["updates.updates"])
    assert critic_updates > 0
    actor_steps = [float(v) for _, v in _scalars(run_dir, "train/loss_actor")]
    assert len(actor_steps) >= 1  # the actor was updated, every third critic update
    step = [k for k in tensors if k.startswith("optim.") and k.endswith(".step")]
    counts = sorted(int(tensors[k].reshape(-1)[0]) for k in step)
    assert counts[0] == critic_updates // 3 and counts[-1] == critic_updates


def test_td3_actor_loss_on_the_first_critic_alone_is_torchrls(tmp_path):
    """The actor loss that runs only the first critic gives TorchRL's TD3Loss.actor_loss (which
    runs both and keeps the first): the same loss and actor gradients up to float32 rounding,
    priority weights included, and no gradient into either critic."""
    from torchrl.objectives import TD3Loss

    learner = ddpg.Learner(run.start_run("ship_landing_vertical_ddpg", _TD3, out=tmp_path / "r"))
    loss = learner.loss
    assert isinstance(loss, ddpg.FirstCriticTD3Loss)
    generator = torch.Generator().manual_seed(0)
    shapes = {key: shape for key, shape, _ in learner.network_spec["inputs"]}
    sample = TensorDict(
        {key: torch.randn(64, *shape, generator=generator) for key, shape in shapes.items()},
        [64],
    )
    sample[loss.tensor_keys.priority_weight] = torch.rand(64, generator=generator)
    results = []
    for actor_loss in (loss.actor_loss, lambda data: TD3Loss.actor_loss(loss, data)):
        for parameter in (*learner.actor_params, *learner.critic_params):
            parameter.grad = None
        value, _ = actor_loss(sample.clone())
        value.backward()
        grads = [p.grad.clone() for p in learner.actor_params if p.requires_grad]
        critics = [parameter.grad for parameter in learner.critic_params]
        assert all(grad is None or not grad.any() for grad in critics)
        results.append((value.detach(), grads))
    (ours, our_grads), (theirs, their_grads) = results
    torch.testing.assert_close(ours, theirs, rtol=1e-6, atol=0)
    for mine, reference in zip(our_grads, their_grads, strict=True):
        torch.testing.assert_close(mine, reference, rtol=1e-4, atol=1e-7)


def test_td3_actor_loss_compiles_as_one_graph(tmp_path):
    """`compile=true` runs the first-critic actor loss through torch.compile without a graph
    break (a critic swapped in with Parameters rebuilt would break it and run eagerly), and the
    compiled loss gives the eager one's value."""
    learner = ddpg.Learner(run.start_run("ship_landing_vertical_ddpg", _TD3, out=tmp_path / "r"))
    loss = learner.loss
    generator = torch.Generator().manual_seed(0)
    shapes = {key: shape for key, shape, _ in learner.network_spec["inputs"]}
    sample = TensorDict(
        {key: torch.randn(32, *shape, generator=generator) for key, shape in shapes.items()},
        [32],
    )
    torch._dynamo.reset()
    compiled = torch.compile(loss.actor_loss, fullgraph=True, backend="eager")
    value, _ = compiled(sample.clone())
    eager, _ = loss.actor_loss(sample.clone())
    torch.testing.assert_close(value, eager, rtol=0, atol=0)


def test_a_finished_run_folder_is_not_overwritten(tmp_path, capsys):
    run_dir = tmp_path / "run"
    argv = ["train", "rocket_discrete_dqn", *_tiny("rocket_discrete_dqn"), "--out", str(run_dir)]
    assert cli.main(argv) == 0
    capsys.readouterr()
    _one_line_error(capsys, argv, "already holds a run; use --resume")


# -- Checkpoints. ----------------------------------------------------------------------------


def _trained_run(tmp_path, recipe="rocket_discrete_dueling"):
    run_dir = tmp_path / "run"
    assert cli.main(["train", recipe, *_tiny(recipe), "--out", str(run_dir)]) == 0
    return run_dir


def test_checkpoint_round_trip_gives_identical_greedy_actions(tmp_path, capsys):
    run_dir = _trained_run(tmp_path)
    capsys.readouterr()
    import mjland

    from_policy_file = policies.resolve(str(run_dir / "policy.safetensors"), "rocket/discrete")
    from_checkpoint = policies.resolve(str(run_dir / "checkpoint.safetensors"), "rocket/discrete")
    tensors, metadata = policies.load_checkpoint(run_dir / "checkpoint.safetensors")
    spec = metadata["policy"]["network"]
    assert spec["head"] == "dueling"
    network = policies.build_network(spec)
    network.load_state_dict(
        {
            k.removeprefix("loss.value_network_params.module.0.module."): v
            for k, v in tensors.items()
            if k.startswith("loss.value_network_params.module.0.module.")
        }
    )
    trained = policies.NetworkPolicy(
        network, metadata["policy"]["observation_keys"], {"kind": "discrete"}
    )
    env = mjland.load("rocket", "discrete", {"random": 5})
    time_step = env.reset()
    for _ in range(50):
        observation = time_step.observation
        action = int(trained(observation))
        assert int(from_policy_file(observation)) == action == int(from_checkpoint(observation))
        time_step = env.step(action)


def test_checkpoints_hold_no_pickle_and_every_training_tensor(tmp_path, capsys):
    run_dir = _trained_run(tmp_path, "rocket_discrete_dqn")
    capsys.readouterr()
    tensors, metadata = policies.load_checkpoint(run_dir / "checkpoint.safetensors")
    assert any(k.startswith("loss.target_value_network_params.") for k in tensors)
    assert any(k.startswith("optim.") for k in tensors) and "rng.torch" in tensors
    assert "exploration.eps" in tensors
    for name in ("checkpoint", "policy", "buffer"):
        data = (run_dir / f"{name}.safetensors").read_bytes()
        header = data[8 : 8 + int.from_bytes(data[:8], "little")]
        assert b"\x80\x04" not in header and b"\x80\x05" not in header
    assert not list(run_dir.glob("*.pt")) and not list(run_dir.glob("*.pkl"))


def test_training_state_packs_optimizer_and_rng_without_pickle():
    parameter = torch.nn.Parameter(torch.ones(3))
    optimizer = torch.optim.Adam([parameter], lr=1e-3)
    parameter.grad = torch.ones(3)
    optimizer.step()
    state = {"optim": optimizer.state_dict(), "rng": checkpoints.rng_states()}
    encoded, tensors = policies.pack_state(state, "state")
    restored = policies.unpack_state(encoded, tensors)
    fresh = torch.optim.Adam([torch.nn.Parameter(torch.ones(3))], lr=1e-3)
    fresh.load_state_dict(restored["optim"])
    torch.testing.assert_close(fresh.state_dict()["state"][0]["exp_avg"], torch.full((3,), 0.1))
    checkpoints.set_rng_states(restored["rng"])
    first = torch.rand(4)
    checkpoints.set_rng_states(restored["rng"])
    torch.testing.assert_close(torch.rand(4), first)


# -- DQN pieces. -----------------------------------------------------------------------------


def test_margin_loss_is_zero_when_the_demonstrated_action_leads_by_more_than_the_margin():
    q = torch.tensor([[2.0, 1.0, 0.5], [0.0, 3.0, 2.1]])
    expert = torch.nn.functional.one_hot(torch.tensor([0, 1]), 3)
    torch.testing.assert_close(dqn.large_margin_loss(q, expert, 0.8), torch.zeros(2))


def test_margin_loss_is_positive_when_another_action_comes_within_the_margin():
    q = torch.tensor([[2.0, 1.5, 0.5], [0.0, 3.0, 3.5]])
    expert = torch.nn.functional.one_hot(torch.tensor([0, 1]), 3)
    loss = dqn.large_margin_loss(q, expert, 0.8)
    torch.testing.assert_close(loss, torch.tensor([1.5 + 0.8 - 2.0, 3.5 + 0.8 - 3.0]))


def _episode_batch(terminal_at, steps=6, worlds=1):
    terminated = torch.zeros(worlds, steps, 1, dtype=torch.bool)
    terminated[:, terminal_at] = True
    obs = torch.arange(steps, dtype=torch.float32).expand(worlds, steps)[..., None]
    return TensorDict(
        {
            "x": obs,
            "action": torch.zeros(worlds, steps, 2),
            "next": {
                "x": obs + 1,
                "reward": torch.ones(worlds, steps, 1),
                "done": terminated.clone(),
                "terminated": terminated.clone(),
                "truncated": torch.zeros_like(terminated),
            },
        },
        batch_size=[worlds, steps],
    )


def test_nstep_returns_stop_at_a_terminal_and_carry_its_flag():
    data = dqn.add_nstep(_episode_batch(terminal_at=3), ["x"], gamma=0.5, n=3)
    nstep = data["nstep"][0]
    assert nstep["steps"].reshape(-1).tolist() == [3, 3, 2, 1, 2, 1]
    assert nstep["x"].reshape(-1).tolist() == [3.0, 4.0, 4.0, 4.0, 6.0, 6.0]
    assert nstep["terminated"].reshape(-1).tolist() == [False, True, True, True, False, False]
    torch.testing.assert_close(
        nstep["reward"].reshape(-1), torch.tensor([1.75, 1.75, 1.5, 1.0, 1.5, 1.0])
    )


def _held_greedy(hold, eps, worlds):
    from torchrl.data import OneHot

    module = dqn.HeldEGreedyModule(OneHot(5), hold=hold, eps_init=eps, eps_end=eps)
    greedy = torch.nn.functional.one_hot(torch.zeros(worlds, dtype=torch.int64), 5)
    return module, lambda: module(TensorDict({"action": greedy.clone()}, [worlds]))["action"]


def test_held_exploration_keeps_each_random_action_for_its_steps():
    torch.manual_seed(0)
    _, act = _held_greedy(hold=4, eps=1.0, worlds=256)
    actions = torch.stack([act().argmax(-1) for _ in range(12)])  # [time, worlds]
    for start in (0, 4, 8):  # at eps = 1 every world draws at once and holds for 4 steps
        assert (actions[start : start + 4] == actions[start]).all()
    assert (actions[4] != actions[0]).any()  # and draws anew after the hold
    _, act = _held_greedy(hold=4, eps=0.3, worlds=4096)
    explored = torch.stack([act().argmax(-1) != 0 for _ in range(40)])[20:]
    # a random action from 5 repeats the greedy one 1 time in 5: explored ~ 0.3 * 4 / 5
    assert explored.float().mean().item() == pytest.approx(0.3 * 4 / 5, abs=0.02)
    _, act = _held_greedy(hold=4, eps=0.0, worlds=64)
    assert all((act().argmax(-1) == 0).all() for _ in range(8))


def test_greedy_action_of_tied_q_values_is_one_action():
    """TorchRL's QValueModule marks every tied maximum; a row of two 1s is no action (the
    batched env refuses it, which once stopped a run), so ties go to the first maximum."""
    from torchrl.data import OneHot

    values = torch.tensor([[1.0, 3.0, 3.0, 0.0], [0.0, 0.0, 0.0, 0.0], [0.0, 2.0, 1.0, 2.5]])
    module = dqn.ArgmaxQValueModule(action_space=None, spec=OneHot(4))
    out = module(TensorDict({"action_value": values}, [3]))
    assert out["action"].tolist() == [[0, 1, 0, 0], [1, 0, 0, 0], [0, 0, 0, 1]]
    assert out["chosen_action_value"].flatten().tolist() == [3.0, 0.0, 2.5]


def test_nstep_windows_run_on_across_collector_batches():
    """Split one stretch of experience into two batches: the windows come out as unsplit."""
    whole = _episode_batch(terminal_at=9, steps=10, worlds=2)
    traj = torch.zeros(2, 10, dtype=torch.int64) + torch.arange(2)[:, None]
    expected = dqn.add_nstep(whole.clone(), ["x"], gamma=0.5, n=3)
    windows = dqn.NStepWindows(["x"], gamma=0.5, n=3)
    first = windows(whole[:, :5], traj[:, :5])
    assert first.shape == (2 * 3,)  # the last two steps per world wait
    second = windows(whole[:, 5:], traj[:, 5:])
    got = torch.cat([first.reshape(2, 3), second.reshape(2, 5)], dim=1)  # steps 0 to 7
    for key in ("reward", "steps", "x", "terminated"):
        assert torch.equal(got["nstep", key], expected["nstep", key][:, :8]), key
    assert got["nstep", "steps"][:, 3:5].flatten().tolist() == [3, 3, 3, 3]  # past the boundary
    # A batch of other worlds (another worker) does not continue the waiting tail.
    fresh = dqn.NStepWindows(["x"], gamma=0.5, n=3)
    fresh(whole[:, :5], traj[:, :5])
    other = fresh(whole[:, :5], traj[:, :5] + 10)
    assert other.shape == (2 * 3,) and len(fresh.pending) == 2


def test_demonstrations_are_never_evicted(tmp_path):
    buffer = replay.make_replay_buffer(_buffer_cfg(size=10, prioritized=False))
    buffer.extend(TensorDict({"x": torch.full((4,), -1.0)}, [4]))
    buffer.writer.protected = 4
    for start in range(0, 40, 5):
        buffer.extend(TensorDict({"x": torch.arange(start, start + 5.0)}, [5]))
    stored = buffer.storage.get(torch.arange(10))["x"]
    assert stored[:4].tolist() == [-1.0] * 4
    assert sorted(stored[4:].tolist()) == list(range(34, 40))


def _buffer_cfg(size, prioritized):
    return config.ReplayBuffer(size=size, batch_size=4, prioritized=prioritized)


def test_prioritized_replay_anneals_beta_to_its_end_over_the_run():
    fixed = _buffer_cfg(size=16, prioritized=True)
    annealed = config.ReplayBuffer(size=16, batch_size=4, prioritized=True, beta_end=1.0)
    buffers = [replay.make_replay_buffer(cfg) for cfg in (fixed, annealed)]
    seen = []
    for fraction in (0.0, 0.5, 1.0, 1.5):
        for buffer, cfg in zip(buffers, (fixed, annealed), strict=True):
            replay.anneal_beta(buffer, cfg, fraction)
        seen.append((buffers[0].sampler.beta, buffers[1].sampler.beta))
    assert [b for b, _ in seen] == [0.4] * 4
    assert [a for _, a in seen] == pytest.approx([0.4, 0.7, 1.0, 1.0])


def test_prioritized_replay_updates_priorities_with_a_demonstration_bonus(tmp_path):
    cfg = _buffer_cfg(size=16, prioritized=True)
    buffer = replay.make_replay_buffer(cfg)
    demo = torch.tensor([True] * 4 + [False] * 12)[:, None]
    buffer.extend(TensorDict({"x": torch.arange(16.0), "demo": demo}, [16]))
    sample = buffer.storage.get(torch.arange(16))
    before = torch.as_tensor(buffer.sampler._sum_tree[torch.arange(16)])
    td_error = torch.linspace(0.0, 3.0, 16)
    replay.update_priorities(buffer, sample, td_error, bonus=1.0)
    after = torch.as_tensor(buffer.sampler._sum_tree[torch.arange(16)])
    assert not torch.allclose(before, after)
    expected = (td_error + demo.reshape(-1).float() + 1e-6) ** 0.6
    torch.testing.assert_close(after, expected, rtol=1e-4, atol=1e-5)
    # and the buffer round-trips through its pickle-free file
    replay.save_buffer(buffer, tmp_path / "buffer.safetensors", 0)
    restored = replay.make_replay_buffer(cfg)
    replay.load_buffer(restored, tmp_path / "buffer.safetensors")
    torch.testing.assert_close(torch.as_tensor(restored.sampler._sum_tree[torch.arange(16)]), after)
    assert restored.storage.get(torch.arange(16))["x"].tolist() == list(range(16))


def test_float16_image_storage_halves_depth_and_samples_float32(tmp_path):
    """image_dtype=float16: depth (and next depth) stored as float16, sampled as float32 within
    float16's rounding; the other keys untouched; the saved buffer restores the same bytes."""
    cfg = config.ReplayBuffer(size=8, batch_size=8, image_dtype="float16")
    keys = envs.float_image_keys("intercept/depth")
    assert keys == ["depth"]
    buffer = replay.make_replay_buffer(cfg, image_keys=keys)
    depth = torch.rand(8, 84, 84) * 20.0
    data = TensorDict(
        {"depth": depth, "action": torch.arange(8.0), "next": {"depth": depth + 1.0}}, [8]
    )
    buffer.extend(data)
    stored = buffer.storage.get(torch.arange(8))
    assert stored["depth"].dtype == stored["next", "depth"].dtype == torch.float16
    assert stored["action"].dtype == torch.float32
    assert stored["depth"].nbytes == depth.nbytes // 2
    sample = buffer.sample()
    assert sample["depth"].dtype == torch.float32
    index = sample["index"]
    torch.testing.assert_close(sample["depth"], depth[index], rtol=2**-11, atol=0)
    torch.testing.assert_close(sample["next", "depth"], depth[index] + 1.0, rtol=2**-11, atol=0)
    assert data["depth"].dtype == torch.float32  # the collector's batch is left as it was
    replay.save_buffer(buffer, tmp_path / "buffer.safetensors", 0)
    restored = replay.make_replay_buffer(cfg, image_keys=keys)
    replay.load_buffer(restored, tmp_path / "buffer.safetensors")
    again = restored.storage.get(torch.arange(8))
    assert again["depth"].dtype == torch.float16
    assert torch.equal(again["depth"], stored["depth"])
    # float32 (the default) keeps images as they come
    plain = replay.make_replay_buffer(config.ReplayBuffer(size=8, batch_size=8), image_keys=keys)
    plain.extend(data)
    assert plain.storage.get(torch.arange(8))["depth"].dtype == torch.float32


def test_demonstrations_come_from_the_baseline_in_the_training_layout(tmp_path):
    overrides = ["dqfd.enabled=true", "loss.n_steps=10", "dqfd.demo_episodes=1"]
    cfg = run.load_recipe("rocket_discrete_dqn", overrides)[1]
    learner = dqn.Learner(Run("test", cfg, tmp_path, torch.device("cpu")))
    spec = learner.action_spec
    demos = learner.demonstrations()
    assert demos["demo"].all() and demos["action"].sum(-1).eq(1).all()
    assert demos["action"].dtype == spec.dtype and demos["rocket"].dtype == torch.float32
    assert bool(demos["next", "done"][-1]) and not demos["next", "done"][:-1].any()
    assert int(demos["nstep", "steps"].max()) == 10


# -- Ray. ------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def local_ray():
    ray = pytest.importorskip("ray", reason="Ray is optional: pip install 'mjland[distributed]'")
    ray.init(num_cpus=2, _node_ip_address="127.0.0.1", include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()


def _ray_run(tmp_path):
    overrides = [
        *_tiny("rocket_discrete_dqn"),
        "collector.backend=ray",
        "collector.num_workers=2",
        "collector.timeout_s=60.0",
    ]
    return run.start_run("rocket_discrete_dqn", overrides, out=tmp_path / "run")


def _exploring_policy(ray_run):
    return dqn.Learner(ray_run).policy


@pytest.fixture(scope="module")
def two_ray_workers(local_ray, tmp_path_factory):
    """A RayCollector over two local workers, shared below (its actors are slow to start)."""
    ray_run = _ray_run(tmp_path_factory.mktemp("ray"))
    policy = _exploring_policy(ray_run)
    collector, _ = collect.make_collector(ray_run, policy, ray_run.cfg.seed, total_frames=10**9)
    yield ray_run, collector, collect.batches(collector, 60.0)
    collect.shutdown(collector)


def test_local_ray_collects_from_two_workers(two_ray_workers):
    ray_run, collector, batches = two_ray_workers
    seed, num_envs = ray_run.cfg.seed, ray_run.cfg.env.num_envs
    starts = {
        k: envs.make_env(ray_run.cfg.env, seed + k * num_envs).reset()["rocket"] for k in range(2)
    }
    assert len(collector.remote_collectors) == 2
    # Ray hands over whichever worker's batch is ready first, so a worker whose actor started
    # late may deliver its first batch after several of the other's.
    seen, deadline = set(), time.monotonic() + 60.0
    while time.monotonic() < deadline:
        batch = next(batches)
        assert batch.shape == (num_envs, 64 // num_envs)
        seen |= {k for k, start in starts.items() if torch.equal(batch[:, 0]["rocket"], start)}
        if seen == {0, 1}:
            break
    assert seen == {0, 1}


def test_a_killed_ray_worker_fails_training_with_a_clear_message(local_ray, two_ray_workers):
    _, collector, batches = two_ray_workers
    next(batches)
    local_ray.kill(collector.remote_collectors[0])
    started = time.monotonic()
    with pytest.raises(TrainingError, match="Ray collection failed: a worker died"):
        for _ in range(1000):
            next(batches)
    assert time.monotonic() - started < 60.0


def test_a_run_whose_ray_worker_died_fails_in_bounded_time_and_resumes_to_a_policy(
    local_ray, tmp_path, capsys, monkeypatch
):
    original = collect.batches

    def batches_then_a_worker_dies(collector, timeout_s):
        for count, batch in enumerate(original(collector, timeout_s)):
            if count == 3:  # after the checkpoint at 128 frames
                local_ray.kill(collector.remote_collectors[0])
            yield batch

    monkeypatch.setattr(collect, "batches", batches_then_a_worker_dies)
    run_dir = tmp_path / "run"
    # Enough frames that the living worker's batches cannot finish the run before the dead
    # worker's failure surfaces.
    recipe = ["rocket_discrete_dqn", *_tiny("rocket_discrete_dqn"), "collector.total_frames=1024"]
    ray_backend = ["collector.backend=ray", "collector.num_workers=2", "collector.timeout_s=60.0"]
    started = time.monotonic()
    status = cli.main(["train", *recipe, *ray_backend, "--out", str(run_dir)])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 1 and "Ray collection failed: a worker " in err[-1]
    assert time.monotonic() - started < 120.0
    _, saved = policies.load_checkpoint(run_dir / "checkpoint.safetensors")
    assert 128 <= saved["frames"] < 1024  # batches in flight may land after the kill
    monkeypatch.setattr(collect, "batches", original)
    assert cli.main(["train", "--resume", str(run_dir)]) == 0  # on the Ray backend again
    _, finished = policies.load_checkpoint(run_dir / "checkpoint.safetensors")
    _, buffer = policies.load_checkpoint(run_dir / "buffer.safetensors")
    assert finished["frames"] == buffer["length"] == 1024
    assert finished["recipe"]["collector"]["backend"] == "ray"
    policy = policies.resolve(str(run_dir / "policy.safetensors"), "rocket/discrete")
    assert int(policy({"rocket": np.zeros(6), "pad": np.zeros(2)})) in range(4)


# -- Devices. --------------------------------------------------------------------------------


@pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device on this machine")
def test_training_runs_on_cuda_when_present(tmp_path, capsys):
    run_dir = tmp_path / "run"
    argv = ["train", "rocket_discrete_dqn", *_tiny("rocket_discrete_dqn"), "device=cuda"]
    assert cli.main([*argv, "--out", str(run_dir)]) == 0
    capsys.readouterr()
    assert (run_dir / "policy.safetensors").is_file()


# -- TorchRL internals the replay buffer's file depends on. -----------------------------------


@pytest.mark.parametrize(
    "cls, names", list(replay.TORCHRL_INTERNALS.items()), ids=lambda v: getattr(v, "__name__", "")
)
def test_the_torchrl_internals_buffer_files_rely_on_still_exist(cls, names):
    buffer = replay.make_replay_buffer(_buffer_cfg(size=8, prioritized=True))
    buffer.extend(TensorDict({"x": torch.arange(4.0)}, [4]))
    owner = {
        replay.TensorDictRoundRobinWriter: buffer.writer,
        replay.LazyTensorStorage: buffer.storage,
        replay.PrioritizedSampler: buffer.sampler,
    }[cls]
    for name in names:
        assert hasattr(owner, name), f"TorchRL's {cls.__name__} no longer has {name}"
    if cls is replay.TensorDictRoundRobinWriter:
        assert isinstance(owner._cursor, int) and owner._write_count == 4
    if cls is replay.PrioritizedSampler:
        maximum, where = owner._max_priority
        assert len(owner._sum_tree) == len(owner._min_tree) == 8 and maximum is not None


# -- init_from: a new run's networks from another checkpoint, everything else fresh. ----------


def _learner(recipe, tmp_path, *overrides):
    from mjland.train import ddpg

    started = run.start_run(recipe, [*_tiny(recipe), *overrides], out=tmp_path)
    module = dqn if started.cfg.algorithm == "dqn" else ddpg
    return started, module.Learner(started)


def test_init_from_a_run_takes_its_networks_and_targets_with_a_fresh_optimiser(tmp_path, capsys):
    source = tmp_path / "source"
    assert (
        cli.main(
            ["train", "rocket_discrete_dqn", *_tiny("rocket_discrete_dqn"), "--out", str(source)]
        )
        == 0
    )
    tensors, _ = policies.load_checkpoint(source / "checkpoint.safetensors")
    started, learner = _learner("rocket_discrete_dqn", tmp_path / "new", f"init_from={source}")
    assert started.initial["path"] == str(source / "checkpoint.safetensors")
    taken = checkpoints.initialise_networks(learner.modules, learner.network, started.initial)
    assert taken == "every network and its target"
    state = learner.loss.state_dict()
    loaded = [k for k in state if "network_params." in k]
    assert loaded and any(k.startswith("target_") for k in loaded)
    for key in loaded:
        assert torch.equal(state[key], tensors[f"loss.{key}"]), key
    assert learner.optimizer.state_dict()["state"] == {}  # no moments carried over
    assert float(learner.greedy.eps) == started.cfg.exploration.eps_start  # nor the annealing


def test_init_from_a_policy_file_copies_it_into_the_targets(tmp_path):
    started, learner = _learner("rocket_discrete_potential", tmp_path, "init_from=pretrained")
    shipped, _ = policies.load_checkpoint(policies.pretrained_path("rocket/discrete"))
    taken = checkpoints.initialise_networks(learner.modules, learner.network, started.initial)
    assert taken.startswith("the greedy network")
    for name, value in learner.network.state_dict().items():
        assert torch.equal(value, shipped[f"policy.{name}"]), name
    state = learner.loss.state_dict()
    targets = [k for k in state if k.startswith("target_") and "network_params." in k]
    assert targets
    for key in targets:
        assert torch.equal(state[key], state[key.removeprefix("target_")]), key


def test_init_from_refuses_networks_that_do_not_fit(tmp_path, capsys):
    wide = ["network.hidden=[32]"]
    _one_line_error(
        capsys,
        [
            "train",
            "rocket_discrete_dqn",
            *_tiny("rocket_discrete_dqn"),
            *wide,
            "--init-from",
            "pretrained",
            "--out",
            str(tmp_path / "a"),
        ],
        "do not fit this recipe's",
    )
    _one_line_error(
        capsys,
        ["train", "rocket_discrete_dqn", "--init-from", str(tmp_path / "missing")],
        "no such run folder or checkpoint file",
    )
    _one_line_error(
        capsys,
        [
            "train",
            "rocket_gimbal_ddpg",
            *_tiny("rocket_gimbal_ddpg"),
            "--init-from",
            str(policies.pretrained_path("rocket/discrete")),
            "--out",
            str(tmp_path / "b"),
        ],
        "do not fit this recipe's",
    )


def test_the_rocket_papers_per_episode_schedules_count_finished_episodes(tmp_path):
    """epsilon decays by 0.995 per finished episode and the target is a copy of the online
    network taken every 10 episodes (the rocket paper's settings), counted across batches."""
    started, learner = _learner(
        "rocket_discrete_dqn",
        tmp_path,
        "exploration.decay_per_episode=0.5",
        "exploration.eps_end=0.05",
        "loss.target_update=episodes",
        "loss.sync_episodes=3",
    )
    assert learner.target is None and "episodes" in learner.modules

    def batch(done_count):
        done = torch.zeros(8, 1, dtype=torch.bool)
        done[:done_count] = True
        learner.count_episodes(TensorDict({"next": TensorDict({"done": done}, [8])}, [8]))

    online = {k: v for k, v in learner.loss.state_dict().items() if k.startswith("value_network")}
    for value in online.values():
        value.add_(1.0)  # the online network moves away from its target
    batch(2)
    assert learner.explored(8)["train/epsilon"] == pytest.approx(0.25)  # 0.5 ** 2
    state = learner.loss.state_dict()
    assert not torch.equal(state["target_" + next(iter(online))], next(iter(online.values())))
    batch(1)  # 3 episodes: the copy is due
    assert learner.explored(8)["train/epsilon"] == pytest.approx(0.125)
    state = learner.loss.state_dict()
    for key, value in online.items():
        assert torch.equal(state["target_" + key], value), key
    batch(8)
    assert learner.explored(8)["train/epsilon"] == pytest.approx(0.05)  # floored at eps_end
    assert int(learner.counter.synced) == 11


def test_a_run_on_the_per_episode_schedules_checkpoints_and_resumes_them(tmp_path):
    switches = [
        "exploration.decay_per_episode=0.995",
        "loss.target_update=episodes",
        "env.environment_kwargs={time_limit: 0.5}",  # episodes of 25 steps end in the run
    ]
    argv = ["train", "rocket_discrete_dqn", *_tiny("rocket_discrete_dqn"), *switches]
    assert cli.main([*argv, "--out", str(tmp_path)]) == 0
    tensors, metadata = policies.load_checkpoint(tmp_path / "checkpoint.safetensors")
    assert "episodes" in metadata["modules"] and int(tensors["episodes.episodes"]) > 0
    epsilon = _scalars(tmp_path, "train/epsilon")[-1][1]
    assert epsilon == pytest.approx(0.995 ** int(tensors["episodes.episodes"]), rel=1e-5)
    assert cli.main(["train", "--resume", str(tmp_path), "collector.total_frames=256"]) == 0


def test_a_stop_signal_during_the_final_evaluation_checkpoints_and_stops(tmp_path, monkeypatch):
    """SIGTERM while the run evaluates its last frames (past the collection loop) still stops
    with a checkpoint at those frames and says so, instead of killing the process."""
    evaluate = loop._Trainer.evaluate

    def signalled(self, frames):
        if frames >= self.run.cfg.collector.total_frames:
            os.kill(os.getpid(), signal.SIGTERM)
        return evaluate(self, frames)

    monkeypatch.setattr(loop._Trainer, "evaluate", signalled)
    run_dir = tmp_path / "run"
    overrides = [*_tiny("rocket_gimbal_td3"), "eval.interval=0"]
    with pytest.raises(loop.Stopped, match="at 192 frames.*all its frames are trained"):
        run.train("rocket_gimbal_td3", overrides, out=run_dir)
    _, metadata = policies.load_checkpoint(run_dir / "checkpoint.safetensors")
    assert metadata["frames"] == 192


def test_a_stop_signal_during_updates_waits_for_them_and_checkpoints(tmp_path, monkeypatch):
    """SIGTERM in the middle of an update (where TorchRL's TD3 loss has the target parameters
    swapped into the actor) is held until the batch's updates end, then checkpoints and stops:
    raised in there, it left tensordict failing with an error of its own, and no checkpoint."""
    finished = []
    update = ddpg.Learner.update

    def signalled(self, sample, buffer):
        if not finished:
            os.kill(os.getpid(), signal.SIGTERM)  # arrives now, inside the update
        result = update(self, sample, buffer)
        finished.append(True)
        return result

    monkeypatch.setattr(ddpg.Learner, "update", signalled)
    run_dir = tmp_path / "run"
    with pytest.raises(loop.Stopped, match="stopped by SIGTERM"):
        run.train("rocket_gimbal_td3", _tiny("rocket_gimbal_td3"), out=run_dir)
    _, recipe = run.load_recipe("rocket_gimbal_td3", _tiny("rocket_gimbal_td3"))
    assert len(finished) == recipe.optim.updates_per_batch  # the whole batch's updates
    _, metadata = policies.load_checkpoint(run_dir / "checkpoint.safetensors")
    assert metadata["frames"] > 0

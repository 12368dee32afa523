"""Stable-Baselines3 beside mjland's recipes: frames/s, and frames and wall-clock to a target.

    python benchmarks/sb3_compare.py [--tasks vertical rocket] [--max-frames 204800]
        [--target 0.5] [--eval-interval 20480] [--eval-episodes 20] [--seed 0] [--threads N]
        [--out FILE]

Needs the extra: pip install 'mjland[sb3]'. Each task trains twice from its recipe, one after
the other: with mjland's loop (`mjland train RECIPE` in a child process: the batched env,
TorchRL) and with SB3 on the task's Gymnasium id (DDPG for ship_landing/vertical, DQN for
rocket/discrete). The evaluation interval is rounded up to whole batches of the recipe and
`--max-frames` up to whole intervals. Both sides are judged at the same frames (every
interval) by mjland.evaluate on the same `--eval-episodes` episodes (seed 0, the recipe's task
kwargs), mjland's policy from its checkpoint there, SB3's model through `SB3Policy`, until the
first evaluation at or above `--target` success (or the cap).

Evaluations are left out of the clocks: their cost depends on the policy (a hovering policy
plays 60 s episodes, a crashing one a few seconds), not on the trainer. SB3 is evaluated
in-process with its clock stopped, and stops at the target. mjland's loop has no hook for
either: it trains to the cap with its own evaluation off, checkpointing at every interval;
each checkpoint's policy is kept and evaluated afterwards, and its wall-clock is the run's
`wall_s` the checkpoint records. Wall-clock counts from the start of a run (envs, networks,
collection, updates; checkpoints on mjland's side, a few ms each); frames/s of both is over the
same frames, those SB3 trained (to its target or the cap). Both train with torch's threads
(`--threads`, default torch's own choice; on a machine busy with other work, one thread
can be many times faster than oversubscribed ones).

SB3 gets the recipe's hyperparameters as far as SB3 has them (recipe -> SB3):

- env.num_envs worlds in one mujoco.batch -> a DummyVecEnv (make_vec_env) of as many envs,
  stepped one after the other; world i starts from seed + i on both sides.
- env.task_kwargs, env.environment_kwargs (time_limit, control_timestep) -> the Gymnasium
  env's keyword arguments. A policy trained at a longer control step is evaluated on the
  task's own, holding each action (mjland's protocol), SB3's through `SB3Policy` too.
- env.reward_scale -> a TransformReward wrapper with the same factor.
- collector.frames_per_batch, optim.updates_per_batch -> train_freq = frames_per_batch /
  num_envs vector steps, gradient_steps = updates_per_batch: the same updates per frame,
  made at the same frames.
- collector.init_random_frames (uniform actions) -> learning_starts (uniform actions).
- replay_buffer.size, replay_buffer.batch_size, loss.gamma -> buffer_size, batch_size, gamma.
- network hidden sizes and activation -> MultiInputPolicy's net_arch and activation_fn (the
  Dict observation flattened key by key and concatenated, as mjland's MLPs take it);
  network.input_scales -> `ScaledInputs`, the same factors in SB3's features extractor.
- optim.weight_decay -> Adam's weight_decay (Adam on both sides).
- DDPG optim.actor_lr, optim.critic_lr -> `TwoRateDDPG` (SB3's DDPG has one rate for both);
  with loss.td3, `TwoRateTD3` with the recipe's policy_delay, policy_noise and noise_clip.
- DDPG loss.tau after each update -> tau (SB3's DDPG updates its targets the same way).
- DDPG Ornstein-Uhlenbeck noise (sigma, theta, dt 0.01) annealed to sigma_end over
  exploration.annealing_frames -> OrnsteinUhlenbeckActionNoise (the same process) scaled by
  `AnnealedNoise`; Gaussian noise likewise.
- DQN exploration eps_start, eps_end, annealing_frames -> exploration_initial_eps,
  exploration_final_eps, exploration_fraction = annealing_frames / frames.
- DQN loss.tau after each update -> SB3 soft-updates once per vector step instead, with
  tau = 1 - (1 - tau) ** (updates per vector step): the target moves as far per batch.
- DQN optim.grad_clip -> max_grad_norm.
- loss.loss_function -> SB3's own: Huber for DQN (smooth_l1), MSE for DDPG (l2).

What SB3 has no match for, it trains without, and the table says so under each task
(`not_given`): DDPG's gradient clipping and demonstrations (DDPGfD), prioritized replay,
Double and Dueling DQN, n-step returns, DQfD, hard target updates, another loss function.
SB3's DDPG also updates its critic before its actor (mjland's takes both from one backward
pass), and SB3's replay keeps float64 observations (mjland's float32). Numbers depend on the
machine and its load; nothing is asserted.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
import torch

from mjland import evaluation, policies, tasks
from mjland.envs.gymnasium_env import gym_id
from mjland.train import config, envs, loop, run

try:
    import stable_baselines3
    from stable_baselines3 import DDPG, DQN, TD3
    from stable_baselines3.common.base_class import BaseAlgorithm
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.noise import (
        ActionNoise,
        NormalActionNoise,
        OrnsteinUhlenbeckActionNoise,
        VectorizedActionNoise,
    )
    from stable_baselines3.common.torch_layers import CombinedExtractor
    from stable_baselines3.common.utils import update_learning_rate
    from stable_baselines3.common.vec_env import DummyVecEnv
except ImportError:
    raise SystemExit("sb3_compare needs Stable-Baselines3: pip install 'mjland[sb3]'") from None

# --tasks name -> (recipe, SB3 algorithm)
TASKS = {
    "vertical": ("ship_landing_vertical_ddpg", DDPG),
    "gimbal": ("rocket_gimbal_td3", DDPG),
    "rocket": ("rocket_discrete_dqn", DQN),
}
_ACTIVATIONS = {"relu": torch.nn.ReLU, "tanh": torch.nn.Tanh, "elu": torch.nn.ELU}
_POLL_S = 0.05  # (s) how often the child's policy.safetensors is looked at


class SB3Policy:
    """An SB3 model as an mjland policy: observation dict -> model.predict(deterministic).

    A model trained at a longer `control_timestep` (s) than the env's holds each action for
    as many env steps, as mjland's own network policies do.
    """

    def __init__(self, model: BaseAlgorithm, name: str, control_timestep: float | None) -> None:
        self.model, self.name, self.control_timestep = model, name, control_timestep
        self.hold, self.calls, self.action = 1, 0, None

    def reset(self, env: Any, seed: int | None) -> None:
        if self.control_timestep is not None:
            self.hold = round(self.control_timestep / env.control_timestep())
        self.calls, self.action = 0, None

    def __call__(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        if self.calls % self.hold == 0:
            self.action, _ = self.model.predict(dict(observation), deterministic=True)
        self.calls += 1
        return self.action


class ScaledInputs(CombinedExtractor):
    """SB3's CombinedExtractor feeding (x - offset) * scale per observation key (the recipe's
    network.input_scales, or with `auto` its measured statistics, which mjland's networks
    apply to their inputs the same way)."""

    def __init__(
        self,
        observation_space: Any,
        scales: dict[str, Any],
        offsets: dict[str, Any] | None = None,
    ) -> None:
        super().__init__(observation_space)
        self.keys = list(observation_space.spaces)
        for key in self.keys:
            factor = torch.as_tensor(scales.get(key, 1.0), dtype=torch.float32)
            offset = torch.as_tensor((offsets or {}).get(key, 0.0), dtype=torch.float32)
            self.register_buffer(f"scale_{key}", factor)
            self.register_buffer(f"offset_{key}", offset)

    def forward(self, observations: dict[str, torch.Tensor]) -> torch.Tensor:
        scaled = {
            k: (observations[k] - getattr(self, f"offset_{k}")) * getattr(self, f"scale_{k}")
            for k in self.keys
        }
        return super().forward(scaled)


class AnnealedNoise(VectorizedActionNoise):
    """One noise process per env, scaled from 1 to `end` linearly over `frames` (all envs
    together), as the recipe's exploration modules anneal theirs."""

    def __init__(self, base_noise: ActionNoise, n_envs: int, end: float, frames: int) -> None:
        super().__init__(base_noise, n_envs)
        self.end, self.frames, self.seen = end, max(1, frames), 0

    def __call__(self) -> np.ndarray:
        scale = max(self.end, 1.0 - (1.0 - self.end) * self.seen / self.frames)
        self.seen += self.n_envs
        return scale * super().__call__()


class TwoRates:
    """For SB3's DDPG and TD3: the actor's own learning rate (SB3 gives actor and critic one)."""

    def __init__(self, *args: Any, actor_lr: float, **kwargs: Any) -> None:
        self.actor_lr = actor_lr
        super().__init__(*args, **kwargs)

    def _update_learning_rate(self, optimizers: Any) -> None:
        super()._update_learning_rate(self.critic.optimizer)
        update_learning_rate(self.actor.optimizer, self.actor_lr)


class TwoRateDDPG(TwoRates, DDPG):
    """SB3's DDPG with the actor's own learning rate."""


class TwoRateTD3(TwoRates, TD3):
    """SB3's TD3 with the actor's own learning rate."""


class EvaluateEveryInterval(BaseCallback):
    """Evaluates at the end of each batch (after its updates) that reaches a multiple of
    `interval` frames, with the training clock stopped; stops training at the target."""

    def __init__(self, judge: Any, interval: int, target: float) -> None:
        super().__init__()
        self.judge, self.interval, self.target = judge, interval, target
        self.curve: list[dict[str, float]] = []
        self.started, self.evaluating_s, self.previous = time.perf_counter(), 0.0, 0

    def evaluate(self) -> None:
        """Evaluates the greedy policy now; adds (frames, success rate, wall_s) to the curve."""
        begun = time.perf_counter()
        self.curve.append(
            {
                "frames": self.model.num_timesteps,
                "success_rate": self.judge(self.model),
                "wall_s": begun - self.started - self.evaluating_s,
            }
        )
        self.evaluating_s += time.perf_counter() - begun

    def reached(self) -> bool:
        """Returns whether the last evaluation reached the target."""
        return bool(self.curve) and self.curve[-1]["success_rate"] >= self.target

    def _on_rollout_start(self) -> None:
        frames = self.model.num_timesteps
        if loop.due(frames, self.previous, self.interval):
            self.evaluate()
        self.previous = frames

    def _on_step(self) -> bool:
        return not self.reached()


def not_given(cfg: dict[str, Any]) -> list[str]:
    """Returns the recipe's settings SB3's algorithm has no match for (it trains without)."""
    checks = {
        "prioritized replay": cfg["replay_buffer"]["prioritized"],
        f"gradient clipping at {cfg['optim']['grad_clip']:g}": (
            cfg["algorithm"] == "ddpg" and cfg["optim"]["grad_clip"] > 0
        ),
    }
    loss = cfg["loss"]["loss_function"]
    if cfg["algorithm"] == "ddpg":
        demonstrations = cfg.get("demonstrations", {"episodes": 0, "bc_weight": 0.0})
        checks[
            f"{demonstrations['episodes']} demonstration episodes with behaviour cloning "
            f"weight {demonstrations['bc_weight']:g} (DDPGfD)"
        ] = demonstrations["episodes"] > 0
        checks[f"{loss} critic loss (SB3: MSE)"] = loss != "l2"
    else:
        checks.update(
            {
                f"{loss} TD loss (SB3: Huber)": loss != "smooth_l1",
                "Double DQN": cfg["loss"]["double"],
                "dueling head": cfg["network"]["dueling"],
                f"{cfg['loss']['n_steps']}-step returns": cfg["loss"]["n_steps"] > 1,
                "hard target updates": cfg["loss"]["target_update"] == "hard",
                "DQfD": cfg["dqfd"]["enabled"],
            }
        )
    return [name for name, present in checks.items() if present]


def check_usable(recipe: str, cfg: dict[str, Any]) -> None:
    """Raises SystemExit when SB3 cannot train a recipe's env at all."""
    env = cfg["env"]
    unknown = sorted(set(env["environment_kwargs"]) - {"time_limit", "control_timestep"})
    if unknown:
        raise SystemExit(
            f"{recipe}: env.environment_kwargs {', '.join(unknown)} cannot reach a Gymnasium "
            "env (it takes time_limit and control_timestep)"
        )
    if env["num_envs"] < 1 or cfg["collector"]["frames_per_batch"] % env["num_envs"]:
        raise SystemExit(
            f"{recipe}: collector.frames_per_batch must be a multiple of env.num_envs, got "
            f"{cfg['collector']['frames_per_batch']} and {env['num_envs']}"
        )


def make_sb3(cfg: dict[str, Any], algorithm: type, frames: int) -> BaseAlgorithm:
    """Returns the SB3 model of a recipe on its Gymnasium id, to train for `frames` at most."""
    domain, task = tasks.split_name(cfg["env"]["task"])
    num_envs = cfg["env"]["num_envs"]
    reward_scale = cfg["env"].get("reward_scale", 1.0)
    env = make_vec_env(
        gym_id(domain, task),
        n_envs=num_envs,
        seed=cfg["seed"],  # world i from seed + i, as in mjland's batched env
        env_kwargs={**cfg["env"]["task_kwargs"], **cfg["env"]["environment_kwargs"]},
        vec_env_cls=DummyVecEnv,
        wrapper_class=None if reward_scale == 1.0 else gymnasium.wrappers.TransformReward,
        wrapper_kwargs=None if reward_scale == 1.0 else {"func": lambda r: reward_scale * r},
    )
    collector, optim, loss = cfg["collector"], cfg["optim"], cfg["loss"]
    steps_per_batch = collector["frames_per_batch"] // num_envs  # (vector steps)
    warmup = max(collector["init_random_frames"], cfg["replay_buffer"]["batch_size"])
    shared = {
        "buffer_size": cfg["replay_buffer"]["size"],
        "batch_size": cfg["replay_buffer"]["batch_size"],
        # SB3 acts randomly while frames < learning_starts and trains once frames >
        # learning_starts: warmup - 1 gives the recipe's random frames and first update.
        "learning_starts": warmup - 1,
        "gamma": loss["gamma"],
        "train_freq": (steps_per_batch, "step"),
        "gradient_steps": optim["updates_per_batch"],
        "seed": cfg["seed"],
        "device": cfg["device"],
    }
    network = {
        "activation_fn": _ACTIVATIONS[cfg["network"]["activation"]],
        "optimizer_kwargs": {"weight_decay": optim["weight_decay"]},
    }
    scales = cfg["network"].get("input_scales")
    if scales:
        # auto: the statistics mjland's run measures from the same recipe and seed
        statistics = None
        if scales == "auto":
            recipe_env = config.from_mapping(run.RECIPES[cfg["algorithm"]], cfg).env
            statistics = envs.input_statistics(recipe_env, cfg["seed"])
        inputs = envs.network_inputs(cfg["env"]["task"], scales, statistics)
        network["features_extractor_class"] = ScaledInputs
        network["features_extractor_kwargs"] = {
            "scales": {entry[0]: entry[2] for entry in inputs},
            "offsets": {entry[0]: entry[3] for entry in inputs if len(entry) > 3},
        }
    exploration = cfg["exploration"]
    if algorithm is DQN:
        updates_per_step = optim["updates_per_batch"] / steps_per_batch
        return DQN(
            "MultiInputPolicy",
            env,
            learning_rate=optim["lr"],
            tau=1.0 - (1.0 - loss["tau"]) ** updates_per_step,
            target_update_interval=num_envs,  # (frames) once per vector step
            exploration_initial_eps=exploration["eps_start"],
            exploration_final_eps=exploration["eps_end"],
            exploration_fraction=exploration["annealing_frames"] / frames,
            max_grad_norm=optim["grad_clip"] or math.inf,
            policy_kwargs={"net_arch": config.hidden_sizes(cfg["network"]["hidden"]), **network},
            **shared,
        )
    size = env.action_space.shape
    sigma = np.full(size, exploration["sigma"])
    if exploration["noise"] == "ou":
        base = OrnsteinUhlenbeckActionNoise(np.zeros(size), sigma, theta=exploration["theta"])
    else:
        base = NormalActionNoise(np.zeros(size), sigma)
    end = exploration["sigma_end"] / exploration["sigma"] if exploration["sigma"] else 0.0
    twin = {}
    if loss.get("td3"):  # the recipe's loss.td3: SB3's TD3 with the same delays and noise
        twin = {
            "policy_delay": loss["policy_delay"],
            "target_policy_noise": loss["policy_noise"],
            "target_noise_clip": loss["noise_clip"],
        }
    return (TwoRateTD3 if twin else TwoRateDDPG)(
        "MultiInputPolicy",
        env,
        **twin,
        learning_rate=optim["critic_lr"],
        actor_lr=optim["actor_lr"],
        tau=loss["tau"],
        action_noise=AnnealedNoise(base, num_envs, end, exploration["annealing_frames"]),
        policy_kwargs={
            "net_arch": {
                "pi": config.hidden_sizes(cfg["network"]["actor_hidden"]),
                "qf": config.hidden_sizes(cfg["network"]["critic_hidden"]),
            },
            **network,
        },
        **shared,
    )


def judge(cfg: dict[str, Any], policy: Any, episodes: int) -> float:
    """Returns the success rate mjland.evaluate gives a policy on the benchmark's episodes.

    On the task's own control step, as mjland's runs evaluate (a policy trained at a longer
    one holds its actions), and on one torch thread: a network acting on one observation at a
    time gains nothing from more, and on a loaded machine their spinning made evaluations
    several times slower.
    """
    environment_kwargs = dict(cfg["env"]["environment_kwargs"])
    environment_kwargs.pop("control_timestep", None)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        report = evaluation.evaluate(
            cfg["env"]["task"],
            policy,
            episodes=episodes,
            seed=0,
            task_kwargs={**cfg["env"]["task_kwargs"], **cfg["eval"]["task_kwargs"]},
            environment_kwargs=environment_kwargs or None,
        )
    finally:
        torch.set_num_threads(threads)
    return report["success_rate"]


def train_sb3(
    cfg: dict[str, Any], algorithm: type, interval: int, frames: int, args: argparse.Namespace
) -> dict[str, Any]:
    """Trains SB3 until the target or `frames`; returns its evaluation curve."""
    timestep = cfg["env"]["environment_kwargs"].get("control_timestep")

    def success_rate(model: BaseAlgorithm) -> float:
        return judge(cfg, SB3Policy(model, algorithm.__name__, timestep), args.eval_episodes)

    callback = EvaluateEveryInterval(success_rate, interval, args.target)
    model = make_sb3(cfg, algorithm, frames)
    label = "TD3" if isinstance(model, TwoRateTD3) else algorithm.__name__
    model.set_logger(Logger(folder=None, output_formats=[]))  # else SB3 leaves /tmp/SB3-* folders
    model.learn(total_timesteps=frames, callback=callback)
    if not callback.reached():
        callback.evaluate()  # the cap: the end of the last batch
    model.get_env().close()
    walls = {point["frames"]: point["wall_s"] for point in callback.curve}
    return {"trainer": f"SB3 {label}", "curve": callback.curve, "wall_s": walls}


def run_mjland(recipe: str, overrides: list[str], folder: Path, threads: int) -> dict[int, Path]:
    """Runs `mjland train` to its total_frames; returns a copy of each checkpoint's policy.

    Every checkpoint replaces RUN/policy.safetensors (atomically); the first copy of each frame
    count is kept (the final checkpoint repeats the last one, after mjland's own evaluation).
    """
    run, kept = folder / "run", folder / "policies"
    kept.mkdir(parents=True)
    command = [sys.executable, "-m", "mjland.cli", "train", recipe, *overrides, "--out", run]
    log = folder / "train.log"
    snapshots: dict[int, Path] = {}
    seen = None
    with log.open("w") as output:
        environment = {**os.environ, "OMP_NUM_THREADS": str(threads)} if threads else None
        child = subprocess.Popen(command, stdout=output, stderr=subprocess.STDOUT, env=environment)
        try:
            while True:
                running = child.poll() is None
                try:
                    stat = (run / "policy.safetensors").stat()
                except FileNotFoundError:
                    stat = None
                if stat is not None and (stat.st_ino, stat.st_mtime_ns) != seen:
                    seen = (stat.st_ino, stat.st_mtime_ns)
                    copy = shutil.copyfile(run / "policy.safetensors", kept / "latest.safetensors")
                    frames = int(policies.load_checkpoint(copy)[1]["frames"])
                    if frames not in snapshots:
                        snapshots[frames] = copy.rename(kept / f"{frames}.safetensors")
                if not running:
                    break
                time.sleep(_POLL_S)
        finally:
            if child.poll() is None:  # this benchmark was stopped: stop its child too
                child.kill()
                child.wait()
    if child.returncode != 0:
        raise RuntimeError(f"mjland train exited {child.returncode}:\n{log.read_text()[-2000:]}")
    return snapshots


def train_mjland(
    recipe: str, cfg: dict[str, Any], interval: int, frames: int, args: argparse.Namespace
) -> dict[str, Any]:
    """Trains mjland's recipe to `frames`; returns its evaluation curve up to the target and
    the wall-clock of every checkpoint."""
    overrides = [
        f"seed={cfg['seed']}",
        f"collector.total_frames={frames}",
        f"logger.checkpoint_interval={interval}",
        "replay_buffer.checkpoint=false",  # policies are what is kept, not the buffer
        "eval.interval=0",  # only its final one (outside the clock): evaluated here instead
        "eval.episodes=1",
        "logger.tensorboard=false",
    ]
    with tempfile.TemporaryDirectory() as folder:
        snapshots = run_mjland(recipe, overrides, Path(folder), args.threads)
        missing = [f for f in range(interval, frames + 1, interval) if f not in snapshots]
        if missing:
            raise RuntimeError(
                f"{recipe}: missed the checkpoints at {missing} frames (written faster than "
                f"they were copied); use a larger --eval-interval"
            )
        walls = {at: policies.load_checkpoint(path)[1]["wall_s"] for at, path in snapshots.items()}
        curve = []
        for at in range(interval, frames + 1, interval):
            rate = judge(cfg, str(snapshots[at]), args.eval_episodes)
            curve.append({"frames": at, "success_rate": rate, "wall_s": walls[at]})
            if rate >= args.target:
                break
    return {"trainer": "mjland", "curve": curve, "wall_s": walls}


def to_target(side: dict[str, Any], target: float) -> dict[str, Any]:
    """Adds the frames and wall-clock of the first evaluation at or above the target (None
    when none reached it) and the last evaluation's success rate to a side."""
    reached = next((p for p in side["curve"] if p["success_rate"] >= target), None)
    return {
        **side,
        "success_rate": side["curve"][-1]["success_rate"],
        "frames_to_target": None if reached is None else reached["frames"],
        "wall_s_to_target": None if reached is None else reached["wall_s"],
    }


def compare(name: str, args: argparse.Namespace) -> dict[str, Any]:
    """Trains one task both ways; returns both sides' numbers and their ratios."""
    recipe, algorithm = TASKS[name]
    seed = f"seed={config.TRAINING_SEED_MIN + args.seed}"
    cfg = config.to_mapping(run.load_recipe(recipe, [seed])[1])
    check_usable(recipe, cfg)
    per_batch = cfg["collector"]["frames_per_batch"]
    interval = per_batch * math.ceil(args.eval_interval / per_batch)
    frames = interval * math.ceil(args.max_frames / interval)
    mjland_side = to_target(train_mjland(recipe, cfg, interval, frames, args), args.target)
    sb3_side = to_target(train_sb3(cfg, algorithm, interval, frames, args), args.target)
    # frames/s over the same frames, those SB3 trained: mjland has a checkpoint there too.
    span = sb3_side["curve"][-1]["frames"]
    for side in (mjland_side, sb3_side):
        side["frames_per_s"] = span / side["wall_s"][span]
    wall_ratio = None
    if mjland_side["wall_s_to_target"] is not None and sb3_side["wall_s_to_target"] is not None:
        wall_ratio = mjland_side["wall_s_to_target"] / sb3_side["wall_s_to_target"]
    return {
        "task": cfg["env"]["task"],
        "recipe": recipe,
        "eval_interval": interval,
        "max_frames": frames,
        "frames_per_s_over": span,
        "not_given_to_sb3": not_given(cfg),
        "mjland": mjland_side,
        "sb3": sb3_side,
        "frames_per_s_ratio": mjland_side["frames_per_s"] / sb3_side["frames_per_s"],
        "wall_s_to_target_ratio": wall_ratio,
    }


def print_table(results: list[dict[str, Any]], target: float) -> None:
    """Prints one row per task and trainer, then each task's ratios."""
    goal = f"{target:.0%}"
    print(
        f"{'task':22} {'trainer':9} {'frames/s':>9} {'evaluated to':>12} {'success':>8} "
        f"{'frames to ' + goal:>14} {'wall s to ' + goal:>14}"
    )
    for result in results:
        for side in (result["mjland"], result["sb3"]):
            reached = side["frames_to_target"] is not None
            print(
                f"{result['task']:22} {side['trainer']:9} {side['frames_per_s']:9.0f} "
                f"{side['curve'][-1]['frames']:12d} {side['success_rate']:8.0%} "
                f"{side['frames_to_target'] if reached else 'not reached':>14} "
                f"{format(side['wall_s_to_target'], '.1f') if reached else '-':>14}"
            )
    print()
    for result in results:
        if result["wall_s_to_target_ratio"] is not None:
            wall = f"{result['wall_s_to_target_ratio']:.2f}x"
        else:
            sides = (result["mjland"], result["sb3"])
            missing = " and ".join(s["trainer"] for s in sides if s["frames_to_target"] is None)
            wall = f"not reached by {missing} within {result['max_frames']} frames"
        print(
            f"{result['task']}: frames/s mjland / SB3 {result['frames_per_s_ratio']:.2f}x "
            f"(over {result['frames_per_s_over']} frames); wall-clock to {goal} mjland / SB3: "
            f"{wall}"
        )
        if result["not_given_to_sb3"]:
            print(f"  SB3 trains without the recipe's {'; '.join(result['not_given_to_sb3'])}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="+", choices=list(TASKS), default=list(TASKS))
    parser.add_argument("--max-frames", type=int, default=204800, help="frames cap per trainer")
    parser.add_argument("--target", type=float, default=0.5, help="evaluation success rate")
    parser.add_argument("--eval-interval", type=int, default=20480, help="frames between evals")
    parser.add_argument("--eval-episodes", type=int, default=20, help="episodes per evaluation")
    parser.add_argument("--seed", type=int, default=0, help="training seed: 2**30 + SEED")
    parser.add_argument("--threads", type=int, default=0, help="torch threads (0: its default)")
    parser.add_argument("--out", type=Path, help="also write the numbers to this JSON file")
    args = parser.parse_args()
    if min(args.max_frames, args.eval_interval, args.eval_episodes) < 1:
        parser.error("--max-frames, --eval-interval and --eval-episodes must be positive")
    if args.threads:
        torch.set_num_threads(args.threads)
    print(
        f"stable-baselines3 {stable_baselines3.__version__}, torch {torch.__version__}, "
        f"torch threads: {torch.get_num_threads()}"
    )
    results = [compare(name, args) for name in args.tasks]
    print_table(results, args.target)
    if args.out is not None:
        numbers = {"target": args.target, "eval_episodes": args.eval_episodes, "tasks": results}
        args.out.write_text(json.dumps(numbers, indent=2) + "\n")


if __name__ == "__main__":
    main()

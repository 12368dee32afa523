"""The one training loop: collect, store, update, evaluate, keep the best, checkpoint.

An algorithm (mjland.train.ddpg, dqn, sac, ppo) provides a `Learner`: its networks, losses
and optimizers, the exploring policy the collector acts with, how a collected batch becomes
replay transitions and how a sampled batch updates the networks. The loop does the rest, the
same for every algorithm. PPO runs on it on-policy: its buffer holds one batch, which each
batch replaces, and its sampler draws without replacement.

    restore (--resume) -> demonstrations, pre-training -> for each collected batch:
        log episodes -> store -> advance exploration -> updates (after warm-up) -> sync
        -> evaluate and keep the best (eval.interval) -> checkpoint (logger.checkpoint_interval)
    -> final evaluation -> checkpoint -> learning curve

Ctrl-C (SIGINT) and SIGTERM (what `timeout`, `kill` and cluster schedulers send) checkpoint
first, then raise Stopped, so `--resume` continues from where it stopped; a signal that comes
while a batch is being stored, or while its updates run, waits for them to be whole. The envs
of a resumed run start fresh episodes seeded `seed + frames`, so it never replays an earlier
episode.
"""

from __future__ import annotations

import contextlib
import copy
import logging
import math
import signal
import sys
import threading
from collections.abc import Iterator, Mapping
from typing import Any, Protocol

import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.objectives import SoftUpdate

from mjland import policies
from mjland.evaluation import evaluate_fastest
from mjland.evaluation.protocol import headline
from mjland.sim.files import remove_leftovers
from mjland.train import checkpoints, collect, envs, replay
from mjland.train.config import Run, TrainingError
from mjland.train.logs import RunLogger, truncate_logs

_DEFAULT_THREADS = torch.get_num_threads()  # torch's own choice, before any run set it


class Learner(Protocol):
    """What an algorithm gives the loop; built from the run, before the loop starts."""

    modules: dict[str, torch.nn.Module]  # saved in checkpoints: losses (with targets), exploration
    optimizers: dict[str, torch.optim.Optimizer]
    policy: Any  # the exploring TensorDict policy the collector acts with
    network: torch.nn.Module  # the greedy network a shipped policy runs
    network_spec: dict[str, Any]  # its spec (mjland.policies.build_network)
    action: dict[str, Any]  # {"kind": "discrete"} or {"kind": "continuous", "low", "high"}
    sampler: Any  # the buffer's TorchRL sampler, or None for the recipe's (mjland.train.replay)

    def demonstrations(self) -> TensorDictBase | None:
        """Returns baseline transitions to keep in the buffer for good, or None."""

    def pretrain(self, buffer: Any) -> dict[str, float]:
        """Pre-trains before any collection (on the buffer's demonstrations alone, or from a
        teacher); returns the last update's scalars, {} when it did nothing."""

    def transitions(self, batch: TensorDictBase) -> TensorDictBase:
        """Returns the replay buffer's rows of a collected batch (flat)."""

    def explored(self, frames: int) -> dict[str, float]:
        """Advances exploration by `frames` collected frames; returns scalars to log."""

    def update(self, sample: TensorDictBase, buffer: Any) -> dict[str, float]:
        """Takes one gradient step on a sampled batch; returns the scalars to log."""


class Stopped(KeyboardInterrupt):
    """SIGINT or SIGTERM stopped a run after it checkpointed; `signal` is the signal's number."""

    def __init__(self, message: str, signum: int) -> None:
        super().__init__(message)
        self.signal = signum


class _StopSignals:
    """Turns SIGINT and SIGTERM into Stopped while installed, holding a signal back while
    `held()` (a batch being stored, the updates of a batch) and raising it at the end of the
    block.

    Handlers can only be installed from the main thread; elsewhere the block runs as is.
    """

    _SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.pending: int | None = None
        self._holding = False
        self._previous: dict[int, Any] = {}

    def __enter__(self) -> _StopSignals:
        if threading.current_thread() is threading.main_thread():
            self._previous = {s: signal.signal(s, self._handle) for s in self._SIGNALS}
        return self

    def __exit__(self, *exc: object) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)

    def _handle(self, signum: int, frame: Any) -> None:
        if self._holding:
            self.pending = signum
            return
        raise Stopped(signal.Signals(signum).name, signum)

    @contextlib.contextmanager
    def held(self) -> Iterator[None]:
        """Holds a signal back until the end of the block."""
        self._holding = True
        try:
            yield
        finally:
            self._holding = False
        if self.pending is not None:
            raise Stopped(signal.Signals(self.pending).name, self.pending)


def _stopped(interrupt: KeyboardInterrupt, when: str, then: str) -> Stopped:
    """Returns the Stopped a run raises for `interrupt` (Ctrl-C, or a signal that _StopSignals
    raised): "stopped by SIGNAL <when>: <then>"."""
    signum = getattr(interrupt, "signal", signal.SIGINT)
    return Stopped(f"stopped by {signal.Signals(signum).name} {when}: {then}", signum)


def quiet_torchrl() -> None:
    """Keeps TorchRL's INFO lines off stderr, where the progress bar lives."""
    logging.getLogger("torchrl").setLevel(logging.WARNING)


def adam(params: Any, lr: float, weight_decay: float = 0.0) -> torch.optim.Adam:
    """Returns torch's Adam in its fused form (one kernel for all parameters: about half the
    cost of the per-tensor loop on a CPU)."""
    return torch.optim.Adam(params, lr=lr, weight_decay=weight_decay, fused=True)


class FusedSoftUpdate(SoftUpdate):
    """TorchRL's SoftUpdate (target <- target + tau (online - target), every parameter),
    stepped in one torch._foreach_lerp_ over all of them: the same values bit for bit, at
    about a seventh of the cost of a lerp_ per TensorDict leaf. The pairs are gathered on the
    first step and held: checkpoint loads and target copies write into those same tensors."""

    _pairs: tuple[list[torch.Tensor], list[torch.Tensor]] | None = None

    def step(self) -> None:
        if self._pairs is None:
            super().step()  # TorchRL's own checks and the first update
            self._pairs = self._gather()
            return
        torch._foreach_lerp_(self._pairs[1], self._pairs[0], 1.0 - self.eps)

    def _gather(self) -> tuple[list[torch.Tensor], list[torch.Tensor]]:
        sources, targets = [], []
        for key, source in self._sources.items():
            target = self._targets.get(f"target_{key}")
            if isinstance(source, TensorDictBase):
                source, target = source.flatten_keys(), target.flatten_keys()
                leaves = [(value, target.get(k)) for k, value in source.items()]
            else:
                leaves = [(source, target)]
            for online, held in leaves:
                sources.append(online.data)
                targets.append(held.data)
        return sources, targets


def compiled(run: Run, function: Any) -> Any:
    """Returns `function` (a loss module or method) through torch.compile when the recipe
    asks for it (`compile`), as TorchRL's own training scripts do, else unchanged. The
    module's parameters and state stay the uncompiled module's, so checkpoints do not change.
    """
    return torch.compile(function) if run.cfg.compile else function


def seed_everything(seed: int) -> None:
    """Seeds what training draws from: torch (exploration, replay sampling, initial weights)
    and numpy's global generator (TorchRL's PrioritizedSampler samples with it)."""
    torch.manual_seed(seed)
    np.random.seed(seed % 2**32)  # noqa: NPY002 (TorchRL samples with the global one)


def due(frames: int, previous: int, interval: int) -> bool:
    """Returns whether a multiple of `interval` was crossed going from `previous` to `frames`."""
    return interval > 0 and frames // interval > previous // interval


def check_finite(parts: Mapping[str, float], frames: int, run: Run) -> None:
    """Raises TrainingError when an update's loss is NaN or infinite: the networks are lost,
    and going on would collect with them (every action NaN) until the final evaluation."""
    loss = parts.get("train/loss")
    if loss is not None and not math.isfinite(loss):
        saved = (run.dir / "checkpoint.safetensors").is_file()
        raise TrainingError(
            f"the loss became {loss} at {frames} frames: training diverged (lower the learning "
            "rates or check env.reward_scale and network.input_scales); "
            + (f"{run.dir}'s last checkpoint is from before" if saved else "no checkpoint yet")
        )


def evaluate_policy(run: Run, policy: Any) -> dict[str, Any]:
    """Evaluates a greedy policy with mjland.evaluate on the recipe's evaluation seeds.

    On the task's own control step, as users evaluate: a policy trained at a longer one holds
    its actions (policies.NetworkPolicy), which repeats the training env's physics exactly.
    """
    cfg = run.cfg.eval
    environment_kwargs = dict(run.cfg.env.environment_kwargs)
    environment_kwargs.pop("control_timestep", None)
    return evaluate_fastest(  # the same report as mjland.evaluate, on many worlds
        run.task,
        policy,
        episodes=cfg.episodes,
        seed=cfg.seed,
        task_kwargs={**run.cfg.env.task_kwargs, **cfg.task_kwargs},
        environment_kwargs=environment_kwargs or None,
    )


def evaluation_scalars(report: Mapping[str, Any], run: Run) -> dict[str, float]:
    """Returns the scalars logged of an evaluation report: success, the return's mean, min
    and max, the mean episode length in control steps, and the run's wall clock so far."""
    numbers = headline(report)
    values = {"eval/success_rate": numbers.pop("success_rate"), "eval/wall_s": run.wall_s}
    values.update({f"eval/{name}": value for name, value in numbers.items()})
    return values


class _Trainer:
    """One run of the loop: the learner, buffer, logger and their bookkeeping."""

    def __init__(self, run: Run, learner: Learner) -> None:
        self.run, self.learner = run, learner
        self.buffer = replay.make_replay_buffer(
            run.cfg.replay_buffer, learner.sampler, envs.float_image_keys(run.cfg.env.task)
        )
        self.extra: dict[str, Any] = {}
        remove_leftovers(run.dir)  # the temporary files of writes a kill interrupted
        if run.resumed:
            self.extra = checkpoints.restore_training(
                run, learner.modules, learner.optimizers, self.buffer
            )
            truncate_logs(run.dir / "logs", run.frames)  # rows logged after the checkpoint
        elif run.initial is not None:
            taken = checkpoints.initialise_networks(learner.modules, learner.network, run.initial)
            print(f"{run.dir}: starts from {run.initial['path']}: {taken}", file=sys.stderr)
        self.logger = RunLogger(run, run.cfg.collector.total_frames)
        self.policy_section = checkpoints.policy_metadata(run, learner.network_spec, learner.action)

    def greedy_policy(self) -> policies.NetworkPolicy:
        """Returns a copy of the greedy network as a policy mjland.evaluate runs."""
        network = copy.deepcopy(self.learner.network).cpu().eval()
        keys = [entry[0] for entry in self.learner.network_spec["inputs"]]
        return policies.NetworkPolicy(
            network,
            keys,
            self.learner.action,
            "network",
            self.run.training_timestep(),
            self.run.cfg.env.frame_stack,
        )

    def evaluate(self, frames: int) -> dict[str, Any]:
        """Evaluates the greedy policy, logs it, keeps it if it is the run's best so far."""
        report = evaluate_policy(self.run, self.greedy_policy())
        self.logger.log(evaluation_scalars(report, self.run), frames)
        checkpoints.keep_best(self.run, frames, self.learner.network, self.policy_section, report)
        return report

    def checkpoint(self, frames: int) -> None:
        """Writes the run's checkpoint, its policy and (when configured) its buffer."""
        learner = self.learner
        checkpoints.save_training(
            self.run,
            frames,
            learner.modules,
            learner.optimizers,
            (learner.network, self.policy_section),
            self.buffer,
            self.extra,
        )

    def add_demonstrations(self) -> bool:
        """Keeps the learner's demonstrations in the buffer for good, then pre-trains (on them,
        or as the learner does); returns whether it pre-trained.

        A resumed run whose buffer came back already holds them (and was pre-trained).
        """
        buffer = self.buffer
        if buffer.writer.protected:
            return False
        demos = self.learner.demonstrations()
        if demos is not None:
            buffer.extend(demos)
            buffer.writer.protected = len(demos)
        pretrained = False
        if not self.extra.get("pretrained"):
            parts = self.learner.pretrain(buffer)
            if parts:
                self.logger.log({f"pretrain/{k.split('/')[-1]}": v for k, v in parts.items()}, 0)
            pretrained = bool(parts)
        self.extra["pretrained"] = True
        return pretrained


def train(run: Run, make_learner: Any, updates: int | None = None) -> dict[str, Any]:
    """Trains a run with the learner `make_learner(run)` builds, after seeding (so that the
    networks start from the seed); returns its summary."""
    quiet_torchrl()
    seed_everything(run.cfg.seed)
    return train_loop(run, make_learner(run), updates)


def train_loop(run: Run, learner: Learner, updates: int | None = None) -> dict[str, Any]:
    """Trains a run with its learner through the loop; returns its summary.

    `updates`: gradient steps per collected batch (default: the recipe's
    optim.updates_per_batch).

    The summary: frames, frames/s and updates/s of collection with updates (the final
    evaluation left out), the last evaluation report, and the number of updates.
    """
    cfg = run.cfg
    # Small networks gain little from more threads, and torch's default (one per core)
    # competes with the batched env and any other run for the same cores
    # (benchmarks/train_speed.py --threads compares).
    torch.set_num_threads(cfg.threads or _DEFAULT_THREADS)
    trainer = _Trainer(run, learner)
    frames = run.frames
    try:
        with _StopSignals():  # before the first collected frame: a stop ends the run in one line
            pretrained = trainer.add_demonstrations()
            if pretrained and getattr(learner, "evaluates_pretraining", False):
                trainer.evaluate(frames)  # what it made, kept when no later one beats it
    except KeyboardInterrupt as interrupt:  # nothing since the last checkpoint (if any) to keep
        then = (
            f"its last checkpoint stands: continue with `mjland train --resume {run.dir}`"
            if (run.dir / "checkpoint.safetensors").exists()
            else f"no checkpoint yet, start it again (--out {run.dir})"
        )
        when = "before the first collected frame (demonstrations or pre-training)"
        raise _stopped(interrupt, when, then) from None
    buffer, logger = trainer.buffer, trainer.logger
    total_frames = cfg.collector.total_frames
    collector, sync = collect.make_collector(
        run, learner.policy, seed=cfg.seed + frames, total_frames=max(0, total_frames - frames)
    )
    warmup = max(cfg.collector.init_random_frames, cfg.replay_buffer.batch_size)
    report: dict[str, Any] | None = None
    evaluated_at = -1
    parts: dict[str, float] = {}
    logger.start()
    stops = _StopSignals()
    try:
        with stops:  # until the last checkpoint: a stop during the final evaluation keeps it too
            try:  # the collector lives as long as the loop
                for batch in collect.batches(collector, cfg.collector.timeout_s):
                    previous = frames
                    with stops.held():  # frames counts a batch once the buffer holds all of it
                        buffer.extend(learner.transitions(batch))
                        exploration = learner.explored(batch.numel())
                        frames += batch.numel()
                    replay.anneal_beta(buffer, cfg.replay_buffer, frames / total_frames)
                    logger.log(logger.episodes(batch), frames)
                    if frames >= warmup and len(buffer) >= cfg.replay_buffer.batch_size:
                        # Held too: TorchRL's losses swap target parameters into the networks
                        # for part of an update, and a stop raised in there leaves them swapped
                        # (tensordict then fails with an error of its own instead of Stopped).
                        with stops.held():
                            for _ in range(updates or cfg.optim.updates_per_batch):
                                parts = learner.update(buffer.sample(), buffer)
                                logger.updates += 1
                            sync()
                        check_finite(parts, frames, run)
                    logger.log({**parts, **exploration}, frames)
                    if due(frames, previous, cfg.eval.interval):
                        report, evaluated_at = trainer.evaluate(frames), frames
                    if due(frames, previous, cfg.logger.checkpoint_interval):
                        trainer.checkpoint(frames)
                    logger.progress(
                        frames, frames - previous, {"loss": parts.get("train/loss", np.nan)}
                    )
            finally:
                collect.shutdown(collector)
            rates = logger.rates(frames)  # collection + updates, before the final evaluation
            if evaluated_at != frames:
                report = trainer.evaluate(frames)
            logger.log(rates, frames)
            with stops.held():
                trainer.checkpoint(frames)
    except KeyboardInterrupt as interrupt:
        trainer.checkpoint(frames)  # keep what was trained: --resume continues from here
        then = (
            f"continue with `mjland train --resume {run.dir}`"
            if frames < total_frames
            else "all its frames are trained (its policy is in the run folder)"
        )
        raise _stopped(interrupt, f"at {frames} frames, after a checkpoint", then) from None
    logger.close()
    return {"frames": frames, **rates, "eval": report, "updates": logger.updates}

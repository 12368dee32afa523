"""DDPG on mjland's continuous tasks (the shipboard landing paper's algorithm).

    mjland train ship_landing_vertical_ddpg [section.key=value ...] [--resume RUN_DIR]

A deterministic actor (MLP, tanh-squashed into the action bounds) and a Q critic on
(observation, action), each with a target copy updated softly (target += tau (online -
target) after every update); exploration adds Ornstein-Uhlenbeck (`exploration.noise=ou`,
reset at each episode start through InitTracker) or Gaussian noise, annealed from `sigma` to
`sigma_end`. TD targets bootstrap unless `terminated`.

Demonstrations (`demonstrations.episodes`, DDPGfD: Vecerik et al. 2017): episodes of the task's
baseline controller recorded into the replay buffer before training and never overwritten;
with `bc_weight` the actor's loss adds that weight times the behaviour-cloning error on the
demonstrated transitions; with `q_filter` only where the critic rates the demonstrated action
above the actor's (the Q filter of Nair et al. 2018), so the actor leaves the demonstrations
where it does better.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule, TensorDictSequential
from torchrl.modules import (
    AdditiveGaussianModule,
    OrnsteinUhlenbeckProcessModule,
    TanhModule,
    ValueOperator,
)
from torchrl.objectives import DDPGLoss, SoftUpdate

from mjland import policies
from mjland.train import common
from mjland.train.common import Field

SCHEMA: dict[str, dict[str, Field]] = {
    "network": {
        "actor_hidden": Field("hidden", "actor hidden layer sizes (or a preset V1-V4)"),
        "critic_hidden": Field("hidden", "critic hidden layer sizes (or a preset V1-V4)"),
        "activation": Field("str", "hidden activation", ("relu", "tanh", "elu")),
        "input_scales": Field("dict", "factor per observation key, e.g. {position: 0.1}"),
    },
    "exploration": {
        "noise": Field("str", "exploration noise", ("ou", "gaussian")),
        "sigma": Field("float", "noise scale at the start (actions span [-1, 1])"),
        "sigma_end": Field("float", "noise scale after annealing"),
        "theta": Field("float", "OU mean reversion rate"),
        "annealing_frames": Field("int", "frames over which the noise anneals"),
    },
    "loss": {
        "gamma": Field("float", "discount"),
        "tau": Field("float", "soft target update rate"),
        "loss_function": Field("str", "critic loss", ("l2", "smooth_l1")),
    },
    "demonstrations": {
        "episodes": Field("int", "baseline episodes kept in the buffer for good (0: none)"),
        "bc_weight": Field("float", "behaviour cloning on them (0: off)"),
        "q_filter": Field("bool", "clone only where the critic rates the demonstration higher"),
    },
    "optim": {
        "actor_lr": Field("float", "actor Adam learning rate"),
        "critic_lr": Field("float", "critic Adam learning rate"),
    },
}


def network_specs(run: common.Run, action_size: int) -> tuple[dict, dict]:
    """Returns the (actor, critic) network specs for mjland.policies.build_network."""
    cfg = run.cfg["network"]
    inputs = common.network_inputs(run.task, cfg["input_scales"])
    actor = {
        "inputs": inputs,
        "hidden": common.hidden_sizes(cfg["actor_hidden"]),
        "activation": cfg["activation"],
        "head": "linear",
        "outputs": action_size,
    }
    critic = {
        "inputs": [*inputs, ["action", [action_size], 1.0]],
        "hidden": common.hidden_sizes(cfg["critic_hidden"]),
        "activation": cfg["activation"],
        "head": "linear",
        "outputs": 1,
    }
    return actor, critic


def make_exploration(run: common.Run, action_spec: Any) -> torch.nn.Module:
    """Returns the OU or Gaussian noise module (annealed over exploration.annealing_frames)."""
    cfg = run.cfg["exploration"]
    steps = max(1, cfg["annealing_frames"])
    if cfg["noise"] == "ou":
        return OrnsteinUhlenbeckProcessModule(
            spec=action_spec,
            eps_init=1.0,
            eps_end=cfg["sigma_end"] / cfg["sigma"] if cfg["sigma"] else 0.0,
            annealing_num_steps=steps,
            theta=cfg["theta"],
            sigma=cfg["sigma"],
            safe=True,
        )
    return AdditiveGaussianModule(
        spec=action_spec,
        sigma_init=cfg["sigma"],
        sigma_end=cfg["sigma_end"],
        annealing_num_steps=steps,
        safe=True,
    )


def behaviour_cloning(
    actor: TensorDictSequential,
    critic: ValueOperator,
    sample: TensorDictBase,
    keys: list[str],
    q_filter: bool = True,
) -> torch.Tensor:
    """Returns the behaviour-cloning loss of a sample (0 without demonstrations).

    Mean over the sample's demonstrated transitions of |pi(s) - a_E|^2, with the Q filter
    only where Q(s, a_E) > Q(s, pi(s)); gradients reach the actor only.
    """
    demo = sample["demo"].reshape(-1)
    if not demo.any():
        return sample["action"].new_zeros(())
    states = sample.select(*keys)[demo]
    expert = sample["action"][demo]
    action = actor(states.clone())["action"]
    with torch.no_grad():
        q_expert = critic(states.clone().set("action", expert))["state_action_value"]
        q_actor = critic(states.clone().set("action", action.detach()))["state_action_value"]
        better = (q_expert > q_actor).reshape(-1).to(action.dtype)
        if not q_filter:
            better = torch.ones_like(better)
    error = (action - expert).pow(2).sum(dim=-1)
    return (better * error).sum() / demo.sum()


def main(run: common.Run) -> dict[str, Any]:
    """Trains a DDPG run; returns its summary (frames, rates, last evaluation)."""
    cfg = run.cfg
    common.quiet_torchrl()
    common.seed_everything(cfg["seed"])
    device = run.device

    probe = common.make_env(cfg["env"], cfg["seed"])
    action_spec = probe.action_spec_unbatched
    probe.close(raise_if_closed=False)
    low, high = action_spec.space.low, action_spec.space.high
    actor_spec, critic_spec = network_specs(run, action_spec.shape[-1])
    keys = [entry[0] for entry in actor_spec["inputs"]]
    actor_network = policies.build_network(actor_spec).to(device)
    critic_network = policies.build_network(critic_spec).to(device)
    actor = TensorDictSequential(
        TensorDictModule(actor_network, in_keys=keys, out_keys=["param"]),
        TanhModule(in_keys=["param"], out_keys=["action"], low=low, high=high),
    ).to(device)
    critic = ValueOperator(critic_network, in_keys=[*keys, "action"]).to(device)
    exploration = make_exploration(run, action_spec).to(device)
    policy = TensorDictSequential(actor, exploration)
    loss = DDPGLoss(
        actor_network=actor,
        value_network=critic,
        loss_function=cfg["loss"]["loss_function"],
        delay_actor=True,
        delay_value=True,
    ).to(device)
    loss.make_value_estimator(gamma=cfg["loss"]["gamma"])
    target = SoftUpdate(loss, tau=cfg["loss"]["tau"])
    actor_params = list(loss.actor_network_params.flatten_keys().values())
    critic_params = list(loss.value_network_params.flatten_keys().values())
    optimizers = {
        "actor": common.make_optimizer(
            actor_params, cfg["optim"]["actor_lr"], cfg["optim"]["weight_decay"]
        ),
        "critic": common.make_optimizer(
            critic_params, cfg["optim"]["critic_lr"], cfg["optim"]["weight_decay"]
        ),
    }
    buffer = common.make_replay_buffer(run)
    modules = {"loss": loss, "exploration": exploration}
    frames = run.frames
    extra = common.restore_training(run, modules, optimizers, buffer) if run.resumed else {}
    logger = common.RunLogger(run, cfg["collector"]["total_frames"])
    action = {"kind": "continuous", "low": low.tolist(), "high": high.tolist()}
    policy_section = common.policy_metadata(run, actor_spec, action)

    bc_weight, q_filter = cfg["demonstrations"]["bc_weight"], cfg["demonstrations"]["q_filter"]

    def update(sample: TensorDictBase) -> dict[str, float]:
        sample = sample.to(device)
        out = loss(sample)
        total = out["loss_value"] + out["loss_actor"]
        parts = {}
        if bc_weight > 0 and buffer.writer.protected:
            cloning = behaviour_cloning(actor, critic, sample, keys, q_filter)
            total = total + bc_weight * cloning
            parts["train/loss_bc"] = float(cloning.detach())
        # The actor's loss sees the critic through detached weights: one backward serves both.
        for optimizer in optimizers.values():
            optimizer.zero_grad()
        total.backward()
        common.clip_gradients(critic_params, cfg["optim"]["grad_clip"])
        common.clip_gradients(actor_params, cfg["optim"]["grad_clip"])
        for optimizer in optimizers.values():
            optimizer.step()
        target.step()
        common.update_priorities(buffer, sample, sample["td_error"].sqrt(), 0.0)
        logger.updates += 1
        value, actor_loss = float(out["loss_value"].detach()), float(out["loss_actor"].detach())
        return {"train/loss": value, "train/loss_actor": actor_loss, **parts}

    if cfg["demonstrations"]["episodes"] and buffer.writer.protected == 0:
        dtype = action_spec.dtype

        def as_actions(actions: list[Any]) -> torch.Tensor:
            return torch.as_tensor(np.stack([np.ravel(a) for a in actions]), dtype=dtype)

        demos = common.record_baseline(run, cfg["demonstrations"]["episodes"], keys, as_actions)
        demos = torch.cat(demos)
        buffer.extend(demos.select(*common.transition_keys(run.task), "demo"))
        buffer.writer.protected = len(demos)

    def greedy_policy() -> policies.NetworkPolicy:
        return policies.NetworkPolicy(
            copy.deepcopy(actor_network).cpu().eval(),
            keys,
            action,
            "network",
            common.training_timestep(run),
        )

    def checkpoint(at: int) -> None:
        common.save_training(
            run, at, modules, optimizers, (actor_network, policy_section), buffer, extra
        )

    total_frames = cfg["collector"]["total_frames"]
    collector, sync = common.make_collector(
        run, policy, seed=cfg["seed"] + frames, total_frames=max(0, total_frames - frames)
    )
    warmup = max(cfg["collector"]["init_random_frames"], cfg["replay_buffer"]["batch_size"])
    keep = common.transition_keys(run.task)
    report: dict[str, Any] | None = None
    evaluated_at = -1
    parts: dict[str, float] = {}
    logger.start()
    try:
        for batch in common.batches(collector, cfg["collector"]["timeout_s"]):
            previous, frames = frames, frames + batch.numel()
            logger.log(logger.episodes(batch), frames)
            data = batch.select(*keep).reshape(-1)
            data["demo"] = torch.zeros(data.shape[0], 1, dtype=torch.bool)
            buffer.extend(data)
            exploration.step(batch.numel())
            if frames >= warmup and len(buffer) >= cfg["replay_buffer"]["batch_size"]:
                for _ in range(cfg["optim"]["updates_per_batch"]):
                    parts = update(buffer.sample())
                sync()
            logger.log(parts, frames)
            if common.due(frames, previous, cfg["eval"]["interval"]):
                report = common.evaluate_and_log(
                    run, logger, greedy_policy(), frames, actor_network, policy_section
                )
                evaluated_at = frames
            if common.due(frames, previous, cfg["logger"]["checkpoint_interval"]):
                checkpoint(frames)
            logger.progress(frames, frames - previous, {"loss": parts.get("train/loss", np.nan)})
    except KeyboardInterrupt:
        checkpoint(frames)  # Ctrl-C keeps what was trained: --resume continues from here
        raise
    finally:
        common.shutdown(collector)
    rates = logger.rates(frames)  # collection + updates, before the final evaluation
    if evaluated_at != frames:
        report = common.evaluate_and_log(
            run, logger, greedy_policy(), frames, actor_network, policy_section
        )
    logger.log(rates, frames)
    checkpoint(frames)
    logger.close()
    return {"frames": frames, **rates, "eval": report, "updates": logger.updates}

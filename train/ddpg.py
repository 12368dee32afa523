"""DDPG on mjland's continuous tasks (the shipboard landing paper's algorithm).

    mjland train ship_landing_vertical_ddpg [section.key=value ...] [--resume RUN_DIR]

A deterministic actor (MLP, tanh-squashed into the action bounds) and a Q critic on
(observation, action), each with a target copy updated softly (target += tau (online -
target) after every update); exploration adds Ornstein-Uhlenbeck (`exploration.noise=ou`,
reset at each episode start through InitTracker) or Gaussian noise, annealed from `sigma` to
`sigma_end`. TD targets bootstrap unless `terminated`. TorchRL's DDPGLoss and SoftUpdate.

TD3 (`loss.td3`, Fujimoto, van Hoof and Meger 2018) swaps in TorchRL's TD3Loss: twin critics
whose smaller target value is bootstrapped, target-policy smoothing (clipped Gaussian noise
on the target actor's action) and an actor and target update every `policy_delay` critic
updates, the actor's on the first critic alone (FirstCriticTD3Loss).

Demonstrations (`demonstrations.episodes`, DDPGfD: Vecerik et al. 2017): episodes of the task's
baseline controller recorded into the replay buffer before training and never overwritten;
with `bc_weight` the actor's loss adds that weight times the behaviour-cloning error on the
demonstrated transitions; with `q_filter` only where the critic rates the demonstrated action
above the actor's (the Q filter of Nair et al. 2018), so the actor leaves the demonstrations
where it does better. `expert: teacher` has the task's privileged teacher fly them instead of
its baseline (ship_landing/vision: the full task's PID on the true state), and
`dagger_rounds` trains the actor by DAgger from that teacher before any collection
(mjland.train.dagger), the loop then evaluating it before the first frame.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Literal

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
from torchrl.objectives import DDPGLoss, TD3Loss

from mjland import policies
from mjland.train import checkpoints, dagger, envs, loop, replay
from mjland.train.config import (
    Collector,
    ConvTorso,
    Recipe,
    ReplayBuffer,
    Run,
    doc,
    hidden_sizes,
    section,
)


@dataclasses.dataclass
class Network(ConvTorso):
    """The actor and critic MLPs (each with its own CNN torsos for images)."""

    actor_hidden: list[int] | str = doc(
        [256, 256], "actor hidden layer sizes (or a preset V1-V4)", low=1
    )
    critic_hidden: list[int] | str = doc(
        [256, 256], "critic hidden layer sizes (or a preset V1-V4)", low=1
    )
    activation: Literal["relu", "tanh", "elu"] = doc("relu", "hidden activation")
    input_scales: dict | Literal["auto"] = doc(
        {}, "factor per observation key, e.g. {relative_height: 0.07}, or auto (mean / std)"
    )


@dataclasses.dataclass
class Exploration:
    """Noise added to the actor's actions, annealed over `annealing_frames`."""

    noise: Literal["ou", "gaussian"] = doc("gaussian", "exploration noise")
    sigma: float = doc(0.1, "noise scale at the start (actions span [-1, 1])", low=0)
    sigma_end: float = doc(0.02, "noise scale after annealing", low=0)
    theta: float = doc(0.15, "OU mean reversion rate", low=0)
    annealing_frames: int = doc(200000, "frames over which the noise anneals", low=0)


@dataclasses.dataclass
class Loss:
    """TorchRL's DDPGLoss (or TD3Loss) and its soft target updates."""

    gamma: float = doc(0.99, "discount", low=0, high=1)
    tau: float = doc(0.005, "soft target update rate", above=0, high=1)
    loss_function: Literal["l2", "smooth_l1"] = doc("l2", "critic loss")
    td3: bool = doc(False, "TD3: twin critics, target-policy smoothing, delayed actor updates")
    policy_noise: float = doc(0.2, "td3: target-policy smoothing noise", low=0)
    noise_clip: float = doc(0.5, "td3: clip of that noise", low=0)
    policy_delay: int = doc(2, "td3: critic updates per actor and target update", low=1)


@dataclasses.dataclass
class Demonstrations:
    """DDPGfD: the baseline's episodes in the buffer, behaviour cloning on them; DAgger from
    the task's privileged teacher before any collection."""

    episodes: int = doc(0, "baseline episodes kept in the buffer for good (0: none)", low=0)
    bc_weight: float = doc(0.0, "behaviour cloning on them (0: off)", low=0)
    q_filter: bool = doc(False, "clone only where the critic rates the demonstration higher")
    expert: Literal["baseline", "teacher"] = doc(
        "baseline", "who flies the demonstrations: the baseline or the privileged teacher"
    )
    dagger_rounds: int = doc(0, "DAgger rounds from the task's teacher before training", low=0)
    dagger_episodes: int = doc(20, "episodes flown per DAgger round", low=1)
    dagger_updates: int = doc(1000, "actor updates on the labels after each round", low=0)
    dagger_lr: float = doc(3e-4, "Adam learning rate of those updates", above=0)


@dataclasses.dataclass
class Optim:
    """Adam for the actor and the critic, and the updates per collected batch."""

    actor_lr: float = doc(1e-4, "actor Adam learning rate", above=0)
    critic_lr: float = doc(1e-3, "critic Adam learning rate", above=0)
    weight_decay: float = doc(0.0, "Adam weight decay", low=0)
    grad_clip: float = doc(1.0, "global gradient-norm clip per network (0: none)", low=0)
    updates_per_batch: int = doc(64, "gradient steps per collected batch", low=1)


@dataclasses.dataclass
class DDPGRecipe(Recipe):
    """A DDPG recipe: the common sections with DDPG's defaults, and DDPG's own."""

    algorithm: str = doc("ddpg", "which loop trains")
    collector: Collector = section(
        lambda: Collector(frames_per_batch=1024, total_frames=300000, init_random_frames=10240),
        "collection",
    )
    replay_buffer: ReplayBuffer = section(
        lambda: ReplayBuffer(size=500000, batch_size=256), "replay"
    )
    network: Network = section(Network, "networks")
    exploration: Exploration = section(Exploration, "exploration noise")
    loss: Loss = section(Loss, "loss")
    demonstrations: Demonstrations = section(Demonstrations, "DDPGfD")
    optim: Optim = section(Optim, "optimizers")


def network_specs(run: Run, action_size: int) -> tuple[dict, dict]:
    """Returns the (actor, critic) network specs for mjland.policies.build_network."""
    cfg = run.cfg.network
    inputs = envs.run_inputs(run, cfg.input_scales)
    actor = {
        "inputs": inputs,
        "hidden": hidden_sizes(cfg.actor_hidden),
        "activation": cfg.activation,
        "head": "linear",
        "outputs": action_size,
    }
    critic = {
        "inputs": [*inputs, ["action", [action_size], 1.0]],
        "hidden": hidden_sizes(cfg.critic_hidden),
        "activation": cfg.activation,
        "head": "linear",
        "outputs": 1,
    }
    if any(policies.is_image_shape(shape) for _, shape, *_ in inputs):
        actor["cnn"] = critic["cnn"] = cfg.cnn()
    return actor, critic


def make_exploration(cfg: Exploration, action_spec: Any) -> torch.nn.Module:
    """Returns the OU or Gaussian noise module (annealed over annealing_frames)."""
    steps = max(1, cfg.annealing_frames)
    if cfg.noise == "ou":
        return OrnsteinUhlenbeckProcessModule(
            spec=action_spec,
            eps_init=1.0,
            eps_end=cfg.sigma_end / cfg.sigma if cfg.sigma else 0.0,
            annealing_num_steps=steps,
            theta=cfg.theta,
            sigma=cfg.sigma,
            safe=True,
        )
    return AdditiveGaussianModule(
        spec=action_spec,
        sigma_init=cfg.sigma,
        sigma_end=cfg.sigma_end,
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


class Learner:
    """DDPG's networks, loss and update for the off-policy loop (mjland.train.loop)."""

    def __init__(self, run: Run) -> None:
        cfg, device = run.cfg, run.device
        self.run = run
        action_spec = self.action_spec = envs.action_spec(cfg.env, cfg.seed)
        low, high = action_spec.space.low, action_spec.space.high
        self.network_spec, critic_spec = network_specs(run, action_spec.shape[-1])
        self.keys = [entry[0] for entry in self.network_spec["inputs"]]
        self.network = policies.build_network(self.network_spec).to(device)
        critic_network = policies.build_network(critic_spec).to(device)
        self.actor = TensorDictSequential(
            TensorDictModule(self.network, in_keys=self.keys, out_keys=["param"]),
            TanhModule(in_keys=["param"], out_keys=["action"], low=low, high=high),
        ).to(device)
        self.critic = ValueOperator(critic_network, in_keys=[*self.keys, "action"]).to(device)
        self.exploration = make_exploration(cfg.exploration, action_spec).to(device)
        self.policy = TensorDictSequential(self.actor, self.exploration)
        self.loss = make_loss(cfg.loss, self.actor, self.critic, action_spec).to(device)
        self.loss.make_value_estimator(gamma=cfg.loss.gamma)
        self.target = loop.FusedSoftUpdate(self.loss, tau=cfg.loss.tau)
        self.loss_fn = loop.compiled(run, self.loss)
        self.value_loss = loop.compiled(run, self.loss.value_loss) if cfg.loss.td3 else None
        self.actor_loss = loop.compiled(run, self.loss.actor_loss) if cfg.loss.td3 else None
        critic_params = self.loss.qvalue_network_params if cfg.loss.td3 else None
        if critic_params is None:
            critic_params = self.loss.value_network_params
        self.actor_params = list(self.loss.actor_network_params.flatten_keys().values())
        self.critic_params = list(critic_params.flatten_keys().values())
        self.counter = UpdateCounter()
        optim = cfg.optim
        self.optimizers = {
            "actor": loop.adam(self.actor_params, optim.actor_lr, optim.weight_decay),
            "critic": loop.adam(self.critic_params, optim.critic_lr, optim.weight_decay),
        }
        self.modules = {"loss": self.loss, "exploration": self.exploration}
        if cfg.loss.td3:
            self.modules["updates"] = self.counter
        self.action = {"kind": "continuous", "low": low.tolist(), "high": high.tolist()}
        self.stored = envs.transition_keys(run.task)
        self.sampler = None  # the recipe's replay sampler
        self.evaluates_pretraining = cfg.demonstrations.dagger_rounds > 0

    def demonstrations(self) -> TensorDictBase | None:
        """Returns the baseline's episodes (DDPGfD), or None without demonstrations."""
        episodes = self.run.cfg.demonstrations.episodes
        if not episodes:
            return None
        dtype = self.action_spec.dtype

        def as_actions(actions: list[Any]) -> torch.Tensor:
            return torch.as_tensor(np.stack([np.ravel(a) for a in actions]), dtype=dtype)

        controller = self.run.cfg.demonstrations.expert
        recorded = envs.record_baseline(self.run, episodes, self.keys, as_actions, controller)
        return torch.cat(recorded).select(*self.stored, "demo")

    def pretrain(self, buffer: Any) -> dict[str, float]:
        """DAgger's rounds (demonstrations.dagger_rounds) on the actor; nothing else: DDPGfD
        learns from its demonstrations beside the collected frames."""
        if not self.run.cfg.demonstrations.dagger_rounds:
            return {}
        image_dtype = getattr(torch, self.run.cfg.replay_buffer.image_dtype)
        optimizer = loop.adam(self.actor_params, self.run.cfg.demonstrations.dagger_lr)
        parts = dagger.dagger(
            self.run, self.actor, self.network, self.keys, self.action, optimizer, image_dtype
        )
        # The target actor starts from what DAgger made, as --init-from's networks do: left at
        # the random initial weights, DDPG's first value targets would bootstrap from them.
        checkpoints.copy_to_targets(self.loss)
        return parts

    def transitions(self, batch: TensorDictBase) -> TensorDictBase:
        """Returns a batch's transitions, flat, marked as collected (demo = False)."""
        data = batch.select(*self.stored).reshape(-1)
        data["demo"] = torch.zeros(data.shape[0], 1, dtype=torch.bool)
        return data

    def explored(self, frames: int) -> dict[str, float]:
        """Anneals the exploration noise."""
        self.exploration.step(frames)
        return {}

    def update(self, sample: TensorDictBase, buffer: Any) -> dict[str, float]:
        """One step of both networks: critic TD loss + actor loss (+ behaviour cloning)."""
        cfg = self.run.cfg
        sample = sample.to(self.run.device)
        if cfg.loss.td3:
            return self._td3_update(sample, buffer)
        out = self.loss_fn(sample)
        total = out["loss_value"] + out["loss_actor"]
        parts = {}
        demonstrations = cfg.demonstrations
        if demonstrations.bc_weight > 0 and buffer.writer.protected:
            cloning = behaviour_cloning(
                self.actor, self.critic, sample, self.keys, demonstrations.q_filter
            )
            total = total + demonstrations.bc_weight * cloning
            parts["train/loss_bc"] = float(cloning.detach())
        # The actor's loss sees the critic through detached weights: one backward serves both.
        for optimizer in self.optimizers.values():
            optimizer.zero_grad()
        total.backward()
        if cfg.optim.grad_clip > 0:
            torch.nn.utils.clip_grad_norm_(self.critic_params, cfg.optim.grad_clip)
            torch.nn.utils.clip_grad_norm_(self.actor_params, cfg.optim.grad_clip)
        for optimizer in self.optimizers.values():
            optimizer.step()
        self.target.step()
        replay.update_priorities(buffer, sample, sample["td_error"].sqrt(), 0.0)
        value, actor_loss = float(out["loss_value"].detach()), float(out["loss_actor"].detach())
        return {"train/loss": value, "train/loss_actor": actor_loss, **parts}

    def _td3_update(self, sample: TensorDictBase, buffer: Any) -> dict[str, float]:
        """One critic step; every `policy_delay` of them, an actor and target step too."""
        cfg = self.run.cfg
        value_loss, metadata = self.value_loss(sample)
        self._step("critic", value_loss, self.critic_params)
        self.counter.updates += 1
        parts = {"train/loss": float(value_loss.detach())}
        if int(self.counter.updates) % cfg.loss.policy_delay == 0:
            actor_loss, _ = self.actor_loss(sample)
            self._step("actor", actor_loss, self.actor_params)
            self.target.step()
            parts["train/loss_actor"] = float(actor_loss.detach())
        td_error = metadata["td_error"].max(dim=0).values  # the twins' larger squared error
        replay.update_priorities(buffer, sample, td_error.sqrt(), 0.0)
        return parts

    def _step(self, name: str, loss: torch.Tensor, params: list[torch.Tensor]) -> None:
        optimizer = self.optimizers[name]
        optimizer.zero_grad()
        loss.backward()
        if self.run.cfg.optim.grad_clip > 0:
            torch.nn.utils.clip_grad_norm_(params, self.run.cfg.optim.grad_clip)
        optimizer.step()


class UpdateCounter(torch.nn.Module):
    """The critic updates so far (TD3's delay), a buffer so that checkpoints carry it."""

    def __init__(self) -> None:
        super().__init__()
        self.register_buffer("updates", torch.zeros((), dtype=torch.int64))


class FirstCriticTD3Loss(TD3Loss):
    """TorchRL's TD3Loss whose actor loss runs the first critic alone.

    TD3 (Fujimoto, van Hoof and Meger 2018, Algorithm 1) updates the actor on the first
    critic's value; TD3Loss.actor_loss evaluates both critics (one vmapped call) and keeps
    the first, so the second critic's forward and backward are wasted (about a fifth of
    the actor step with 256-256 networks). The loss is the same value; its gradients differ
    from the vmapped call's only in float32 rounding. The critics' loss, the targets and the
    rest are TD3Loss's.
    """

    def actor_loss(self, tensordict: TensorDictBase) -> tuple[torch.Tensor, dict]:
        weights = self._maybe_get_priority_weight(tensordict)
        actor_in = tensordict.select(*self.actor_network.in_keys, strict=False)
        with self.actor_network_params.to_module(self.actor_network, preserve_module_state=False):
            acted = self.actor_network(actor_in)
        critic_in = acted.select(*self.qvalue_network.in_keys, strict=False)
        critic_params = self._cached_detach_qvalue_network_params[0]
        with critic_params.to_module(self.qvalue_network, preserve_module_state=False):
            value = self.qvalue_network(critic_in).get(self.tensor_keys.state_action_value)
        loss = self._reduce_loss(-value.squeeze(-1), tensordict=tensordict, weights=weights)
        self._clear_weakrefs(
            tensordict,
            "actor_network_params",
            "qvalue_network_params",
            "target_actor_network_params",
            "target_qvalue_network_params",
        )
        return loss, {"state_action_value_actor": value.detach().squeeze(-1)[None]}


def make_loss(cfg: Loss, actor: Any, critic: Any, action_spec: Any) -> torch.nn.Module:
    """Returns TorchRL's DDPGLoss, or its TD3Loss (twin critics) with `loss.td3`."""
    if cfg.td3:
        return FirstCriticTD3Loss(
            actor_network=actor,
            qvalue_network=critic,
            action_spec=action_spec,
            num_qvalue_nets=2,
            policy_noise=cfg.policy_noise,
            noise_clip=cfg.noise_clip,
            loss_function=cfg.loss_function,
            delay_actor=True,
            delay_qvalue=True,
        )
    return DDPGLoss(
        actor_network=actor,
        value_network=critic,
        loss_function=cfg.loss_function,
        delay_actor=True,
        delay_value=True,
    )


def main(run: Run) -> dict[str, Any]:
    """Trains a DDPG run; returns its summary (frames, rates, last evaluation)."""
    return loop.train(run, Learner)

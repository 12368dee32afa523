"""SAC on mjland's continuous tasks, a comparison beside DDPG and TD3.

    mjland train ship_landing_vertical_sac [section.key=value ...] [--resume RUN_DIR]

Soft actor-critic (Haarnoja et al. 2018, with the learned temperature of their second paper):
a stochastic actor, a tanh-squashed Gaussian whose location and scale come from one MLP
(policies' gaussian head), and twin Q critics with soft target copies; the actor maximises
min Q - alpha log pi, and alpha is tuned towards a target entropy (`loss.target_entropy`,
"auto": minus the action size). Exploration is the policy's own sampling; the shipped policy
acts with the location (tanh of the Gaussian's mean). TorchRL's SACLoss and SoftUpdate.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Literal

import torch
from tensordict import TensorDictBase
from tensordict.nn import NormalParamExtractor, TensorDictModule, TensorDictSequential
from torchrl.modules import ProbabilisticActor, TanhNormal, ValueOperator
from torchrl.objectives import SACLoss

from mjland import policies
from mjland.train import ddpg, envs, loop, replay
from mjland.train.config import Collector, Recipe, ReplayBuffer, Run, doc, section


@dataclasses.dataclass
class Loss:
    """TorchRL's SACLoss (twin critics, learned temperature) and its soft target updates."""

    gamma: float = doc(0.99, "discount", low=0, high=1)
    tau: float = doc(0.005, "soft target update rate", above=0, high=1)
    loss_function: Literal["l2", "smooth_l1"] = doc("l2", "critic loss")
    alpha_init: float = doc(1.0, "initial temperature alpha", above=0)
    fixed_alpha: bool = doc(False, "keep alpha at alpha_init (else tune it)")
    target_entropy: float | str = doc("auto", "entropy alpha is tuned towards (auto: -|A|)")


@dataclasses.dataclass
class Optim:
    """Adam for the actor, the critics and the temperature; updates per collected batch."""

    actor_lr: float = doc(3e-4, "actor Adam learning rate", above=0)
    critic_lr: float = doc(3e-4, "critic Adam learning rate", above=0)
    alpha_lr: float = doc(3e-4, "temperature Adam learning rate", above=0)
    weight_decay: float = doc(0.0, "Adam weight decay", low=0)
    grad_clip: float = doc(1.0, "global gradient-norm clip per network (0: none)", low=0)
    updates_per_batch: int = doc(64, "gradient steps per collected batch", low=1)


@dataclasses.dataclass
class SACRecipe(Recipe):
    """A SAC recipe: the common sections with SAC's defaults, and SAC's own."""

    algorithm: str = doc("sac", "which loop trains")
    collector: Collector = section(
        lambda: Collector(frames_per_batch=1024, total_frames=300000, init_random_frames=10240),
        "collection",
    )
    replay_buffer: ReplayBuffer = section(
        lambda: ReplayBuffer(size=500000, batch_size=256), "replay"
    )
    network: ddpg.Network = section(ddpg.Network, "networks")
    loss: Loss = section(Loss, "loss")
    optim: Optim = section(Optim, "optimizers")


class _LocScale(torch.nn.Module):
    """The gaussian-head network's whole output (locations, raw scales) as a module."""

    def __init__(self, network: policies.Network) -> None:
        super().__init__()
        self.network = network

    def forward(self, *tensors: torch.Tensor) -> torch.Tensor:
        return self.network.loc_scale(*tensors)


def make_actor(network: policies.Network, keys: list[str], action_spec: Any) -> Any:
    """Returns the stochastic actor: TanhNormal over the action bounds, log-probabilities kept."""
    low, high = action_spec.space.low, action_spec.space.high
    module = TensorDictSequential(
        TensorDictModule(_LocScale(network), in_keys=keys, out_keys=["param"]),
        TensorDictModule(NormalParamExtractor(), in_keys=["param"], out_keys=["loc", "scale"]),
    )
    return ProbabilisticActor(
        module,
        in_keys=["loc", "scale"],
        spec=action_spec,
        distribution_class=TanhNormal,
        distribution_kwargs={"low": low, "high": high},
        return_log_prob=True,
    )


class Learner:
    """SAC's networks, loss and update for the off-policy loop (mjland.train.loop)."""

    def __init__(self, run: Run) -> None:
        cfg, device = run.cfg, run.device
        self.run = run
        action_spec = envs.action_spec(cfg.env, cfg.seed)
        low, high = action_spec.space.low, action_spec.space.high
        actor_spec, critic_spec = ddpg.network_specs(run, action_spec.shape[-1])
        self.network_spec = {**actor_spec, "head": "gaussian"}
        self.keys = [entry[0] for entry in self.network_spec["inputs"]]
        self.network = policies.build_network(self.network_spec).to(device)
        self.policy = make_actor(self.network, self.keys, action_spec).to(device)
        critic = policies.build_network(critic_spec).to(device)
        qvalue = ValueOperator(critic, in_keys=[*self.keys, "action"]).to(device)
        loss = cfg.loss
        self.loss = SACLoss(
            self.policy,
            qvalue,
            num_qvalue_nets=2,
            loss_function=loss.loss_function,
            alpha_init=loss.alpha_init,
            fixed_alpha=loss.fixed_alpha,
            target_entropy=loss.target_entropy,
            action_spec=action_spec,
            delay_qvalue=True,
        ).to(device)
        self.loss.make_value_estimator(gamma=loss.gamma)
        self.target = loop.FusedSoftUpdate(self.loss, tau=loss.tau)
        self.loss_fn = loop.compiled(run, self.loss)
        self.actor_params = list(self.loss.actor_network_params.flatten_keys().values())
        self.critic_params = list(self.loss.qvalue_network_params.flatten_keys().values())
        optim = cfg.optim
        self.optimizers = {
            "actor": loop.adam(self.actor_params, optim.actor_lr, optim.weight_decay),
            "critic": loop.adam(self.critic_params, optim.critic_lr, optim.weight_decay),
            "alpha": loop.adam([self.loss.log_alpha], optim.alpha_lr),
        }
        self.modules = {"loss": self.loss}
        self.action = {"kind": "continuous", "low": low.tolist(), "high": high.tolist()}
        self.stored = envs.transition_keys(run.task)
        self.sampler = None  # the recipe's replay sampler

    def demonstrations(self) -> TensorDictBase | None:
        """None: SAC learns from its own experience only."""
        return None

    def pretrain(self, buffer: Any) -> dict[str, float]:
        """Nothing to pre-train."""
        return {}

    def transitions(self, batch: TensorDictBase) -> TensorDictBase:
        """Returns a batch's transitions, flat."""
        return batch.select(*self.stored).reshape(-1)

    def explored(self, frames: int) -> dict[str, float]:
        """The temperature, which sets how much the policy explores."""
        return {"train/alpha": float(self.loss.log_alpha.detach().exp())}

    def update(self, sample: TensorDictBase, buffer: Any) -> dict[str, float]:
        """One step of the critics, the actor and the temperature on a sample.

        The critics' loss sees the actor's action through detached weights and the actor's
        sees the critics' through detached weights (SACLoss), so one backward serves all three.
        """
        sample = sample.to(self.run.device)
        out = self.loss_fn(sample)
        total = out["loss_qvalue"] + out["loss_actor"] + out["loss_alpha"]
        for optimizer in self.optimizers.values():
            optimizer.zero_grad()
        total.backward()
        clip = self.run.cfg.optim.grad_clip
        if clip > 0:
            torch.nn.utils.clip_grad_norm_(self.critic_params, clip)
            torch.nn.utils.clip_grad_norm_(self.actor_params, clip)
        for optimizer in self.optimizers.values():
            optimizer.step()
        self.target.step()
        replay.update_priorities(buffer, sample, sample["td_error"], 0.0)
        return {
            "train/loss": float(out["loss_qvalue"].detach()),
            "train/loss_actor": float(out["loss_actor"].detach()),
            "train/entropy": float(out["entropy"].detach()),
        }


def main(run: Run) -> dict[str, Any]:
    """Trains a SAC run; returns its summary (frames, rates, last evaluation)."""
    return loop.train(run, Learner)

"""PPO on mjland's continuous tasks, on many batched worlds: a comparison beside DDPG and TD3.

    mjland train ship_landing_vertical_ppo [section.key=value ...] [--resume RUN_DIR]

Proximal policy optimisation with the clipped objective (Schulman et al. 2017) and
generalised advantage estimation (Schulman et al. 2016), TorchRL's ClipPPOLoss and GAE, run
by the same loop as the off-policy algorithms with an on-policy buffer: each collected batch
(env.num_envs worlds in one mujoco.batch, frames_per_batch / num_envs steps each) gets its
advantages from the value network as it is, replaces the whole buffer (replay_buffer.size =
collector.frames_per_batch) and is swept `optim.epochs` times in minibatches of
replay_buffer.batch_size drawn without replacement (TorchRL's SamplerWithoutReplacement);
then the next batch is collected with the updated policy. The actor is a tanh-squashed
Gaussian (policies' gaussian head); the shipped policy acts with its location.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import torch
from tensordict import TensorDictBase
from torchrl.data import SamplerWithoutReplacement
from torchrl.modules import ValueOperator
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.value import GAE

from mjland import policies
from mjland.train import ddpg, envs, loop, sac
from mjland.train.config import Collector, Env, Recipe, RecipeError, ReplayBuffer, Run, doc, section


@dataclasses.dataclass
class Loss:
    """TorchRL's ClipPPOLoss on GAE advantages."""

    gamma: float = doc(0.99, "discount", low=0, high=1)
    lmbda: float = doc(0.95, "GAE lambda", low=0, high=1)
    clip_epsilon: float = doc(0.2, "ratio clip", above=0)
    entropy_coeff: float = doc(1e-3, "entropy bonus weight", low=0)
    critic_coeff: float = doc(0.5, "value loss weight", low=0)
    normalize_advantage: bool = doc(True, "advantages to zero mean, unit std per minibatch")


@dataclasses.dataclass
class Optim:
    """One Adam for the actor and the critic; epochs over each batch."""

    lr: float = doc(3e-4, "Adam learning rate", above=0)
    weight_decay: float = doc(0.0, "Adam weight decay", low=0)
    grad_clip: float = doc(0.5, "global gradient-norm clip (0: none)", low=0)
    epochs: int = doc(10, "sweeps over each collected batch", low=1)
    updates_per_batch: int = doc(
        0, "gradient steps per batch; 0: epochs x frames_per_batch / batch_size", low=0
    )


@dataclasses.dataclass
class PPORecipe(Recipe):
    """A PPO recipe: the common sections with PPO's defaults, and PPO's own."""

    algorithm: str = doc("ppo", "which loop trains")
    env: Env = section(lambda: Env(num_envs=64), "environment")
    collector: Collector = section(
        lambda: Collector(frames_per_batch=4096, total_frames=2000000, init_random_frames=0),
        "collection",
    )
    replay_buffer: ReplayBuffer = section(
        lambda: ReplayBuffer(size=4096, batch_size=512, checkpoint=False), "on-policy batch"
    )
    network: ddpg.Network = section(ddpg.Network, "networks")
    loss: Loss = section(Loss, "loss")
    optim: Optim = section(Optim, "optimizer")


def updates_per_batch(cfg: Any) -> int:
    """Returns the gradient steps per collected batch: as set, or epochs x minibatches."""
    if cfg.optim.updates_per_batch:
        return cfg.optim.updates_per_batch
    return cfg.optim.epochs * max(1, cfg.collector.frames_per_batch // cfg.replay_buffer.batch_size)


class Learner:
    """PPO's networks, loss and update for the training loop (mjland.train.loop)."""

    def __init__(self, run: Run) -> None:
        cfg, device = run.cfg, run.device
        if cfg.replay_buffer.size != cfg.collector.frames_per_batch:
            raise RecipeError(
                f"ppo: replay_buffer.size ({cfg.replay_buffer.size}) must equal "
                f"collector.frames_per_batch ({cfg.collector.frames_per_batch}): each batch "
                "replaces the whole buffer"
            )
        if cfg.collector.init_random_frames:
            raise RecipeError(
                "ppo: collector.init_random_frames must be 0: every action learned from needs "
                "the policy's log-probability"
            )
        if cfg.replay_buffer.prioritized:
            raise RecipeError("ppo: replay_buffer.prioritized must be false (on-policy batches)")
        self.run = run
        self.sampler = SamplerWithoutReplacement(drop_last=True)
        action_spec = envs.action_spec(cfg.env, cfg.seed)
        low, high = action_spec.space.low, action_spec.space.high
        actor_spec, critic_spec = ddpg.network_specs(run, action_spec.shape[-1])
        self.network_spec = {**actor_spec, "head": "gaussian"}
        self.keys = [entry[0] for entry in self.network_spec["inputs"]]
        critic_spec = {**critic_spec, "inputs": actor_spec["inputs"]}  # V(s), not Q(s, a)
        self.network = policies.build_network(self.network_spec).to(device)
        self.policy = sac.make_actor(self.network, self.keys, action_spec).to(device)
        value = ValueOperator(policies.build_network(critic_spec), in_keys=self.keys).to(device)
        loss = cfg.loss
        self.loss = ClipPPOLoss(
            self.policy,
            value,
            clip_epsilon=loss.clip_epsilon,
            entropy_bonus=loss.entropy_coeff > 0,
            entropy_coeff=loss.entropy_coeff,
            critic_coeff=loss.critic_coeff,
            normalize_advantage=loss.normalize_advantage,
            loss_critic_type="l2",
        ).to(device)
        self.gae = GAE(gamma=loss.gamma, lmbda=loss.lmbda, value_network=value)
        self.optimizer = loop.adam(self.loss.parameters(), cfg.optim.lr, cfg.optim.weight_decay)
        self.loss_fn = loop.compiled(run, self.loss)
        self.optimizers = {"ppo": self.optimizer}
        self.modules = {"loss": self.loss}
        self.action = {"kind": "continuous", "low": low.tolist(), "high": high.tolist()}
        self.stored = [*envs.transition_keys(run.task), self.loss.tensor_keys.sample_log_prob]

    def demonstrations(self) -> TensorDictBase | None:
        """None: PPO learns from its own experience only."""
        return None

    def pretrain(self, buffer: Any) -> dict[str, float]:
        """Nothing to pre-train."""
        return {}

    def transitions(self, batch: TensorDictBase) -> TensorDictBase:
        """Returns a batch [worlds, time] with its GAE advantages and value targets, flat."""
        data = batch.select(*self.stored).to(self.run.device)
        with torch.no_grad():
            self.gae(data)
        return data.reshape(-1).cpu()

    def explored(self, frames: int) -> dict[str, float]:
        """Nothing to anneal: the policy's own spread explores."""
        return {}

    def update(self, sample: TensorDictBase, buffer: Any) -> dict[str, float]:
        """One gradient step on a minibatch: clipped objective + value loss + entropy bonus."""
        sample = sample.to(self.run.device)
        out = self.loss_fn(sample)
        entropy_bonus = out.get("loss_entropy", 0.0)  # absent with entropy_coeff 0
        total = out["loss_objective"] + out["loss_critic"] + entropy_bonus
        self.optimizer.zero_grad()
        total.backward()
        clip = self.run.cfg.optim.grad_clip
        if clip > 0:
            torch.nn.utils.clip_grad_norm_(self.loss.parameters(), clip)
        self.optimizer.step()
        return {
            "train/loss": float(out["loss_critic"].detach()),
            "train/loss_actor": float(out["loss_objective"].detach()),
            "train/entropy": float(out["entropy"].detach()),
        }


def main(run: Run) -> dict[str, Any]:
    """Trains a PPO run; returns its summary (frames, rates, last evaluation)."""
    return loop.train(run, Learner, updates=updates_per_batch(run.cfg))

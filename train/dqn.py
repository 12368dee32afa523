"""The DQN family on mjland's discrete tasks: DQN, Double, Dueling, prioritized, n-step, DQfD.

    mjland train rocket_discrete_dqn [section.key=value ...] [--resume RUN_DIR]

One recipe switch each: `loss.double` (Double DQN: the online network picks the next action,
the target network values it), `network.dueling` (Q = V + A - mean A), `replay_buffer.
prioritized` (TorchRL's PrioritizedSampler; priorities |TD error| + eps), `loss.n_steps`
(n-step returns, `add_nstep`, whose windows run on across collected batches: `NStepWindows`),
`exploration.hold_steps` (random actions held for several steps: `HeldEGreedyModule`), and
`dqfd.enabled` (Hester et al. 2018, as the counter-drone paper uses it):

- demonstrations from the task's baseline controller (its Variant's baseline), kept in the
  first slots of the replay buffer, which the writer never overwrites, and given a priority
  bonus (`dqfd.priority_bonus`) on top of |TD error|;
- pre-training on the demonstrations alone (`dqfd.pretrain_updates`) before any collection;
- the loss J = J_DQ (1-step) + lambda_nstep J_n (n-step, loss.n_steps) + lambda_margin J_E
  + lambda_l2 L2, with the large-margin loss J_E = max_a [Q(s, a) + l(a_E, a)] - Q(s, a_E),
  l = dqfd.margin where a != a_E (0 otherwise), averaged over the demonstration transitions
  of a batch only, and L2 the sum of squared network weights.

TD targets bootstrap unless `terminated` (a time limit, `truncated`, bootstraps). Images
(intercept depth) go through a CNN torso fused with the scalar observations. The defaults
are the rocket paper's settings (docs/papers.md): a recipe states only what differs.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Literal

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictModule, TensorDictSequential
from torchrl.data import Composite
from torchrl.envs.utils import ExplorationType, exploration_type
from torchrl.modules import EGreedyModule, QValueModule
from torchrl.objectives import DQNLoss, HardUpdate

from mjland import policies
from mjland.train import checkpoints, envs, loop, replay
from mjland.train.config import (
    ConvTorso,
    Recipe,
    RecipeError,
    Run,
    doc,
    hidden_sizes,
    section,
)


@dataclasses.dataclass
class Network(ConvTorso):
    """The Q network: an MLP (with CNN torsos for images), optionally a dueling head."""

    hidden: list[int] | str = doc(
        "V4", "hidden layer sizes, or a preset V1-V4 (the rocket paper)", low=1
    )
    activation: Literal["relu", "tanh", "elu"] = doc("relu", "hidden activation")
    input_scales: dict | Literal["auto"] = doc(
        {}, "factor per observation key, e.g. {pad: [0.2, 1.0]}, or auto (mean / std)"
    )
    dueling: bool = doc(False, "dueling head: Q = V + A - mean(A)")


@dataclasses.dataclass
class Exploration:
    """Epsilon-greedy, epsilon decaying linearly over `annealing_frames`, random actions held
    for `hold_steps` steps (HeldEGreedyModule)."""

    eps_start: float = doc(1.0, "epsilon-greedy: initial epsilon", low=0, high=1)
    eps_end: float = doc(0.05, "epsilon-greedy: final epsilon", low=0, high=1)
    annealing_frames: int = doc(250000, "frames over which epsilon decays linearly", low=0)
    hold_steps: int = doc(
        1, "steps each random action is held for (1: plain epsilon-greedy)", low=1
    )
    decay_per_episode: float = doc(
        0.0,
        "epsilon = max(eps_end, eps_start * this ** finished episodes), the rocket paper's "
        "schedule (0.995); 0: linear over annealing_frames",
        low=0,
        high=1,
    )


@dataclasses.dataclass
class Loss:
    """TorchRL's DQNLoss and its target network."""

    gamma: float = doc(0.995, "discount", low=0, high=1)
    double: bool = doc(False, "Double DQN targets")
    n_steps: int = doc(1, "n-step returns (1: plain TD(0); DQfD uses it for J_n)", low=1)
    loss_function: Literal["l2", "smooth_l1"] = doc("smooth_l1", "TD loss")
    target_update: Literal["soft", "hard", "episodes"] = doc(
        "soft", "target network update: soft, hard every N updates, or every N episodes"
    )
    tau: float = doc(
        0.01, "soft update: target += tau (online - target) each update", above=0, high=1
    )
    hard_update_interval: int = doc(1000, "hard update: updates between copies", low=1)
    sync_episodes: int = doc(
        10,
        "target_update=episodes: finished episodes between copies (the rocket paper: 10)",
        low=1,
    )


@dataclasses.dataclass
class Optim:
    """Adam and the updates per collected batch."""

    lr: float = doc(2.5e-4, "Adam learning rate", above=0)
    weight_decay: float = doc(0.0, "Adam weight decay", low=0)
    grad_clip: float = doc(1.0, "global gradient-norm clip (0: none)", low=0)
    updates_per_batch: int = doc(64, "gradient steps per collected batch", low=1)


@dataclasses.dataclass
class DQfD:
    """Deep Q-learning from demonstrations (Hester et al. 2018)."""

    enabled: bool = doc(False, "DQfD: demonstrations, pre-training, large-margin loss")
    demo_episodes: int = doc(20, "baseline episodes recorded as demonstrations", low=0)
    pretrain_updates: int = doc(1000, "updates on demonstrations before collecting", low=0)
    margin: float = doc(0.8, "large-margin l(a_E, a) for a != a_E", low=0)
    lambda_nstep: float = doc(1.0, "weight of the n-step TD loss J_n", low=0)
    lambda_margin: float = doc(1.0, "weight of the large-margin loss J_E", low=0)
    lambda_l2: float = doc(1e-5, "weight of the L2 penalty on the network weights", low=0)
    priority_bonus: float = doc(1.0, "priority added to demonstration transitions", low=0)


@dataclasses.dataclass
class DQNRecipe(Recipe):
    """A DQN-family recipe: the common sections (their defaults are DQN's) and its own."""

    algorithm: str = doc("dqn", "which loop trains")
    network: Network = section(Network, "the Q network")
    exploration: Exploration = section(Exploration, "epsilon-greedy")
    loss: Loss = section(Loss, "loss")
    optim: Optim = section(Optim, "optimizer")
    dqfd: DQfD = section(DQfD, "DQfD")


# -- Networks and policy. --------------------------------------------------------------------


def network_spec(run: Run, num_actions: int) -> dict[str, Any]:
    """Returns the Q network's spec (mjland.policies.build_network) for a run."""
    cfg = run.cfg.network
    return {
        "inputs": envs.run_inputs(run, cfg.input_scales),
        "cnn": cfg.cnn(),
        "hidden": hidden_sizes(cfg.hidden),
        "activation": cfg.activation,
        "head": "dueling" if cfg.dueling else "linear",
        "outputs": num_actions,
    }


class ArgmaxQValueModule(QValueModule):
    """TorchRL's QValueModule with a tie broken to the first maximum.

    Its one-hot is `value == value.max()`, which puts a 1 at every tied maximum: a row that is
    no action (the env refuses it) and that Double DQN's target would gather twice. Q-values
    do tie (two outputs of a network with dead units), so the greedy action is the argmax.
    """

    @staticmethod
    def _one_hot(value: torch.Tensor) -> torch.Tensor:
        return torch.nn.functional.one_hot(value.argmax(dim=-1), value.shape[-1])


class HeldEGreedyModule(EGreedyModule):
    """Epsilon-greedy whose random actions are held for `hold` steps.

    A world that is not holding starts a hold with probability p = eps / (hold - eps (hold -
    1)): one random action from the spec, kept for `hold` steps, after which the greedy
    action resumes. With that p a fraction eps of the steps explores, as in plain
    epsilon-greedy, but in runs long enough to move the system: a single random 0.02 s pulse
    barely turns a rocket, while the same action held for a second does. hold = 1 is
    TorchRL's EGreedyModule unchanged. The holds live in the acting process and are not
    checkpointed (a resume starts with none).
    """

    def __init__(self, spec: Any, hold: int = 1, **kwargs: Any) -> None:
        super().__init__(spec, **kwargs)
        self.hold = hold
        self.held: torch.Tensor | None = None
        self.left: torch.Tensor | None = None

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        if self.hold <= 1 or exploration_type() not in (ExplorationType.RANDOM, None):
            return super().forward(tensordict)
        action = tensordict.get(self.action_key)
        batch = tensordict.shape
        if self.left is None or self.left.shape != batch:
            self.left = torch.zeros(batch, dtype=torch.int64, device=action.device)
            self.held = torch.zeros_like(action)
        eps = float(self.eps)
        p = eps / (self.hold - eps * (self.hold - 1))
        start = (self.left == 0) & (torch.rand(batch, device=action.device) < p)
        spec = self.spec[self.action_key] if isinstance(self.spec, Composite) else self.spec
        spec = spec if spec.shape == action.shape else spec.expand(action.shape)
        rows = start.reshape(*batch, *([1] * (action.ndim - len(batch))))
        self.held = torch.where(rows, spec.rand().to(action.device), self.held)
        self.left = torch.where(start, torch.full_like(self.left, self.hold), self.left)
        exploring = (self.left > 0).reshape(rows.shape)
        tensordict.set(self.action_key, torch.where(exploring, self.held, action))
        self.left = (self.left - 1).clamp(min=0)
        return tensordict


def make_policy(
    run: Run, network: torch.nn.Module, keys: list[str], action_spec: Any
) -> tuple[TensorDictSequential, EGreedyModule, TensorDictSequential]:
    """Returns (greedy actor, epsilon-greedy module, exploring policy)."""
    cfg = run.cfg.exploration
    value = TensorDictModule(network, in_keys=keys, out_keys=["action_value"])
    actor = TensorDictSequential(value, ArgmaxQValueModule(action_space=None, spec=action_spec))
    greedy = HeldEGreedyModule(
        action_spec,
        hold=cfg.hold_steps,
        eps_init=cfg.eps_start,
        eps_end=cfg.eps_end,
        annealing_num_steps=max(1, cfg.annealing_frames),
    ).to(run.device)
    return actor, greedy, TensorDictSequential(actor, greedy)


def make_loss(run: Run, actor: TensorDictSequential, action_spec: Any) -> tuple:
    """Returns (DQNLoss, target updater)."""
    cfg = run.cfg.loss
    loss = DQNLoss(
        actor,
        loss_function=cfg.loss_function,
        delay_value=True,
        double_dqn=cfg.double,
        action_space=action_spec,
    )
    loss.make_value_estimator(gamma=cfg.gamma)
    if cfg.target_update == "soft":
        target = loop.FusedSoftUpdate(loss, tau=cfg.tau)
    elif cfg.target_update == "hard":
        target = HardUpdate(loss, value_network_update_interval=cfg.hard_update_interval)
    else:  # copied every sync_episodes finished episodes (Learner.explored), not per update
        target = None
    return loss, target


class EpisodeCounter(torch.nn.Module):
    """Finished training episodes and the count at the last target copy (buffers, so that
    checkpoints carry them): what the per-episode schedules count in."""

    def __init__(self) -> None:
        super().__init__()
        self.register_buffer("episodes", torch.zeros((), dtype=torch.int64))
        self.register_buffer("synced", torch.zeros((), dtype=torch.int64))


# -- n-step returns and DQfD. ----------------------------------------------------------------


def add_nstep(data: TensorDictBase, keys: list[str], gamma: float, n: int) -> TensorDictBase:
    """Adds ("nstep", ...) to transitions [worlds, time] (or [time]): the n-step target parts.

    For each t: k = steps until n, the episode's end or the batch's end (whichever first);
    ("nstep", "reward") = sum_{j<k} gamma^j r_{t+j}; ("nstep", key) = the observation after
    step t+k-1; ("nstep", "terminated"/"done") = that step's flags; ("nstep", "steps") = k.
    The flags come from the last step of the window (TorchRL's MultiStep keeps step t's,
    which would bootstrap from a terminal state inside the window).
    """
    flat = data.ndim == 1
    if flat:
        data = data.unsqueeze(0)
    reward = data["next", "reward"]
    done = data["next", "done"].reshape(*data.shape)
    worlds, steps = data.shape
    t = torch.arange(steps).expand(worlds, steps)
    total = torch.zeros_like(reward)
    count = torch.zeros(worlds, steps, dtype=torch.int64)
    last = t.clone()
    alive = torch.ones(worlds, steps, dtype=torch.bool)
    rows = torch.arange(worlds)[:, None]
    for j in range(n):
        index = t + j
        valid = alive & (index < steps)
        clamped = index.clamp(max=steps - 1)
        total = total + torch.where(valid[..., None], gamma**j * reward[rows, clamped], 0.0)
        count = count + valid
        last = torch.where(valid, index, last)
        alive = valid & ~done[rows, clamped]
    nstep = {key: data["next", key][rows, last] for key in keys}
    for flag in ("terminated", "done"):
        nstep[flag] = data["next", flag][rows, last]
    nstep["reward"] = total
    nstep["steps"] = count[..., None]
    data.set("nstep", TensorDict(nstep, batch_size=data.shape))
    return data.squeeze(0) if flat else data


class NStepWindows:
    """n-step targets that see past collector batch boundaries.

    Each batch's last n-1 steps per world wait for the next batch of the same worlds (the
    one whose first trajectory ids continue theirs, or whose worlds ended at the boundary),
    so that their windows run on into it; they are returned, complete, with that batch. A
    tail that no batch continues (the run stopped, a worker was replaced) is returned with
    the windows it has once `limit` tails wait.
    """

    def __init__(self, keys: list[str], gamma: float, n: int, limit: int = 8) -> None:
        self.keys, self.gamma, self.n, self.limit = keys, gamma, n, limit
        self.pending: list[TensorDictBase] = []

    def __call__(self, data: TensorDictBase, traj_ids: torch.Tensor) -> TensorDictBase:
        """Returns the transitions whose windows are complete, flat, with ("nstep", ...)."""
        hold = self.n - 1
        data = data.clone(False)
        data["traj_ids"] = traj_ids.reshape(*data.shape)
        if data.ndim == 1:  # one world
            data = data.unsqueeze(0)
        ready = []
        for index, tail in enumerate(self.pending):
            if self._continues(tail, data):
                data = torch.cat([self.pending.pop(index), data], dim=1)
                break
        if len(self.pending) >= self.limit:
            ready.append(self._windows(self.pending.pop(0)))
        if hold < 1 or data.shape[1] <= hold:
            ready.append(self._windows(data))
        else:
            ready.append(self._windows(data)[:, :-hold])
            self.pending.append(data[:, -hold:].exclude("nstep"))
        return torch.cat([d.reshape(-1) for d in ready]).exclude("traj_ids")

    def _windows(self, data: TensorDictBase) -> TensorDictBase:
        return add_nstep(data, self.keys, self.gamma, self.n)

    @staticmethod
    def _continues(tail: TensorDictBase, data: TensorDictBase) -> bool:
        if tail.shape[0] != data.shape[0]:
            return False
        ended = tail["next", "done"][:, -1].reshape(-1)
        same = tail["traj_ids"][:, -1] == data["traj_ids"][:, 0]
        return bool((same | ended).all())


def nstep_view(sample: TensorDictBase, keys: list[str]) -> TensorDict:
    """Returns the n-step transitions of a sample in DQNLoss's layout (steps_to_next_obs)."""
    nstep = sample["nstep"]
    view = TensorDict(
        {
            **{key: sample[key] for key in keys},
            "action": sample["action"],
            "steps_to_next_obs": nstep["steps"],
            "next": {
                **{key: nstep[key] for key in keys},
                "reward": nstep["reward"],
                "done": nstep["done"],
                "terminated": nstep["terminated"],
            },
        },
        batch_size=sample.batch_size,
    )
    weight = sample.get("priority_weight", None)
    if weight is not None:
        view["priority_weight"] = weight
    return view


def large_margin_loss(
    action_values: torch.Tensor, expert_action: torch.Tensor, margin: float
) -> torch.Tensor:
    """Returns J_E per transition: max_a [Q(s, a) + l(a_E, a)] - Q(s, a_E) (DQfD).

    expert_action is one-hot (..., A); l(a_E, a) = margin for a != a_E, 0 for a = a_E. Zero
    when the demonstrated action leads every other by at least the margin.
    """
    expert = expert_action.to(action_values.dtype)
    augmented = action_values + margin * (1.0 - expert)
    return augmented.max(dim=-1).values - (action_values * expert).sum(dim=-1)


class Learner:
    """The DQN family's network, loss and update for the off-policy loop (mjland.train.loop)."""

    def __init__(self, run: Run) -> None:
        cfg, device = run.cfg, run.device
        if cfg.dqfd.enabled and cfg.loss.n_steps < 2:
            raise RecipeError("dqfd needs loss.n_steps >= 2 for its n-step loss (paper: 10)")
        self.run = run
        # Specs from one env of the recipe; the policy reads only the task's observation keys.
        action_spec = self.action_spec = envs.action_spec(cfg.env, cfg.seed)
        self.network_spec = network_spec(run, action_spec.shape[-1])
        self.keys = [entry[0] for entry in self.network_spec["inputs"]]
        self.network = policies.build_network(self.network_spec).to(device)
        actor, self.greedy, self.policy = make_policy(run, self.network, self.keys, action_spec)
        loss, self.target = make_loss(run, actor, action_spec)
        self.loss = loss.to(device)
        self.optimizer = loop.adam(self.loss.parameters(), cfg.optim.lr, cfg.optim.weight_decay)
        self.loss_fn = loop.compiled(run, self.loss)
        self.optimizers = {"q": self.optimizer}
        self.modules = {"loss": self.loss, "exploration": self.greedy}
        self.per_episode = cfg.exploration.decay_per_episode > 0 or self.target is None
        self.counter = EpisodeCounter()
        if self.per_episode:  # only then: older checkpoints have no such module
            self.modules["episodes"] = self.counter
        self.action = {"kind": "discrete"}
        self.nstep = cfg.loss.n_steps > 1 or cfg.dqfd.enabled
        self.windows = NStepWindows(self.keys, cfg.loss.gamma, cfg.loss.n_steps)
        self.bonus = cfg.dqfd.priority_bonus if cfg.dqfd.enabled else 0.0
        self.stored = envs.transition_keys(run.task)
        self.sampler = None  # the recipe's replay sampler

    def demonstrations(self) -> TensorDictBase | None:
        """Returns baseline-controller transitions in the training env's layout (demo = True),
        actions one-hot like the env's, with n-step targets; None unless DQfD."""
        dqfd = self.run.cfg.dqfd
        if not dqfd.enabled:
            return None
        num_actions = self.action_spec.shape[-1]
        gamma, n = self.run.cfg.loss.gamma, self.run.cfg.loss.n_steps

        def one_hot(actions: list[Any]) -> torch.Tensor:
            indices = torch.tensor([int(a) for a in actions])
            return torch.nn.functional.one_hot(indices, num_actions).to(self.action_spec.dtype)

        recorded = envs.record_baseline(self.run, dqfd.demo_episodes, self.keys, one_hot)
        return torch.cat([add_nstep(data, self.keys, gamma, n) for data in recorded])

    def pretrain(self, buffer: Any) -> dict[str, float]:
        """DQfD's pre-training: updates on the demonstrations alone, before any collection
        (none without demonstrations)."""
        parts: dict[str, float] = {}
        if not buffer.writer.protected:
            return parts
        for _ in range(self.run.cfg.dqfd.pretrain_updates):
            parts = self.update(buffer.sample(), buffer)
        return parts

    def transitions(self, batch: TensorDictBase) -> TensorDictBase:
        """Returns the replay buffer's view of a collected batch: flat, no outcome keys.

        Actions are stored in the env spec's dtype, as demonstrations are (the greedy module's
        one-hot comes out int64 whatever the spec). With n-step returns a batch's last n-1
        steps per world come with the next batch, their windows complete (NStepWindows).
        """
        self.count_episodes(batch)
        data = batch.select(*self.stored).clone()
        data["action"] = data["action"].to(self.action_spec.dtype)
        if self.nstep:
            data = self.windows(data, batch["collector", "traj_ids"])
        data = data.reshape(-1)
        data["demo"] = torch.zeros(*data.shape, 1, dtype=torch.bool)
        return data

    def count_episodes(self, batch: TensorDictBase) -> None:
        """Adds the episodes a collected batch finished to the per-episode schedules' count."""
        if self.per_episode:
            self.counter.episodes += int(batch["next", "done"].sum())

    def explored(self, frames: int) -> dict[str, float]:
        """Anneals epsilon (per frame, or per finished episode) and copies the target network
        when its episodes are due; returns epsilon."""
        cfg = self.run.cfg
        episodes = int(self.counter.episodes)
        if cfg.exploration.decay_per_episode > 0:
            decayed = cfg.exploration.eps_start * cfg.exploration.decay_per_episode**episodes
            self.greedy.eps.fill_(max(cfg.exploration.eps_end, decayed))
        else:
            self.greedy.step(frames)
        if self.target is None and episodes - int(self.counter.synced) >= cfg.loss.sync_episodes:
            checkpoints.copy_to_targets(self.loss)
            self.counter.synced.fill_(episodes)
        return {"train/epsilon": float(self.greedy.eps)}

    def losses(self, sample: TensorDictBase) -> tuple[torch.Tensor, dict[str, float], torch.Tensor]:
        """Returns (total loss, its parts, |TD error| per transition) of a sample.

        Plain: TorchRL's DQNLoss on 1-step or n-step transitions. DQfD: 1-step + lambda n-step
        + lambda J_E (demonstrations only) + lambda L2.
        """
        cfg, dqfd, keys = self.run.cfg.loss, self.run.cfg.dqfd, self.keys
        if not dqfd.enabled:
            target = nstep_view(sample, keys) if cfg.n_steps > 1 else sample
            total = self.loss_fn(target)["loss"]
            return total, {"train/loss": float(total.detach())}, target["td_error"].sqrt()
        one_step = self.loss_fn(sample)["loss"]
        n_step = self.loss_fn(nstep_view(sample, keys))["loss"]
        action_values = self.network(*(sample[key] for key in keys))
        demo = sample["demo"].reshape(-1).to(action_values.dtype)
        margin = large_margin_loss(action_values, sample["action"], dqfd.margin)
        j_e = (margin * demo).sum() / demo.sum().clamp(min=1.0)
        l2 = sum(p.pow(2).sum() for p in self.network.parameters())
        total = one_step + dqfd.lambda_nstep * n_step + dqfd.lambda_margin * j_e
        total = total + dqfd.lambda_l2 * l2
        parts = {
            "train/loss": float(total.detach()),
            "train/loss_1step": float(one_step.detach()),
            "train/loss_nstep": float(n_step.detach()),
            "train/loss_margin": float(j_e.detach()),
            "train/l2": float(l2.detach()),
        }
        return total, parts, sample["td_error"].sqrt()

    def update(self, sample: TensorDictBase, buffer: Any) -> dict[str, float]:
        """One gradient step on a sample; priorities follow its TD errors."""
        sample = sample.to(self.run.device)
        total, parts, td_error = self.losses(sample)
        self.optimizer.zero_grad()
        total.backward()
        parameters = list(self.loss.parameters())
        clip = self.run.cfg.optim.grad_clip
        if clip > 0:
            parts["train/grad_norm"] = float(torch.nn.utils.clip_grad_norm_(parameters, clip))
        else:
            norms = [p.grad.norm() for p in parameters if p.grad is not None]
            parts["train/grad_norm"] = float(torch.stack(norms).norm()) if norms else 0.0
        self.optimizer.step()
        if self.target is not None:
            self.target.step()
        replay.update_priorities(buffer, sample, td_error, self.bonus)
        return parts


def main(run: Run) -> dict[str, Any]:
    """Trains a run of the DQN family; returns its summary (frames, rates, last evaluation)."""
    return loop.train(run, Learner)

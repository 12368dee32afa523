"""The DQN family on mjland's discrete tasks: DQN, Double, Dueling, prioritized, n-step, DQfD.

    mjland train rocket_discrete_dqn [section.key=value ...] [--resume RUN_DIR]

One recipe switch each: `loss.double` (Double DQN: the online network picks the next action,
the target network values it), `network.dueling` (Q = V + A - mean A), `replay_buffer.
prioritized` (TorchRL's PrioritizedSampler; priorities |TD error| + eps), `loss.n_steps`
(n-step returns computed per collected batch, see `add_nstep`), and `dqfd.enabled` (Hester et
al. 2018, as the counter-drone paper uses it):

- demonstrations from the task's baseline controller (mjland.controllers.BASELINES), kept in
  the first slots of the replay buffer, which the writer never overwrites, and given a
  priority bonus (`dqfd.priority_bonus`) on top of |TD error|;
- pre-training on the demonstrations alone (`dqfd.pretrain_updates`) before any collection;
- the loss J = J_DQ (1-step) + lambda_nstep J_n (n-step, loss.n_steps) + lambda_margin J_E
  + lambda_l2 L2, with the large-margin loss J_E = max_a [Q(s, a) + l(a_E, a)] - Q(s, a_E),
  l = dqfd.margin where a != a_E (0 otherwise), averaged over the demonstration transitions
  of a batch only, and L2 the sum of squared network weights.

TD targets bootstrap unless `terminated` (a time limit, `truncated`, bootstraps). Images
(intercept depth) go through a CNN torso fused with the scalar observations.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictModule, TensorDictSequential
from torchrl.modules import EGreedyModule, QValueModule
from torchrl.objectives import DQNLoss, HardUpdate, SoftUpdate

from mjland import policies
from mjland.train import common
from mjland.train.common import Field

SCHEMA: dict[str, dict[str, Field]] = {
    "network": {
        "hidden": Field("hidden", "hidden layer sizes, or a preset V1-V4 (the rocket paper)"),
        "activation": Field("str", "hidden activation", ("relu", "tanh", "elu")),
        "input_scales": Field("dict", "factor per observation key, e.g. {position: 0.1}"),
        "dueling": Field("bool", "dueling head: Q = V + A - mean(A)"),
        "cnn_channels": Field("ints", "images: channels of each convolution"),
        "cnn_kernels": Field("ints", "images: kernel size of each convolution"),
        "cnn_strides": Field("ints", "images: stride of each convolution"),
    },
    "exploration": {
        "eps_start": Field("float", "epsilon-greedy: initial epsilon"),
        "eps_end": Field("float", "epsilon-greedy: final epsilon"),
        "annealing_frames": Field("int", "frames over which epsilon decays linearly"),
    },
    "loss": {
        "gamma": Field("float", "discount"),
        "double": Field("bool", "Double DQN targets"),
        "n_steps": Field("int", "n-step returns (1: plain TD(0); DQfD uses it for J_n)"),
        "loss_function": Field("str", "TD loss", ("l2", "smooth_l1")),
        "target_update": Field("str", "target network update", ("soft", "hard")),
        "tau": Field("float", "soft update: target += tau (online - target) each update"),
        "hard_update_interval": Field("int", "hard update: updates between copies"),
    },
    "optim": {"lr": Field("float", "Adam learning rate")},
    "dqfd": {
        "enabled": Field("bool", "DQfD: demonstrations, pre-training, large-margin loss"),
        "demo_episodes": Field("int", "baseline episodes recorded as demonstrations"),
        "pretrain_updates": Field("int", "updates on demonstrations before collecting"),
        "margin": Field("float", "large-margin l(a_E, a) for a != a_E"),
        "lambda_nstep": Field("float", "weight of the n-step TD loss J_n"),
        "lambda_margin": Field("float", "weight of the large-margin loss J_E"),
        "lambda_l2": Field("float", "weight of the L2 penalty on the network weights"),
        "priority_bonus": Field("float", "priority added to demonstration transitions"),
    },
}


# -- Networks and policy. --------------------------------------------------------------------


def network_spec(run: common.Run, num_actions: int) -> dict[str, Any]:
    """Returns the Q network's spec (mjland.policies.build_network) for a run."""
    cfg = run.cfg["network"]
    return {
        "inputs": common.network_inputs(run.task, cfg["input_scales"]),
        "cnn": {
            "channels": cfg["cnn_channels"],
            "kernels": cfg["cnn_kernels"],
            "strides": cfg["cnn_strides"],
        },
        "hidden": common.hidden_sizes(cfg["hidden"]),
        "activation": cfg["activation"],
        "head": "dueling" if cfg["dueling"] else "linear",
        "outputs": num_actions,
    }


def make_policy(
    run: common.Run, network: torch.nn.Module, keys: list[str], action_spec: Any
) -> tuple[TensorDictSequential, EGreedyModule, TensorDictSequential]:
    """Returns (greedy actor, epsilon-greedy module, exploring policy)."""
    cfg = run.cfg["exploration"]
    value = TensorDictModule(network, in_keys=keys, out_keys=["action_value"])
    actor = TensorDictSequential(value, QValueModule(action_space=None, spec=action_spec))
    greedy = EGreedyModule(
        action_spec,
        eps_init=cfg["eps_start"],
        eps_end=cfg["eps_end"],
        annealing_num_steps=max(1, cfg["annealing_frames"]),
    ).to(run.device)
    return actor, greedy, TensorDictSequential(actor, greedy)


def make_loss(run: common.Run, actor: TensorDictSequential, action_spec: Any) -> tuple:
    """Returns (DQNLoss, target updater)."""
    cfg = run.cfg["loss"]
    loss = DQNLoss(
        actor,
        loss_function=cfg["loss_function"],
        delay_value=True,
        double_dqn=cfg["double"],
        action_space=action_spec,
    )
    loss.make_value_estimator(gamma=cfg["gamma"])
    if cfg["target_update"] == "soft":
        target = SoftUpdate(loss, tau=cfg["tau"])
    else:
        target = HardUpdate(loss, value_network_update_interval=cfg["hard_update_interval"])
    return loss, target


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


def collect_demonstrations(
    run: common.Run, episodes: int, keys: list[str], action_spec: Any
) -> TensorDict:
    """Returns baseline-controller transitions in the training env's layout (demo = True).

    common.record_baseline's episodes, actions one-hot like the env's, with n-step targets.
    """
    num_actions = action_spec.shape[-1]
    gamma, n = run.cfg["loss"]["gamma"], run.cfg["loss"]["n_steps"]

    def one_hot(actions: list[Any]) -> torch.Tensor:
        indices = torch.tensor([int(a) for a in actions])
        return torch.nn.functional.one_hot(indices, num_actions).to(action_spec.dtype)

    recorded = common.record_baseline(run, episodes, keys, one_hot)
    return torch.cat([add_nstep(data, keys, gamma, n) for data in recorded])


# -- Training. -------------------------------------------------------------------------------


def transitions(
    batch: TensorDictBase, keys: list[str], run: common.Run, nstep: bool, action_spec: Any
) -> TensorDictBase:
    """Returns the replay buffer's view of a collected batch: flat, no outcome keys.

    Actions are stored in the env spec's dtype, as demonstrations are (the greedy module's
    one-hot comes out int64 whatever the spec).
    """
    data = batch.select(*common.transition_keys(run.task)).clone()
    data["action"] = data["action"].to(action_spec.dtype)
    if nstep:
        data = add_nstep(data, keys, run.cfg["loss"]["gamma"], run.cfg["loss"]["n_steps"])
    data["demo"] = torch.zeros(*data.shape, 1, dtype=torch.bool)
    return data.reshape(-1)


def losses(
    run: common.Run,
    loss: DQNLoss,
    network: torch.nn.Module,
    sample: TensorDictBase,
    keys: list[str],
) -> tuple[torch.Tensor, dict[str, float], torch.Tensor]:
    """Returns (total loss, its parts, |TD error| per transition) of a sample.

    Plain: TorchRL's DQNLoss on 1-step or n-step transitions. DQfD: 1-step + lambda n-step
    + lambda J_E (demonstrations only) + lambda L2.
    """
    cfg, dqfd = run.cfg["loss"], run.cfg["dqfd"]
    if not dqfd["enabled"]:
        target = nstep_view(sample, keys) if cfg["n_steps"] > 1 else sample
        total = loss(target)["loss"]
        return total, {"train/loss": float(total.detach())}, target["td_error"].sqrt()
    one_step = loss(sample)["loss"]
    n_step = loss(nstep_view(sample, keys))["loss"]
    action_values = network(*(sample[key] for key in keys))
    demo = sample["demo"].reshape(-1).to(action_values.dtype)
    margin = large_margin_loss(action_values, sample["action"], dqfd["margin"])
    j_e = (margin * demo).sum() / demo.sum().clamp(min=1.0)
    l2 = sum(p.pow(2).sum() for p in network.parameters())
    total = (
        one_step
        + dqfd["lambda_nstep"] * n_step
        + dqfd["lambda_margin"] * j_e
        + dqfd["lambda_l2"] * l2
    )
    parts = {
        "train/loss": float(total.detach()),
        "train/loss_1step": float(one_step.detach()),
        "train/loss_nstep": float(n_step.detach()),
        "train/loss_margin": float(j_e.detach()),
        "train/l2": float(l2.detach()),
    }
    return total, parts, sample["td_error"].sqrt()


def main(run: common.Run) -> dict[str, Any]:
    """Trains a run of the DQN family; returns its summary (frames, rates, last evaluation)."""
    cfg = run.cfg
    if cfg["dqfd"]["enabled"] and cfg["loss"]["n_steps"] < 2:
        raise common.RecipeError("dqfd needs loss.n_steps >= 2 for its n-step loss (paper: 10)")
    common.quiet_torchrl()
    common.seed_everything(cfg["seed"])
    device = run.device

    # Specs from one env of the recipe; the policy reads only the task's observation keys.
    probe = common.make_env(cfg["env"], cfg["seed"])
    action_spec = probe.action_spec_unbatched
    probe.close(raise_if_closed=False)
    spec = network_spec(run, action_spec.shape[-1])
    keys = [entry[0] for entry in spec["inputs"]]
    network = policies.build_network(spec).to(device)
    actor, greedy, policy = make_policy(run, network, keys, action_spec)
    loss, target = make_loss(run, actor, action_spec)
    loss = loss.to(device)
    optimizer = common.make_optimizer(
        loss.parameters(), cfg["optim"]["lr"], cfg["optim"]["weight_decay"]
    )
    buffer = common.make_replay_buffer(run)
    nstep = cfg["loss"]["n_steps"] > 1 or cfg["dqfd"]["enabled"]
    modules = {"loss": loss, "exploration": greedy}
    optimizers = {"q": optimizer}
    frames = run.frames
    extra = common.restore_training(run, modules, optimizers, buffer) if run.resumed else {}
    logger = common.RunLogger(run, cfg["collector"]["total_frames"])
    action = {"kind": "discrete"}
    policy_section = common.policy_metadata(run, spec, action)
    bonus = cfg["dqfd"]["priority_bonus"] if cfg["dqfd"]["enabled"] else 0.0

    def update(sample: TensorDictBase) -> dict[str, float]:
        sample = sample.to(device)
        total, parts, td_error = losses(run, loss, network, sample, keys)
        optimizer.zero_grad()
        total.backward()
        parts["train/grad_norm"] = common.clip_gradients(
            loss.parameters(), cfg["optim"]["grad_clip"]
        )
        optimizer.step()
        target.step()
        common.update_priorities(buffer, sample, td_error, bonus)
        logger.updates += 1
        return parts

    # DQfD: demonstrations first (kept for good), then pre-training on them alone.
    if cfg["dqfd"]["enabled"] and buffer.writer.protected == 0:
        demos = collect_demonstrations(run, cfg["dqfd"]["demo_episodes"], keys, action_spec)
        buffer.extend(demos)
        buffer.writer.protected = len(demos)
        if not extra.get("pretrained"):
            for _ in range(cfg["dqfd"]["pretrain_updates"]):
                parts = update(buffer.sample())
            if cfg["dqfd"]["pretrain_updates"]:
                logger.log({f"pretrain/{k.split('/')[-1]}": v for k, v in parts.items()}, 0)
        extra["pretrained"] = True

    def greedy_policy() -> policies.NetworkPolicy:
        return policies.NetworkPolicy(
            copy.deepcopy(network).cpu().eval(),
            keys,
            action,
            "network",
            common.training_timestep(run),
        )

    def checkpoint(at: int) -> None:
        common.save_training(run, at, modules, optimizers, (network, policy_section), buffer, extra)

    total_frames = cfg["collector"]["total_frames"]
    collector, sync = common.make_collector(
        run, policy, seed=cfg["seed"] + frames, total_frames=max(0, total_frames - frames)
    )
    warmup = max(cfg["collector"]["init_random_frames"], cfg["replay_buffer"]["batch_size"])
    report: dict[str, Any] | None = None
    evaluated_at = -1
    parts: dict[str, float] = {}
    logger.start()
    try:
        for batch in common.batches(collector, cfg["collector"]["timeout_s"]):
            previous, frames = frames, frames + batch.numel()
            logger.log(logger.episodes(batch), frames)
            buffer.extend(transitions(batch, keys, run, nstep, action_spec))
            greedy.step(batch.numel())
            if frames >= warmup and len(buffer) >= cfg["replay_buffer"]["batch_size"]:
                for _ in range(cfg["optim"]["updates_per_batch"]):
                    parts = update(buffer.sample())
                sync()
            logger.log({**parts, "train/epsilon": float(greedy.eps)}, frames)
            if common.due(frames, previous, cfg["eval"]["interval"]):
                report = common.evaluate_and_log(
                    run, logger, greedy_policy(), frames, network, policy_section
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
            run, logger, greedy_policy(), frames, network, policy_section
        )
    logger.log(rates, frames)
    checkpoint(frames)
    logger.close()
    return {"frames": frames, **rates, "eval": report, "updates": logger.updates}

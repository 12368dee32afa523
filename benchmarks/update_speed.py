"""The cost of one gradient update: mjland's learners beside Stable-Baselines3's, same network.

    python benchmarks/update_speed.py [--updates 300] [--threads 1] [--recipes ...]

For each recipe (default: rocket_discrete_dqn and ship_landing_vertical_ddpg), both sides
get a replay buffer of the recipe's task filled with the same number of random-action
frames, the recipe's network (hidden sizes, activation), batch size, optimizer and loss
settings, and then make `--updates` gradient steps, timed after 20 of warm-up: mjland through
its Learner.update (sample, TorchRL loss, backward, optimizer and target steps, priorities),
SB3 through model.train(gradient_steps=1) (sample, loss, backward, optimizer step, its target
update). mjland is timed twice: as recipes run by default, and with `compile=true`
(torch.compile on the losses, as TorchRL's own training scripts do). The three take turns of
25 updates each until every one has made `--updates`, so that a change in the machine's load
falls on all of them alike. Prints milliseconds per update and the ratios to SB3. Needs the
extra: pip install 'mjland[sb3]'. Numbers depend on the machine and its load; nothing is
asserted.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import torch

from mjland.train import collect, config, ddpg, dqn, replay, run

try:
    from stable_baselines3 import DDPG, DQN
    from stable_baselines3.common.logger import Logger
except ImportError:
    raise SystemExit("update_speed needs Stable-Baselines3: pip install 'mjland[sb3]'") from None

import sb3_compare  # the recipe -> SB3 translation (benchmarks/sb3_compare.py)

_FILL = 4096  # random-action frames in each buffer
_WARMUP = 20  # updates before timing (torch.compile compiles in these)
_ROUND = 25  # updates per turn: the sides take turns until --updates each
_LEARNERS = {"dqn": (dqn.Learner, DQN), "ddpg": (ddpg.Learner, DDPG)}


def mjland_update(recipe: str, folder: Path, compiled: bool = False) -> Callable[[], None]:
    """Returns one update of a recipe's learner on a filled buffer (`compiled`: with the
    recipe's compile switch on), warmed up (compilation included)."""
    overrides = ["eval.episodes=1", f"compile={str(compiled).lower()}"]
    name = f"{recipe}-compiled" if compiled else recipe
    started = run.start_run(recipe, overrides, out=folder / name)
    learner = _LEARNERS[started.cfg.algorithm][0](started)
    buffer = replay.make_replay_buffer(started.cfg.replay_buffer, learner.sampler)
    collector, _ = collect.make_collector(started, None, started.cfg.seed, total_frames=_FILL)
    for batch in collector:
        buffer.extend(learner.transitions(batch))
    collect.shutdown(collector)

    def update() -> None:
        learner.update(buffer.sample(), buffer)

    for _ in range(_WARMUP):
        update()
    return update


def sb3_update(recipe: str) -> Callable[[], None]:
    """Returns one SB3 update with the recipe's settings on a filled buffer, warmed up."""
    _, cfg = run.load_recipe(recipe)
    mapping = config.to_mapping(cfg)
    model = sb3_compare.make_sb3(mapping, _LEARNERS[cfg.algorithm][1], _FILL)
    model.learning_starts = _FILL + 1  # fill with random actions only
    model.gradient_steps = 0
    model.learn(total_timesteps=_FILL)
    model.set_logger(Logger(folder=None, output_formats=[]))
    batch = cfg.replay_buffer.batch_size

    def update() -> None:
        model.train(gradient_steps=1, batch_size=batch)

    for _ in range(_WARMUP):
        update()
    return update


def interleaved_ms(updates: dict[str, Callable[[], None]], total: int) -> dict[str, float]:
    """Returns each side's milliseconds per update over `total` updates, taken in turns of
    _ROUND updates each, so that a change in the machine's load falls on every side alike."""
    spent = dict.fromkeys(updates, 0.0)
    rounds = max(1, total // _ROUND)
    for _ in range(rounds):
        for name, update in updates.items():
            begun = time.perf_counter()
            for _ in range(_ROUND):
                update()
            spent[name] += time.perf_counter() - begun
    return {name: 1e3 * seconds / (rounds * _ROUND) for name, seconds in spent.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--updates", type=int, default=300)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument(
        "--recipes", nargs="+", default=["rocket_discrete_dqn", "ship_landing_vertical_ddpg"]
    )
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    header = ["mjland ms", "compiled ms", "SB3 ms", "mjland/SB3", "compiled/SB3"]
    print(f"{'recipe':30s}" + "".join(f"{h:>13s}" for h in header))
    with tempfile.TemporaryDirectory() as folder:
        for recipe in args.recipes:
            sides = {
                "ours": mjland_update(recipe, Path(folder)),
                "fast": mjland_update(recipe, Path(folder), compiled=True),
                "theirs": sb3_update(recipe),
            }
            ms = interleaved_ms(sides, args.updates)
            ours, fast, theirs = ms["ours"], ms["fast"], ms["theirs"]
            row = [ours, fast, theirs, ours / theirs, fast / theirs]
            print(f"{recipe:30s}" + "".join(f"{v:13.2f}" for v in row))


if __name__ == "__main__":
    main()

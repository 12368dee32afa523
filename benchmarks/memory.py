"""Memory: bytes per world of the batched env, and bytes per transition of the replay buffers
of the image tasks.

Part 1, per task: the resident memory a process gains building mjland.envs.worlds.WorldBatch
of N worlds, resetting them and stepping 10 control steps, for N = 256 and 1024 (each in a
fresh process, so one measurement's allocations do not hide another's), divided by N; and the
marginal bytes per world between the two, which leaves out what every batch pays once (the
compiled model, the reference dm_control env). MuJoCo's own share is reported beside them:
each world's MjData buffer and the high-water mark of its arena (`mujoco.batch` holds one
MjData per world; the arena's reserved size, most of it never touched, is printed below).

Part 2, per image-task recipe: the bytes one transition takes in the recipe's replay buffer
(TorchRL's LazyTensorStorage holds the keys `train.envs.transition_keys` names, as the
collector writes them after the recipe's transforms), split into the image keys and the rest,
with what the images would take stored as uint8 or float16 instead.

    python benchmarks/memory.py
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from mjland import tasks
from mjland.envs.worlds import WorldBatch
from mjland.train import envs, run

TASKS = tasks.vector_tasks()
IMAGE_RECIPES = ("intercept_depth_dqn", "ship_landing_vision_ddpg")
SIZES = (256, 1024)


def _resident_bytes() -> int:
    """Returns this process's resident set size in bytes (Linux /proc)."""
    with open("/proc/self/statm") as statm:
        return int(statm.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def measure_batch(name: str, num_worlds: int) -> dict[str, float]:
    """Returns the resident bytes a WorldBatch of `num_worlds` worlds of task `name` adds."""
    domain, task = tasks.split_name(name)
    before = _resident_bytes()
    batch = WorldBatch(domain, task, num_worlds, seed=0)
    batch.reset(np.arange(num_worlds))
    spec = batch.action_spec
    if hasattr(spec, "num_values"):
        action = np.zeros(num_worlds, dtype=np.int64)
    else:
        action = np.zeros((num_worlds, *spec.shape))
    for _ in range(10):
        batch.step(action)
        batch.observation()
    after = _resident_bytes()
    data = batch.world(0)[1]
    return {
        "bytes": float(after - before),
        # what MuJoCo uses of each world's MjData: its buffer and the arena's high-water mark
        "mujoco_bytes_per_world": float(int(data.nbuffer) + int(data.maxuse_arena)),
        "arena_reserved": float(data.narena),
    }


def _in_subprocess(name: str, num_worlds: int) -> dict[str, float]:
    code = (
        f"import json, sys; sys.path.insert(0, {str(Path(__file__).resolve().parent)!r}); "
        "import memory; "
        f"print(json.dumps(memory.measure_batch({name!r}, {num_worlds})))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], check=True, capture_output=True, text=True
    ).stdout
    return json.loads(out.strip().splitlines()[-1])


def batch_part() -> None:
    print(
        f"{'task':24} {'N':>5} {'MiB':>8} {'KiB/world':>10} {'marginal KiB/world':>19} "
        f"{'MuJoCo KiB/world':>17}"
    )
    for name in TASKS:
        figures = {n: _in_subprocess(name, n) for n in SIZES}
        small, large = SIZES
        marginal = (figures[large]["bytes"] - figures[small]["bytes"]) / (large - small)
        for n in SIZES:
            total = figures[n]["bytes"]
            print(
                f"{name if n == small else '':24} {n:5d} {total / 2**20:8.1f} "
                f"{total / n / 1024:10.1f} {marginal / 1024 if n == large else float('nan'):19.1f} "
                f"{figures[n]['mujoco_bytes_per_world'] / 1024:17.1f}"
            )
        print(
            f"{'':24} arena reserved per world {figures[large]['arena_reserved'] / 2**20:.1f} MiB"
        )


def replay_part() -> None:
    print()
    print(
        f"{'recipe':28} {'key':18} {'dtype':9} {'bytes/transition':>17} {'as uint8':>9} "
        f"{'as float16':>11}"
    )
    for recipe in IMAGE_RECIPES:
        _, cfg = run.load_recipe(recipe, ["env.num_envs=2"])
        env = envs.make_env(cfg.env, seed=0)
        try:
            rollout = env.rollout(4, break_when_any_done=False)
        finally:
            env.close()
        transitions = rollout.reshape(-1).select(*envs.transition_keys(cfg.env.task))
        count = transitions.batch_size[0]
        total = 0
        images = {"bytes": 0, "uint8": 0, "float16": 0}
        rows = []
        for key, value in transitions.items(include_nested=True, leaves_only=True):
            size = value.numel() * value.element_size() // count
            total += size
            label = "/".join(key) if isinstance(key, tuple) else key
            if value.dim() >= 3:  # (batch, H, W[, C]): an image
                elements = value.numel() // count  # a narrower type only where it is one
                as_uint8, as_half = min(size, elements), min(size, 2 * elements)
                images["bytes"] += size
                images["uint8"] += as_uint8
                images["float16"] += as_half
                rows.append((label, value.dtype, size, as_uint8, as_half))
        for i, (label, dtype, size, as_uint8, as_half) in enumerate(rows):
            name = recipe if i == 0 else ""
            dtype_name = str(dtype).removeprefix("torch.")
            print(f"{name:28} {label:18} {dtype_name:9} {size:17d} {as_uint8:9d} {as_half:11d}")
        rest = total - images["bytes"]
        print(f"{'':28} {'other keys':18} {'':9} {rest:17d}")
        print(
            f"{'':28} {'transition':18} {'':9} {total:17d} {rest + images['uint8']:9d} "
            f"{rest + images['float16']:11d}"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.parse_args()
    batch_part()
    replay_part()


if __name__ == "__main__":
    main()

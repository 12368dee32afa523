"""Soak: long runs of the batched env and the image tasks, env create / close cycles.

Runs, in one process: the batched env (rocket/gimbal, 64 worlds) for --steps control steps
with random actions, a non-finite action in one world now and then (it ends as
physics_diverged and resets); the image task intercept/depth on the dm_env front-end for
--steps / 10 steps with resets; then --cycles create / reset / step / close cycles of the
image task on every front-end (dm_env, Gymnasium, TorchRL, the batched env). It reports the
resident memory and open file descriptors at the start (after one warm-up cycle, which loads
the GL libraries once) and at the end, and the exceptions raised (it counts them and goes on).

A leak shows as growth with the number of cycles: the run passes with no exception, the
descriptors ending where they started, and resident memory growing by less than --rss-bound
MiB from the first tenth of the cycles to the last (it is sampled every tenth; the steps and
the first cycles fill caches once, which the start figure includes). Memory is read
after a garbage collection and glibc's malloc_trim, which hands freed heap pages back: glibc
otherwise keeps them (creating and freeing mujoco.batch worlds reads as 200 MB that plateaus,
and is back to the start after a trim); the figure before the trim is reported beside it.

    python benchmarks/soak.py [--steps 20000] [--cycles 300] [--rss-bound 64]
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import gc
import json
import os
import sys
import time
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np

import mjland
from mjland import tasks
from mjland.envs.batch import BatchedEnv
from mjland.envs.worlds import WorldBatch

IMAGE_TASK = ("intercept", "depth")


def resident_mib() -> float:
    """Returns this process's resident memory (MiB), from /proc."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise RuntimeError("no VmRSS in /proc/self/status")


def settled_mib() -> tuple[float, float]:
    """Returns resident memory (MiB) after a garbage collection, before and after malloc_trim."""
    gc.collect()
    before = resident_mib()
    with contextlib.suppress(OSError, AttributeError):  # not glibc: report what there is
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    return before, resident_mib()


def open_descriptors() -> int:
    """Returns how many file descriptors this process holds open."""
    return len(os.listdir("/proc/self/fd"))


def _batched_steps(steps: int, random: np.random.RandomState) -> None:
    worlds = WorldBatch("rocket", "gimbal", 64, seed=0)
    try:
        worlds.reset(np.arange(64))
        for step in range(steps):
            actions = random.uniform(-1, 1, size=(64, 2))
            if step % 97 == 0:
                actions[step % 64] = np.nan  # one world diverges
            _, terminated, truncated = worlds.step(actions)
            observation = worlds.observation()
            assert all(np.isfinite(v).all() for v in observation.values()), "NaN observation"
            done = np.flatnonzero(terminated | truncated)
            if done.size:
                worlds.reset(done)
    finally:
        worlds.close()


def _image_steps(steps: int, random: np.random.RandomState) -> None:
    env = tasks.load(*IMAGE_TASK, {"random": 0})
    try:
        time_step = env.reset()
        for _ in range(steps):
            time_step = env.step(random.randint(5))
            if time_step.last():
                time_step = env.reset()
    finally:
        env.close()


def _dm_cycle() -> None:
    env = tasks.load(*IMAGE_TASK, {"random": 0})
    env.reset()
    env.step(0)
    env.close()


def _gym_cycle() -> None:
    env = gymnasium.make("mjland/InterceptDepth-v0")
    env.reset(seed=0)
    env.step(0)
    env.close()


def _torchrl_cycle() -> None:
    env = mjland.make_torchrl(*IMAGE_TASK)
    env.rollout(2)
    env.close()


def _batched_cycle() -> None:
    env = BatchedEnv(*IMAGE_TASK, 2, seed=0)
    env.rollout(2)
    env.close()


CYCLES: dict[str, Callable[[], None]] = {
    "dm_env": _dm_cycle,
    "gymnasium": _gym_cycle,
    "torchrl": _torchrl_cycle,
    "batched": _batched_cycle,
}


def soak(steps: int, cycles: int, rss_bound_mib: float) -> dict[str, Any]:
    """Runs the soak; returns its measurements and whether it passed."""
    random = np.random.RandomState(0)
    errors: list[str] = []

    def guarded(name: str, work: Callable[[], None]) -> None:
        try:
            work()
        except Exception:
            errors.append(f"{name}: {traceback.format_exc(limit=3)}")

    for name, cycle in CYCLES.items():  # warm-up: GL libraries, caches, first allocations
        guarded(f"warm-up {name}", cycle)
    untrimmed, trimmed = settled_mib()
    start = {"rss_mib": trimmed, "rss_untrimmed_mib": untrimmed, "fds": open_descriptors()}
    started = time.perf_counter()
    guarded("batched steps", lambda: _batched_steps(steps, random))
    guarded("image steps", lambda: _image_steps(max(1, steps // 10), random))
    samples = []  # (cycles done, trimmed resident MiB)
    every = max(1, cycles // 10)
    for done in range(1, cycles + 1):
        for name, cycle in CYCLES.items():
            guarded(name, cycle)
        if done % every == 0:
            samples.append((done, round(settled_mib()[1], 1)))
    untrimmed, trimmed = settled_mib()
    end = {"rss_mib": trimmed, "rss_untrimmed_mib": untrimmed, "fds": open_descriptors()}
    growth = samples[-1][1] - samples[0][1] if len(samples) > 1 else 0.0
    return {
        "steps": steps,
        "cycles": cycles,
        "start": start,
        "end": end,
        "rss_growth_mib": round(growth, 1),  # over the cycles, first sample to last
        "rss_samples": samples,
        "rss_bound_mib": rss_bound_mib,
        "exceptions": len(errors),
        "errors": errors[:5],
        "wall_s": time.perf_counter() - started,
        "passed": not errors and end["fds"] <= start["fds"] and growth < rss_bound_mib,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=20000, help="batched env control steps")
    parser.add_argument("--cycles", type=int, default=300, help="create / close cycles")
    parser.add_argument(
        "--rss-bound", type=float, default=16.0, help="growth allowed over the cycles (MiB)"
    )
    args = parser.parse_args(argv)
    result = soak(args.steps, args.cycles, args.rss_bound)
    print(json.dumps(result, indent=2))
    return 0 if result["passed"] else 1


if __name__ == "__main__":
    sys.exit(main())

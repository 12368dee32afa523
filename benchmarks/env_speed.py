"""Env steps per second of each API over the same task, against a raw mj_step loop.

For each ship_landing task: a raw `mujoco.mj_step` loop on the task's compiled model with the
same physics substeps per control step, the dm_control env (dm_env API), the Gymnasium env
and the TorchRL env (DMControlWrapper). Printed as steps/s and as ratios to the raw loop, all
measured in this one run (these machines are noisy; compare ratios, not absolute numbers).

    python benchmarks/env_speed.py [--seconds 2]
"""

from __future__ import annotations

import argparse
import time

import gymnasium
import mujoco
import numpy as np
import torch

import mjland
from mjland.gym_env import gym_id

TASKS = (("ship_landing", "vertical"), ("ship_landing", "full"))


def _rate(step, seconds: float) -> float:
    """Returns calls of step() per second over about `seconds` (after a short warm-up)."""
    for _ in range(50):
        step()
    count, start = 0, time.perf_counter()
    while (elapsed := time.perf_counter() - start) < seconds:
        for _ in range(100):
            step()
        count += 100
    return count / elapsed


def raw_loop(domain: str, task: str, seconds: float) -> float:
    env = mjland.load(domain, task, {"random": 0})
    env.reset()
    model, data = env.physics.model.ptr, env.physics.data.ptr
    substeps = round(env.control_timestep() / model.opt.timestep)
    data.ctrl[:4] = env.physics.hover_thrust()
    return _rate(lambda: mujoco.mj_step(model, data, substeps), seconds)


def dm_env_loop(domain: str, task: str, seconds: float) -> float:
    env = mjland.load(domain, task, {"random": 0}, {"time_limit": 1e9})
    env.reset()
    action = np.full(env.action_spec().shape, -0.5)
    if action.size == 4:
        action[1:] = 0.0
    return _rate(lambda: env.step(action), seconds)


def gym_loop(domain: str, task: str, seconds: float) -> float:
    env = gymnasium.make(gym_id(domain, task), time_limit=1e9)
    env.reset(seed=0)
    action = np.full(env.action_space.shape, -0.5, dtype=np.float32)
    if action.size == 4:
        action[1:] = 0.0

    def step() -> None:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()

    return _rate(step, seconds)


def torchrl_loop(domain: str, task: str, seconds: float) -> float:
    env = mjland.make_torchrl(domain, task, seed=0, environment_kwargs={"time_limit": 1e9})
    tensordict = env.reset()
    action = torch.full(env.action_spec.shape, -0.5, dtype=env.action_spec.dtype)
    if action.numel() == 4:
        action[1:] = 0.0
    tensordict["action"] = action
    state = {"tensordict": tensordict}

    def step() -> None:
        _, state["tensordict"] = env.step_and_maybe_reset(state["tensordict"])
        state["tensordict"]["action"] = action

    return _rate(step, seconds)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=2.0, help="time per measurement")
    args = parser.parse_args()
    loops = {"dm_env": dm_env_loop, "gymnasium": gym_loop, "torchrl": torchrl_loop}
    print(f"{'task':24} {'api':10} {'steps/s':>10} {'x raw':>7}")
    for domain, task in TASKS:
        raw = raw_loop(domain, task, args.seconds)
        print(f"{domain + '/' + task:24} {'raw mj_step':10} {raw:10.0f} {1.0:7.3f}")
        for name, loop in loops.items():
            rate = loop(domain, task, args.seconds)
            print(f"{'':24} {name:10} {rate:10.0f} {rate / raw:7.3f}")
    print("steps are control steps (2 physics steps of 0.01 s each)")


if __name__ == "__main__":
    main()

"""Env steps per second of each API over the same task, against raw MuJoCo loops.

Part 1, per task: a raw `mujoco.mj_step` loop on the task's compiled model with the same
physics substeps per control step (holding the controls the task set in its first step), the
dm_control env (dm_env API), the Gymnasium env and the TorchRL env (DMControlWrapper), as
steps/s and ratios to the raw loop. Every loop applies one fixed action built from the task's
action spec (`_action`).

Part 2, per task with a batched implementation: the raw loop's physics steps/s, mujoco.batch
stepping 256 worlds without TorchRL, mjland.envs.batch.BatchedEnv at N = 1, 16, 64, 256 (frames/s
and physics steps/s) and DMControlWrapper's frames/s, with the ratios the batched env is
judged by: physics steps/s over the raw loop's, frames/s over DMControlWrapper's. Its last
row, "engine in BatchedEnv", is the rate of the batched env's own mujoco.batch calls inside its
loop at N = 256 (frames over the seconds in those calls): the env's ceiling on this machine,
since the engine runs slower between task logic than in mujoco.batch's tight loop.

Part 3, the intercept tasks (one action is a second of flight: 100 physics steps, each with
the pursuer's rotor controller in the task logic): actions/s of the batched env at N = 64,
rendering included for depth, beside mujoco.batch stepping the same worlds without the logic,
each over at least 4 s whatever `--seconds` says.

Part 4 prints the throughput targets, each with its ratio (>= 1 meets it): one world
through dm_env and Gymnasium at >= 10k steps/s on ship_landing/vertical and rocket/discrete,
the batched env at N = 256 at >= 0.8x mujoco.batch's frames/s, frames/s that grow from
N = 64 to N = 256, and the intercept tasks at N = 64 at >= 1,000 actions/s (state) and
>= 300 (depth).

Everything is measured in this one run (these machines are noisy: compare ratios).

    python benchmarks/env_speed.py [--seconds 2] [--tasks ship_landing/vertical,...]

With `--backend warp` (the `gpu` extra) it measures the batched env on MuJoCo Warp instead,
per task and N (`--num-envs`, default 1024,4096,16384): Warp's own step2 + step1 loop on the
model (frames/s, no task logic), the batched env on Warp (BatchedEnv(backend="warp")), their
ratio (what the numpy task logic and its host-device copies cost), and mujoco.batch's frames/s
at the same N on this machine's CPU beside them. `--device` picks Warp's device (default: the
first GPU, else Warp's CPU device, where the script runs for its tests):

    python benchmarks/env_speed.py --backend warp --num-envs 1024,4096,16384 [--device cuda:0]
"""

from __future__ import annotations

import argparse
import time

import gymnasium
import mujoco
import mujoco.batch
import numpy as np
import torch
from torchrl.data import OneHot

import mjland
from mjland.envs import warp_batch
from mjland.envs.batch import BatchedEnv
from mjland.envs.gymnasium_env import gym_id

SINGLE_TARGET = 10_000  # (steps/s) one world through dm_env and Gymnasium
TASKS = (
    ("ship_landing", "vertical"),
    ("ship_landing", "full"),
    ("rocket", "discrete"),
    ("rocket", "gimbal"),
)
INTERCEPT_WORLDS = 64
INTERCEPT_TARGETS = {"intercept/state": 1_000, "intercept/depth": 300}  # (actions/s) at N = 64
# (s) the least the intercept part measures for: a batched step is 64 actions of a second of
# flight each, so one second holds only 4-6 steps, the first with resets (25 % low that way)
INTERCEPT_MIN_SECONDS = 4.0


def _rate(step, seconds: float, warmup: int = 50, block: int = 100) -> float:
    """Returns calls of step() per second over about `seconds` (after a short warm-up)."""
    for _ in range(warmup):
        step()
    count, start = 0, time.perf_counter()
    while (elapsed := time.perf_counter() - start) < seconds:
        for _ in range(block):
            step()
        count += block
    return count / elapsed


def _action(spec) -> np.ndarray:
    """Returns the fixed action the loops apply, built from the task's dm_env action spec.

    Discrete: action 3 (the rocket's main engine) where there is one, else 0. Continuous: the
    first component (throttle or collective) at -0.5, the others centred.
    """
    if hasattr(spec, "num_values"):
        return np.array(3 if spec.num_values > 3 else 0, dtype=spec.dtype)
    action = np.zeros(spec.shape, dtype=spec.dtype)
    action.flat[0] = -0.5
    return action


def _stepped_env(domain: str, task: str):
    """Returns the task's dm_control env after a reset and one step of `_action`: its ctrl is
    what the task itself commands for that action (the raw loops then hold it)."""
    env = mjland.load(domain, task, {"random": 0})
    env.reset()
    env.step(_action(env.action_spec()))
    return env


def raw_loop(domain: str, task: str, seconds: float) -> float:
    env = _stepped_env(domain, task)
    model, data = env.physics.model.ptr, env.physics.data.ptr
    substeps = round(env.control_timestep() / model.opt.timestep)
    return _rate(lambda: mujoco.mj_step(model, data, substeps), seconds)


def dm_env_loop(domain: str, task: str, seconds: float) -> float:
    env = mjland.load(domain, task, {"random": 0}, {"time_limit": 1e9})
    env.reset()
    action = _action(env.action_spec())
    return _rate(lambda: env.step(action), seconds)


def gym_loop(domain: str, task: str, seconds: float) -> float:
    env = gymnasium.make(gym_id(domain, task), time_limit=1e9)
    env.reset(seed=0)
    action = _action(mjland.load(domain, task).action_spec()).astype(env.action_space.dtype)

    def step() -> None:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()

    return _rate(step, seconds)


def torchrl_loop(domain: str, task: str, seconds: float) -> float:
    env = mjland.make_torchrl(domain, task, seed=0, environment_kwargs={"time_limit": 1e9})
    tensordict = env.reset()
    action = torch.as_tensor(_action(mjland.load(domain, task).action_spec()))
    if isinstance(env.action_spec, OneHot):
        action = torch.nn.functional.one_hot(action, env.action_spec.shape[-1])
    action = action.to(env.action_spec.dtype)
    tensordict["action"] = action
    state = {"tensordict": tensordict}

    def step() -> None:
        _, state["tensordict"] = env.step_and_maybe_reset(state["tensordict"])
        state["tensordict"]["action"] = action

    return _rate(step, seconds)


def batch_raw_loop(domain: str, task: str, num_worlds: int, seconds: float) -> float:
    """Returns physics steps/s of mujoco.batch stepping the task's model, no task logic."""
    env = _stepped_env(domain, task)
    model = mujoco.MjModel.__copy__(env.physics.model.ptr)
    batch = mujoco.batch.Batch(model, nsim=num_worlds, persistent=True)
    for name in ("qpos", "qvel", "act", "ctrl"):
        batch.bind(name)[:] = getattr(env.physics.data, name)
    substeps = round(env.control_timestep() / model.opt.timestep)
    return num_worlds * substeps * _rate(lambda: batch.step(nstep=substeps), seconds)


def batched_env_loop(domain: str, task: str, num_worlds: int, seconds: float) -> float:
    """Returns frames/s (control steps of all worlds) of the batched TorchRL env."""
    return _batched_rate(BatchedEnv(domain, task, num_worlds, seed=0), num_worlds, seconds / 2)


def engine_in_batched_env(domain: str, task: str, num_worlds: int, seconds: float) -> float:
    """Returns the frames/s of the batched env's own engine calls inside its loop: the frames
    it ran over the seconds spent in mujoco.batch's step (timed around each call). Without
    task logic and TorchRL, and with the engine as fast as it is in that loop, the env would
    reach this rate: its ceiling here."""
    frame = _holding_one_action(BatchedEnv(domain, task, num_worlds, seed=0))
    timed = {"seconds": 0.0}
    step = mujoco.batch.Batch.step

    def timed_step(batch, *args, **kwargs):
        start = time.perf_counter()
        try:
            return step(batch, *args, **kwargs)
        finally:
            timed["seconds"] += time.perf_counter() - start

    for _ in range(50):
        frame()
    mujoco.batch.Batch.step = timed_step
    try:
        count, start = 0, time.perf_counter()
        while time.perf_counter() - start < seconds / 2:
            frame()
            count += 1
    finally:
        mujoco.batch.Batch.step = step
    return num_worlds * count / timed["seconds"]


def _holding_one_action(env: BatchedEnv):
    """Returns a function that steps `env` (reset here) one frame with one random action,
    resetting the worlds whose episodes end."""
    state = {"tensordict": env.reset()}
    action = env.action_spec.rand()

    def step() -> None:
        state["tensordict"]["action"] = action
        _, state["tensordict"] = env.step_and_maybe_reset(state["tensordict"])

    return step


def _batched_rate(env: BatchedEnv, num_worlds: int, seconds: float, slow: bool = False) -> float:
    """Returns frames/s of `env` holding one random action; `slow` (Warp, or a second of flight
    per action) measures in short blocks."""
    step = _holding_one_action(env)
    slow = slow or env.core.backend == "warp"
    return num_worlds * _rate(step, seconds, warmup=3 if slow else 50, block=1 if slow else 100)


def batched_part(seconds: float, results: dict, selected: list) -> None:
    if not selected:
        return
    print()
    print(f"{'task':24} {'loop':22} {'frames/s':>10} {'physics/s':>10} {'x raw':>7} {'x dmc':>7}")
    for domain, task in selected:
        env = mjland.load(domain, task)
        substeps = round(env.control_timestep() / env.physics.model.opt.timestep)
        raw = raw_loop(domain, task, seconds) * substeps  # physics steps/s
        wrapper = torchrl_loop(domain, task, seconds)  # frames/s
        rows = [
            ("raw mj_step", raw / substeps),
            ("DMControlWrapper", wrapper),
            ("mujoco.batch N=256", batch_raw_loop(domain, task, 256, seconds) / substeps),
        ]
        rows += [
            (f"BatchedEnv N={n}", batched_env_loop(domain, task, n, seconds))
            for n in (1, 16, 64, 256)
        ]
        rows.append(("engine in BatchedEnv", engine_in_batched_env(domain, task, 256, seconds)))
        for i, (name, frames) in enumerate(rows):
            label = f"{domain}/{task}" if i == 0 else ""
            physics = frames * substeps
            print(
                f"{label:24} {name:22} {frames:10.0f} {physics:10.0f} "
                f"{physics / raw:7.3f} {frames / wrapper:7.2f}"
            )
        results[f"{domain}/{task}"].update(dict(rows))


def intercept_part(seconds: float, results: dict, selected: list) -> None:
    if not selected:
        return
    print()
    print(f"{'task':24} {'loop':26} {'actions/s':>10} {'x engine':>9}")
    n, seconds = INTERCEPT_WORLDS, max(seconds, INTERCEPT_MIN_SECONDS)
    for name in selected:
        domain, task = name.split("/")
        env = BatchedEnv(domain, task, n, seed=0)
        try:
            engine = batch_raw_loop(domain, task, n, seconds) / env.core.substeps
            actions = _batched_rate(env, n, seconds, slow=True)
        finally:
            env.close()
        print(f"{name:24} {f'mujoco.batch N={n}':26} {engine:10.0f} {1.0:9.2f}")
        print(f"{'':24} {f'BatchedEnv N={n}':26} {actions:10.0f} {actions / engine:9.2f}")
        results[name] = {"intercept": actions}


def print_targets(results: dict) -> None:
    """Prints each throughput target with its ratio (>= 1 meets it), from this run's figures."""
    print()
    print(f"{'target':70} {'measured':>10} {'ratio':>7}")
    rows = []
    for name in ("ship_landing/vertical", "rocket/discrete"):
        for api in ("dm_env", "gymnasium"):
            rate = results.get(name, {}).get(api)
            if rate is not None:
                rows.append(
                    (f"{name} {api} >= {SINGLE_TARGET} steps/s", rate, rate / SINGLE_TARGET)
                )
    for name, figures in results.items():
        if "BatchedEnv N=256" not in figures:
            continue
        engine, batched = figures["mujoco.batch N=256"], figures["BatchedEnv N=256"]
        rows.append(
            (f"{name} BatchedEnv N=256 >= 0.8 x mujoco.batch", batched, batched / engine / 0.8)
        )
        growth = figures["BatchedEnv N=256"] / figures["BatchedEnv N=64"]
        rows.append((f"{name} BatchedEnv frames/s grow from N=64 to N=256 (x)", growth, growth))
    for name, target in INTERCEPT_TARGETS.items():
        rate = results.get(name, {}).get("intercept")
        if rate is not None:
            label = f"{name} BatchedEnv N={INTERCEPT_WORLDS} >= {target} actions/s"
            rows.append((label, rate, rate / target))
    for label, measured, ratio in rows:
        mark = "" if ratio >= 1.0 else "  (not met)"
        print(f"{label:70} {measured:10.2f} {ratio:7.2f}{mark}")


def warp_raw_loop(domain: str, task: str, num_worlds: int, seconds: float, device: str) -> float:
    """Returns frames/s of MuJoCo Warp stepping the task's model alone (step2 then step1, the
    task's substeps per frame), synchronised after each frame."""
    wp, mjw = warp_batch.import_warp()
    env = _stepped_env(domain, task)
    model = env.physics.model.ptr
    substeps = round(env.control_timestep() / model.opt.timestep)
    warp_model, warp_data = warp_batch.put_worlds(model, num_worlds, device)
    with wp.ScopedDevice(device):

        def step() -> None:
            for _ in range(substeps):
                mjw.step2(warp_model, warp_data)
                mjw.step1(warp_model, warp_data)
            wp.synchronize()

        return num_worlds * _rate(step, seconds, warmup=3, block=1)


def warp_part(selected: list, sizes: list[int], seconds: float, device: str | None) -> None:
    wp, _ = warp_batch.import_warp()
    device = device or ("cuda:0" if wp.get_cuda_device_count() else "cpu")
    print(f"MuJoCo Warp on {device}")
    print(f"{'task':24} {'loop':26} {'frames/s':>10} {'x warp step':>12} {'x mujoco.batch':>15}")
    for domain, task in selected:
        for n in sizes:
            raw = warp_raw_loop(domain, task, n, seconds, device)
            # the env's device is Warp's: its worlds there, its tensors beside them
            env = BatchedEnv(domain, task, n, seed=0, device=device, backend="warp")
            batched = _batched_rate(env, n, seconds)
            engine = batch_raw_loop(domain, task, n, seconds) / env.core.substeps
            label = f"{domain}/{task}"
            print(
                f"{label:24} {f'warp step N={n}':26} {raw:10.0f} {1.0:12.2f} {raw / engine:15.2f}"
            )
            print(
                f"{'':24} {f'BatchedEnv warp N={n}':26} {batched:10.0f} {batched / raw:12.2f} "
                f"{batched / engine:15.2f}"
            )
            print(f"{'':24} {f'mujoco.batch N={n} (CPU)':26} {engine:10.0f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=2.0, help="time per measurement")
    parser.add_argument("--tasks", default=None, help="comma-separated DOMAIN/TASK (default: all)")
    parser.add_argument("--backend", choices=("mujoco", "warp"), default="mujoco")
    parser.add_argument("--num-envs", default="1024,4096,16384", help="--backend warp: worlds")
    parser.add_argument("--device", default=None, help="--backend warp: Warp's device")
    args = parser.parse_args()
    selected, intercept = list(TASKS), list(INTERCEPT_TARGETS)
    if args.tasks:
        names = args.tasks.split(",")
        selected = [tuple(n.split("/")) for n in names if n not in INTERCEPT_TARGETS]
        intercept = [n for n in names if n in INTERCEPT_TARGETS]
    if args.backend == "warp":
        sizes = [int(n) for n in args.num_envs.split(",")]
        warp_part(selected, sizes, args.seconds, args.device)
        return
    loops = {"dm_env": dm_env_loop, "gymnasium": gym_loop, "torchrl": torchrl_loop}
    results: dict[str, dict[str, float]] = {f"{d}/{t}": {} for d, t in selected}
    print(f"{'task':24} {'api':10} {'steps/s':>10} {'x raw':>7}")
    for domain, task in selected:
        raw = raw_loop(domain, task, args.seconds)
        print(f"{domain + '/' + task:24} {'raw mj_step':10} {raw:10.0f} {1.0:7.3f}")
        for name, loop in loops.items():
            rate = loop(domain, task, args.seconds)
            results[f"{domain}/{task}"][name] = rate
            print(f"{'':24} {name:10} {rate:10.0f} {rate / raw:7.3f}")
    if selected:
        print("steps are control steps (2 physics steps of 0.01 s each)")
    batched_part(args.seconds, results, selected)
    intercept_part(args.seconds, results, intercept)
    print_targets(results)


if __name__ == "__main__":
    main()

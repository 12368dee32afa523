"""Inference latency of every shipped policy: the checkpoint in torch, TorchScript and ONNX Runtime.

    python benchmarks/export_latency.py [--calls 2000] [--episodes 2]

Each shipped policy (train/pretrained/*.safetensors) is exported to ONNX and TorchScript
(`mjland.policies.export`); all three then act on the same real observations, recorded from
`--episodes` of the card's episodes, with one thread and batch 1: the figure someone planning
an embedded deployment starts from. Timed per call, after 50 calls of warm-up, the three
taking turns of 100 calls so a change in the machine's load falls on all alike:

- `policy`: the whole `act(observation)` of the policy object the evaluation runs (flattening
  the observation dict, the network, the action mapping): what `mjland eval` pays per action;
- `graph`: the exported graph alone on a flat float32 array (onnxruntime's `run`, the
  TorchScript module's call): what a deployment that builds the array itself pays.

Also printed: the largest difference between an exported file's action and the checkpoint's
on those observations (float32 graphs; the checkpoint maps its float32 net output in
float64). Needs the extra: pip install 'mjland[export]'. Numbers depend on the machine and
its load; nothing is asserted.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from mjland import policies, tasks
from mjland.evaluation.protocol import one_torch_thread, run_episode
from mjland.policies import export
from mjland.train import release

_WARMUP = 50  # calls before timing
_ROUND = 100  # calls per turn


class _Recording:
    """A policy that acts as another one and keeps a copy of every observation it is given."""

    def __init__(self, policy: policies.Policy) -> None:
        self.policy, self.seen = policy, []

    def reset(self, env: object, seed: int | None) -> None:
        self.policy.reset(env, seed)

    def __call__(self, observation: dict) -> np.ndarray:
        self.seen.append({k: np.array(v) for k, v in observation.items()})
        return self.policy(observation)


def observations(task: str, policy: policies.CheckpointPolicy, seed: int, episodes: int) -> list:
    """Returns the observations the policy meets on the first card episodes."""
    domain, name = tasks.split_name(task)
    recording = _Recording(policy)
    env = tasks.load(domain, name, {"random": seed})
    try:
        for episode in range(episodes):
            run_episode(env, recording, seed + episode)
    finally:
        env.close()
    return recording.seen


def timed(calls: dict[str, object], inputs: dict[str, list], total: int) -> dict[str, float]:
    """Returns microseconds per call of each callable on its inputs, in turns."""
    for name, call in calls.items():
        for i in range(_WARMUP):
            call(inputs[name][i % len(inputs[name])])
    spent = dict.fromkeys(calls, 0.0)
    done = 0
    while done < total:
        for name, call in calls.items():
            started = time.perf_counter()
            for i in range(done, done + _ROUND):
                call(inputs[name][i % len(inputs[name])])
            spent[name] += time.perf_counter() - started
        done += _ROUND
    return {name: 1e6 * seconds / done for name, seconds in spent.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--calls", type=int, default=2000, help="timed calls per runtime")
    parser.add_argument("--episodes", type=int, default=2, help="card episodes to record")
    args = parser.parse_args()
    rows = []
    with one_torch_thread(), tempfile.TemporaryDirectory() as folder:
        for card_path in sorted(release.PRETRAINED.glob("*.json")):
            card = json.loads(card_path.read_text())
            task, spec = card["task"], release.policy_spec(card.get("variant"))
            checkpoint = policies.resolve(spec, task)
            seen = observations(task, checkpoint, card["evaluation"]["seed"], args.episodes)
            exported = {}
            for fmt, suffix in export.FORMATS.items():
                out = Path(folder) / f"{card_path.stem}{suffix}"
                export.export(policies.checkpoint_path(spec, task), out, fmt, task)
                exported[fmt] = policies.resolve(str(out), task)
            flat = [exported["onnx"].flatten(o)[None] for o in seen]
            largest = {
                fmt: max(
                    float(np.max(np.abs(np.asarray(p.act(o), float) - checkpoint.act(o))))
                    for o in seen
                )
                for fmt, p in exported.items()
            }
            calls = {
                "torch policy": checkpoint.act,
                "torchscript policy": exported["torchscript"].act,
                "onnx policy": exported["onnx"].act,
                "torchscript graph": exported["torchscript"].graph,
                "onnx graph": exported["onnx"].graph,
            }
            inputs = {name: (flat if name.endswith("graph") else seen) for name in calls}
            with torch.no_grad():
                micros = timed(calls, inputs, args.calls)
            rows.append((card_path.stem, len(seen), micros, largest))
            print(f"{card_path.stem}: done", flush=True)
    print(
        "\n| policy | torch policy us | TorchScript policy us | ONNX Runtime policy us "
        "| TorchScript graph us | ONNX Runtime graph us | largest action difference "
        "(TorchScript / ONNX) |"
    )
    print("|---|---|---|---|---|---|---|")
    for stem, count, micros, largest in rows:
        print(
            f"| {stem} | {micros['torch policy']:.0f} | {micros['torchscript policy']:.0f} | "
            f"{micros['onnx policy']:.0f} | {micros['torchscript graph']:.0f} | "
            f"{micros['onnx graph']:.0f} | {largest['torchscript']:.1e} / "
            f"{largest['onnx']:.1e} ({count} observations) |"
        )
    print(
        f"\nbatch 1, one thread, {args.calls} timed calls each; ratios to the torch policy: "
        + ", ".join(
            f"{stem} ONNX {m['torch policy'] / m['onnx policy']:.1f}x" for stem, _, m, _ in rows
        )
    )


if __name__ == "__main__":
    main()

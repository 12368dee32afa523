"""Golden rollouts: every task's trajectories stay bit-for-bit what they were when recorded.

Each rollout steps a task (its baseline, or seeded random actions; the dm_control path, or N
worlds of the batched env) across episode ends, and keeps a digest of every step's
observations, reward, discount or done flags and outcome. A refactor that changes one bit of
one step of one task fails here, naming the task, the rollout and the first step that differs.

    python tests/test_golden.py --record     # a change of behaviour: this CPU kind's record,
                                             # the other kinds' removed (no longer true)
    python tests/test_golden.py --add-kind   # the same behaviour on a CPU kind not yet recorded

Digests are of the exact float bytes, so they hold for one mujoco version on one kind of CPU.
numpy picks its float64 kernels (cos, sin, exp, sums) by the CPU's SIMD level at import, and
the AVX-512 kernels (X86_V4) round differently from the AVX2 ones (X86_V3); OpenBLAS, under
numpy's matrix products, picks its kernels by CPU model, and runs its AVX2 ones on an AVX-512
CPU it does not know (an AMD Zen 5). So each pair of levels has its own record,
tests/golden/<cpu_kind()>.json. On a CPU kind with no record, or under another
mujoco version, the test skips with a message. Add a kind only from a commit that passes on a
recorded kind, so that every record holds one behaviour. Rendered images (intercept) are
digested apart from the rest, and compared only where the OpenGL renderer is the one they were
recorded with.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import platform
import sys
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pytest
import threadpoolctl
import torch
from dm_env import specs
from numpy.lib import introspect

import mjland
from mjland import policies

GOLDEN_DIR = Path(__file__).resolve().parent / "golden"
_IMAGE_KEYS = ("depth", "rgb")
_SHORT_STEPS = 700  # control steps of a 0.02 s task's rollout (baselines land within it)
_LONG_STEPS = 24  # actions of a 1 s task's rollout (intercept: 100 physics steps each)
_BATCH_WORLDS = 3
_SEEDS = (0, 1)

# Variants beyond the defaults: the kwargs whose code paths the defaults leave out.
VARIANTS: dict[str, list[dict[str, Any]]] = {
    "ship_landing/vertical": [{"reward": "sparse", "sea_state": 5}, {"reward": "scaled"}],
    "ship_landing/full": [
        {"sea_state": 5, "wind": 4.0},
        {"gusts": False, "gamma": "dnv"},
        {"airwake": False, "wind": 5.0},
    ],
    "rocket/discrete": [{"mass_scale": 2.0, "pad_speed": 0.0, "reward": "plain"}],
    "rocket/gimbal": [{"thrust_scale": 0.8, "init_noise": 0.2, "wind": 1.5}],
    "rocket/gimbal_3d": [{"wind": [1.0, -2.0]}],
    "intercept/state": [{"target": "evade"}, {"target": "waypoints", "spawn": "teleport"}],
    "intercept/depth": [
        {"miss_rate": 0.3, "box_jitter": 0.2, "obstacles": 4},
        {"false_detection_rate": 0.3, "detector_latency_steps": 1},
    ],
    "intercept/depth_wide": [{"rgb": True, "target_distance": 10.0}],
    "intercept/random_heading": [{"target": "waypoints"}],
}


def _steps(env: Any) -> int:
    return _SHORT_STEPS if env.control_timestep() <= 0.1 else _LONG_STEPS


def _random_actions(spec: Any, seed: int, shape: tuple[int, ...] = ()) -> Any:
    random = np.random.RandomState(1000 + seed)
    while True:
        if isinstance(spec, specs.DiscreteArray):
            yield random.randint(spec.num_values, size=shape).astype(spec.dtype)
        else:
            size = (*shape, *spec.shape)
            yield random.uniform(spec.minimum, spec.maximum, size).astype(spec.dtype)


class _Digest:
    """Per-step digests of arrays and outcomes, images apart."""

    def __init__(self) -> None:
        self.steps: list[str] = []
        self.images: list[str] = []

    def add(self, observation: dict, **values: Any) -> None:
        main, image = hashlib.sha256(), hashlib.sha256()
        for key in sorted(observation):
            array = np.ascontiguousarray(observation[key])
            target = image if key in _IMAGE_KEYS else main
            target.update(key.encode())
            target.update(str(array.dtype).encode())
            target.update(array.tobytes())
        main.update(json.dumps(values, sort_keys=True, default=_jsonable).encode())
        self.steps.append(main.hexdigest()[:12])
        self.images.append(image.hexdigest()[:12])

    def result(self) -> dict[str, Any]:
        out: dict[str, Any] = {"steps": self.steps}
        if any(key != self.images[0] for key in self.images):
            out["images"] = self.images
        return out


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(type(value))


def _outcome_values(outcome: dict) -> dict:
    """Returns an outcome dict with exact float text (repr), for the digest."""
    values = {"success": bool(outcome["success"]), "reason": outcome["reason"]}
    for key, value in outcome.items():
        if key not in values:
            values[key] = None if value is None else repr(float(value))
    return values


def dm_rollout(name: str, policy: str, seed: int, kwargs: dict | None = None) -> dict:
    """Returns the digests of a dm_control rollout: the baseline ('baseline') or random actions."""
    domain, task = name.split("/")
    env = mjland.load(domain, task, {**(kwargs or {}), "random": seed})
    steps = _steps(env)
    digest = _Digest()
    if policy == "baseline":
        actor = _baseline(name)
    else:
        actions = _random_actions(env.action_spec(), seed)
        actor = None
    time_step = env.reset()
    if actor is not None:
        actor.reset(env, seed)
    digest.add(time_step.observation, first=True)
    episode = 0
    for _ in range(steps):
        action = actor(time_step.observation) if actor is not None else next(actions)
        time_step = env.step(action)
        values: dict[str, Any] = {
            "reward": repr(float(time_step.reward)),
            "discount": repr(float(time_step.discount)),
            "last": bool(time_step.last()),
        }
        if time_step.last():
            values["outcome"] = _outcome_values(env.task.outcome(env.physics))
        digest.add(time_step.observation, **values)
        if time_step.last():
            episode += 1
            time_step = env.reset()
            if actor is not None:
                actor.reset(env, seed + 100 * episode)
            digest.add(time_step.observation, first=True)
    env.physics.free()
    return digest.result()


def batch_rollout(name: str, seed: int, kwargs: dict | None = None) -> list[dict]:
    """Returns each world's digests over a batched env of N worlds under random actions."""
    domain, task = name.split("/")
    env = mjland.make_torchrl(domain, task, seed=seed, num_envs=_BATCH_WORLDS, task_kwargs=kwargs)
    single = mjland.load(domain, task, kwargs)
    spec, steps = single.action_spec(), _steps(single)
    keys = list(single.observation_spec())
    single.physics.free()
    outcome_keys = sorted(set(env.observation_spec.keys()) - set(keys))
    actions = _random_actions(spec, seed, (_BATCH_WORLDS,))
    digests = [_Digest() for _ in range(_BATCH_WORLDS)]
    tensordict = env.reset()
    for i, digest in enumerate(digests):
        digest.add({k: tensordict[k][i].numpy() for k in keys}, first=True)
    for _ in range(steps):
        action = torch.as_tensor(next(actions))
        if isinstance(spec, specs.DiscreteArray):
            action = torch.nn.functional.one_hot(action, spec.num_values)
        tensordict["action"] = action
        tensordict, next_tensordict = env.step_and_maybe_reset(tensordict)
        out = tensordict["next"]
        for i, digest in enumerate(digests):
            done = bool(out["done"][i])
            values: dict[str, Any] = {
                "reward": repr(float(out["reward"][i])),
                "terminated": bool(out["terminated"][i]),
                "truncated": bool(out["truncated"][i]),
            }
            if done:
                values["outcome"] = {k: repr(float(out[k][i])) for k in sorted(outcome_keys)}
            digest.add({k: out[k][i].numpy() for k in keys}, **values)
            if done:
                digest.add({k: next_tensordict[k][i].numpy() for k in keys}, first=True)
        tensordict = next_tensordict
    env.close()
    return [digest.result() for digest in digests]


def _baseline(name: str) -> Any:
    for spec in ("pid", "scripted"):
        try:
            return policies.resolve(spec, name)
        except policies.PolicyError:
            continue
    raise AssertionError(f"{name} has no baseline")


def _cases() -> list[tuple[str, str, str, int, dict]]:
    """Returns (id, task, kind, seed, kwargs) of every golden rollout."""
    cases = []
    for domain, task in mjland.ALL_TASKS:
        name = f"{domain}/{task}"
        for seed in _SEEDS:
            cases.append((f"{name}|baseline|{seed}", name, "baseline", seed, {}))
            cases.append((f"{name}|random|{seed}", name, "random", seed, {}))
        cases.append((f"{name}|batch|0", name, "batch", 0, {}))
        for k, kwargs in enumerate(VARIANTS.get(name, [])):
            cases.append((f"{name}|random|variant{k}", name, "random", 3, kwargs))
            cases.append((f"{name}|batch|variant{k}", name, "batch", 3, kwargs))
    return cases


def _run(kind: str, name: str, seed: int, kwargs: dict) -> Any:
    if kind == "batch":
        return batch_rollout(name, seed, kwargs or None)
    return dm_rollout(name, kind, seed, kwargs or None)


def _renderer_name() -> str:
    """Returns the OpenGL renderer and version strings images are rendered with."""
    from OpenGL import GL

    from mjland import render

    renderer = render.Renderer(mujoco.MjModel.from_xml_string("<mujoco/>"), 8, 8)
    try:
        renderer._renderer._gl_context.make_current()  # mujoco exposes no GL query
        return " / ".join(GL.glGetString(name).decode() for name in (GL.GL_RENDERER, GL.GL_VERSION))
    finally:
        renderer.close()


# OpenBLAS's x86 kernel sets (its `architecture`, as threadpoolctl reports it) by SIMD level
_BLAS_LEVELS = {
    "haswell": "X86_V3",
    "zen": "X86_V3",
    "skylakex": "X86_V4",
    "cooperlake": "X86_V4",
    "sapphirerapids": "X86_V4",
}


def cpu_kind() -> str:
    """Returns the machine and the highest SIMD level numpy's float64 loops run at here, e.g.
    "x86_64-X86_V3" (numpy.lib.introspect: the target each dispatched loop uses now), with
    OpenBLAS's level after it where that differs, e.g. "x86_64-X86_V4-openblas_X86_V3"."""
    targets = {
        loop["current"].removeprefix("baseline(").removesuffix(")")
        for loops in introspect.opt_func_info(signature="float64").values()
        for loop in loops.values()
    }
    x86 = sorted(t for t in targets if t.startswith("X86_V"))  # X86_V2 < X86_V3 < X86_V4
    if any(t.startswith("AVX512") for t in targets):
        x86.append("X86_V4")
    level = x86[-1] if x86 else "+".join(sorted(targets))  # ASIMD, VSX, ... elsewhere
    kind = f"{platform.machine()}-{level}"
    blas = {  # OpenBLAS's level, once per loaded copy of it
        _BLAS_LEVELS.get(str(library.get("architecture")).lower())
        for library in threadpoolctl.threadpool_info()
        if library.get("internal_api") == "openblas"
    }
    for other in sorted(blas - {None, level}):
        kind += f"-openblas_{other}"
    return kind


def golden_path() -> Path:
    """Returns this CPU kind's golden record."""
    return GOLDEN_DIR / f"{cpu_kind()}.json"


def record(keep_other_kinds: bool = False) -> None:
    """Records every golden rollout into this CPU kind's tests/golden/<cpu>.json and, unless
    `keep_other_kinds`, removes the other kinds' records (a new behaviour makes them stale)."""
    rollouts = {}
    for case_id, name, kind, seed, kwargs in _cases():
        print(case_id, file=sys.stderr)
        rollouts[case_id] = _run(kind, name, seed, kwargs)
    GOLDEN_DIR.mkdir(exist_ok=True)
    payload = {
        "cpu": cpu_kind(),
        "mujoco": mujoco.__version__,
        "numpy": np.__version__,
        "renderer": _renderer_name(),
        "rollouts": rollouts,
    }
    golden_path().write_text(json.dumps(payload, indent=0, sort_keys=True) + "\n")
    for path in [] if keep_other_kinds else GOLDEN_DIR.glob("*.json"):
        if path != golden_path():
            path.unlink()
            print(f"removed {path.name}: record it again on such a machine", file=sys.stderr)


def _compare(recorded: dict, now: dict, case_id: str, images: bool) -> None:
    for kind in ("steps", "images") if images else ("steps",):
        old, new = recorded.get(kind, []), now.get(kind, [])
        first = next(
            (i for i, (a, b) in enumerate(zip(old, new, strict=False)) if a != b),
            None if len(old) == len(new) else min(len(old), len(new)),
        )
        assert first is None, f"{case_id}: {kind} differ from step {first} on"


CASES = _cases()


@pytest.fixture(scope="module")
def golden() -> dict:
    path = golden_path()
    if not path.exists():
        recorded = ", ".join(sorted(p.stem for p in GOLDEN_DIR.glob("*.json")))
        pytest.skip(
            f"no golden rollouts for this CPU kind ({cpu_kind()}; recorded: {recorded}): "
            "numpy's float64 kernels round by SIMD level. Record them (python "
            "tests/test_golden.py --add-kind) from a commit that passes on a recorded kind"
        )
    payload = json.loads(path.read_text())
    if payload["mujoco"] != mujoco.__version__:
        pytest.skip(
            f"golden rollouts were recorded with mujoco {payload['mujoco']}, this is "
            f"{mujoco.__version__}: re-record them (python tests/test_golden.py --record)"
        )
    payload["compare_images"] = payload["renderer"] == _renderer_name()
    return payload


@pytest.mark.parametrize(
    ("case_id", "name", "kind", "seed", "kwargs"), CASES, ids=[c[0] for c in CASES]
)
def test_rollout_matches_its_golden_record(golden, case_id, name, kind, seed, kwargs):
    assert case_id in golden["rollouts"], f"{case_id} was never recorded"
    recorded, now = golden["rollouts"][case_id], _run(kind, name, seed, kwargs)
    if kind == "batch":
        assert len(recorded) == len(now)
        for world, (a, b) in enumerate(zip(recorded, now, strict=True)):
            _compare(a, b, f"{case_id} world {world}", golden["compare_images"])
    else:
        _compare(recorded, now, case_id, golden["compare_images"])


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    choice = parser.add_mutually_exclusive_group(required=True)
    choice.add_argument("--record", action="store_true", help="a new behaviour: record it")
    choice.add_argument("--add-kind", action="store_true", help="record this CPU kind too")
    record(keep_other_kinds=parser.parse_args().add_kind)

"""The batched env on MuJoCo Warp (backend="warp"), on Warp's CPU device, against MuJoCo's C
engine: the same worlds, the same actions, every non-image task.

Warp computes in float32, the C engine in float64, so worlds agree within float32 rounding
grown over the steps, not bit for bit. The tolerance stated here: after 60 control steps (120
to 6000 physics steps) every observation element within 1e-3 of the C engine's (relative to
its size above 1), ship_landing/full within 0.1 (its gusts drive a fluid model whose float32
forces make the largest differences: 4e-2 m of clearance after 2 s), and the same episode
endings (reason and step) in every world. The tests skip without the `gpu` extra; the checks
of the backend's argument and of its missing-extra message run everywhere.
"""

from __future__ import annotations

import builtins
import importlib.util
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mjland import tasks
from mjland.envs.worlds import WorldBatch
from mjland.tasks import base

_HAS_WARP = all(importlib.util.find_spec(name) for name in ("warp", "mujoco_warp"))
needs_warp = pytest.mark.skipif(
    not _HAS_WARP, reason="MuJoCo Warp is not installed (pip install 'mjland[gpu]')"
)
# (task, control steps, tolerance, action): actions are fixed per task, one per world.
_CASES = [
    ("ship_landing/vertical", 60, 1e-3, None),
    ("ship_landing/full", 60, 0.1, None),
    ("rocket/discrete", 60, 1e-3, 0),  # no thrust: every world falls and crashes on the pad
    ("rocket/gimbal", 60, 1e-3, None),
    ("rocket/gimbal_3d", 60, 1e-3, None),
    ("intercept/state", 4, 1e-3, 2),
]
_WORLDS = 3


def test_the_equivalence_cases_cover_every_task_without_images():
    assert sorted(case[0] for case in _CASES) == sorted(tasks.vector_tasks())


def _actions(batch: WorldBatch, discrete: int | None) -> np.ndarray:
    spec = batch.action_spec
    if hasattr(spec, "num_values"):
        return np.full(batch.num_worlds, discrete, dtype=np.int64)
    return np.tile(np.linspace(-0.3, 0.3, spec.shape[0]), (batch.num_worlds, 1))


def test_an_unknown_backend_is_refused():
    with pytest.raises(tasks.TaskError, match="backend must be one of mujoco, warp"):
        WorldBatch("rocket", "gimbal", 2, backend="jax")


def test_warp_without_its_extra_says_how_to_install_it(monkeypatch):
    real_import = builtins.__import__

    def without_warp(name, *args, **kwargs):
        if name in ("warp", "mujoco_warp"):
            raise ImportError(f"No module named {name!r}")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", without_warp)
    with pytest.raises(tasks.TaskError, match=r"pip install 'mjland\[gpu\]'"):
        WorldBatch("rocket", "gimbal", 2, backend="warp")


@needs_warp
@pytest.mark.parametrize(("task", "steps", "tolerance", "discrete"), _CASES)
def test_warp_worlds_follow_the_c_engine(task, steps, tolerance, discrete):
    domain, name = tasks.split_name(task)
    engines = [WorldBatch(domain, name, _WORLDS, seed=3, backend=b) for b in ("mujoco", "warp")]
    ids = np.arange(_WORLDS)
    for batch in engines:
        batch.reset(ids)
    actions = _actions(engines[0], discrete)
    running = np.ones(_WORLDS, dtype=bool)
    for step in range(steps):
        results = [batch.step(actions) for batch in engines]
        observed = [batch.observation() for batch in engines]
        for key, reference in observed[0].items():
            rows = np.abs(observed[1][key] - reference) / np.maximum(np.abs(reference), 1.0)
            worst = rows.reshape(_WORLDS, -1)[running].max(initial=0.0)
            assert worst <= tolerance, f"{task} {key} step {step}: {worst:.2e} > {tolerance}"
        (_, c_ended, _), (_, w_ended, _) = results
        assert np.array_equal(c_ended, w_ended), f"{task} step {step}: {c_ended} vs {w_ended}"
        running &= ~c_ended
        if not running.any():
            break
    assert np.array_equal(engines[0].worlds.reason, engines[1].worlds.reason)
    # every world's bodies where the C engine has them, those whose episode ended (and so were
    # left out of the last steps) included
    for world in range(_WORLDS):
        reference = engines[0].world(world)[1].xpos.copy()
        poses = engines[1].world(world)[1].xpos
        worst = (np.abs(poses - reference) / np.maximum(np.abs(reference), 1.0)).max()
        assert worst <= tolerance, f"{task} world {world} body poses: {worst:.2e}"


@needs_warp
def test_a_world_left_out_of_the_steps_keeps_its_poses_and_contacts():
    """intercept/state, no command: world 0 of seed 0 hits an obstacle on its seventh action
    and is left out of the physics steps after it while the others fly on; Warp steps every
    world and puts world 0's state back, whose body poses and contacts must follow it."""
    engines = [WorldBatch("intercept", "state", 3, seed=0, backend=b) for b in ("mujoco", "warp")]
    for batch in engines:
        batch.reset(np.arange(3))
    for _ in range(9):
        results = [batch.step(np.zeros(3, dtype=np.int64)) for batch in engines]
    ended = [ended for _, ended, _ in results]
    assert ended[0].tolist() == ended[1].tolist() == [True, False, False]
    collision = base.REASON_INDEX["collision"]
    assert engines[0].worlds.reason[0] == engines[1].worlds.reason[0] == collision
    reference, poses = (batch.world(0)[1].xpos.copy() for batch in engines)
    assert np.abs(poses - reference).max() <= 1e-3
    assert engines[0].sim.ncon()[0] == engines[1].sim.ncon()[0]


@needs_warp
def test_the_benchmark_runs_on_the_warp_cpu_device():
    script = Path(__file__).resolve().parents[1] / "benchmarks" / "env_speed.py"
    result = subprocess.run(
        [
            sys.executable,
            str(script),
            "--backend",
            "warp",
            "--num-envs",
            "2,4",
            "--seconds",
            "0.2",
            "--tasks",
            "rocket/gimbal",
        ],
        capture_output=True,
        text=True,
        check=True,
    )
    assert "BatchedEnv warp N=4" in result.stdout, result.stdout

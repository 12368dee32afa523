"""Task fingerprints: what a task does, hashed, so results are compared only when they match.

A fingerprint changes when the task's behaviour changes and not when its code moves: it hashes
the compiled model (MuJoCo's binary model file) and a short deterministic rollout of the task
with its default kwargs (seed 0, seeded uniform actions): every vector observation, reward,
discount and the outcome at the end. Values enter as text with 10 significant digits, so a
change of behaviour shows while the last bits of a platform's libm do not. Of images only the
shape and dtype enter: their pixels also depend on the OpenGL driver that renders them.
"""

from __future__ import annotations

import hashlib
import json
from typing import Any

import mujoco
import numpy as np
from dm_env import specs

_ROLLOUT_SECONDS = 3.0  # (s) of simulated time, at most _ROLLOUT_STEPS control steps
_ROLLOUT_STEPS = 60
_SIGNIFICANT = 10  # (digits)


def _text(value: Any) -> str:
    array = np.asarray(value, dtype=float).ravel()
    return ",".join(np.format_float_scientific(v, precision=_SIGNIFICANT - 1) for v in array)


def _actions(spec: specs.Array) -> Any:
    random = np.random.RandomState(0)
    while True:
        if isinstance(spec, specs.DiscreteArray):
            yield np.array(random.randint(spec.num_values), dtype=spec.dtype)
        else:
            yield random.uniform(spec.minimum, spec.maximum, spec.shape).astype(spec.dtype)


def rollout_fingerprint(env: Any) -> str:
    """Returns 8 hex digits over an env's compiled model and a short seeded rollout of it.

    `env` is a freshly loaded dm_control environment seeded with random = 0; it is stepped
    and left as it is (the caller frees it).
    """
    digest = hashlib.sha256()
    model = env.physics.model.ptr
    buffer = np.zeros(mujoco.mj_sizeModel(model), np.uint8)
    mujoco.mj_saveModel(model, None, buffer)
    digest.update(buffer.tobytes())
    actions = _actions(env.action_spec())
    time_step = env.reset()
    steps = min(_ROLLOUT_STEPS, round(_ROLLOUT_SECONDS / env.control_timestep()))
    for step in range(steps + 1):
        for key, value in sorted(time_step.observation.items()):
            if np.ndim(value) < 2:
                digest.update(f"{key}={_text(value)};".encode())
            else:  # pixels depend on the GL driver too
                digest.update(f"{key}:{value.shape}:{value.dtype};".encode())
        if step > 0:
            digest.update(f"r={_text(time_step.reward)};d={_text(time_step.discount)};".encode())
        if time_step.last() or step == steps:
            outcome = {
                key: _text(value) if isinstance(value, float) else value
                for key, value in env.task.outcome(env.physics).items()
            }
            digest.update(json.dumps(outcome, sort_keys=True).encode())
            break
        time_step = env.step(next(actions))
    return digest.hexdigest()[:8]

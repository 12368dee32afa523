"""Fixtures shared by the test modules."""

from __future__ import annotations

import pytest

from mjland import policies, render
from mjland.train import envs


@pytest.fixture(scope="module")
def gl():
    """Skips a test that renders when no offscreen OpenGL backend exists."""
    try:
        render.select_backend()
    except render.RenderBackendError as error:
        pytest.skip(f"no offscreen OpenGL backend: {error}")


@pytest.fixture
def tiny_policy():
    """Returns a factory of untrained policies (a one-layer CNN per image, 8 hidden units,
    4 continuous actions) reading a task's observations, `frames` of each stacked."""

    def make(task: str, frames: int = 1) -> policies.NetworkPolicy:
        inputs = envs.network_inputs(task, None, frame_stack=frames)
        cnn = {"channels": [4], "kernels": [8], "strides": [8]}
        spec = {"inputs": inputs, "cnn": cnn, "hidden": [8], "outputs": 4}
        keys = [entry[0] for entry in inputs]
        action = {"kind": "continuous", "low": [-1.0] * 4, "high": [1.0] * 4}
        return policies.NetworkPolicy(
            policies.build_network(spec), keys, action, frame_stack=frames
        )

    return make

"""mjland: MuJoCo tasks for autonomous landing and interception, with TorchRL training.

    import mjland
    env = mjland.load("ship_landing", "vertical", task_kwargs={"random": 0, "sea_state": 4})
    td_env = mjland.make_torchrl("ship_landing", "vertical", seed=0)
    report = mjland.evaluate("ship_landing/vertical", "pid", episodes=100, seed=7)

Importing mjland registers the Gymnasium ids (`mjland/ShipLandingVertical-v0`, ...).
"""

from __future__ import annotations

from typing import Any

from mjland import render as _render

__version__ = "0.1.0"

# dm_control binds a GL backend when imported: name a headless one now (no context is created;
# a machine without any is fine until something renders, which then names the package).
_render.preselect_backend()

# The registry, adapters and evaluation import the tasks, which import mjland.waves: reached
# lazily so that `import mjland.waves` alone stays light and nothing imports in a circle.
_LAZY = {
    "ALL_TASKS": ("mjland.tasks", "ALL_TASKS"),
    "load": ("mjland.tasks", "load"),
    "make_torchrl": ("mjland.torchrl_env", "make_torchrl"),
    "evaluate": ("mjland.evaluate", "evaluate"),
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        module, attribute = _LAZY[name]
        return getattr(importlib.import_module(module), attribute)
    raise AttributeError(f"module 'mjland' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_LAZY])


from mjland import gym_env as _gym_env  # noqa: E402 - registers ids once the package is set up

_gym_env.register_all()

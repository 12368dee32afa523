"""mjland: MuJoCo tasks for autonomous landing and interception, with TorchRL training.

    import mjland
    env = mjland.load("ship_landing", "vertical", task_kwargs={"random": 0, "sea_state": 4})
    td_env = mjland.make_torchrl("ship_landing", "vertical", seed=0)
    report = mjland.evaluate("ship_landing/vertical", "pid", episodes=100, seed=7)

Importing mjland registers the Gymnasium ids (`mjland/ShipLandingVertical-v0`, ...). The
dm_control and Gymnasium sides need no torch: `make_torchrl` and `evaluate` load torch,
tensordict and TorchRL (about 5 s of imports on a laptop core) when first used, so that
`import mjland`, a Gymnasium user's process and `mjland --help` do not wait for them.
"""

# mjland.render comes first: it names the headless GL backend before mujoco or dm_control bind one.
from mjland import render  # noqa: F401, I001
import importlib
from typing import TYPE_CHECKING, Any

from mjland.envs import gymnasium_env as _gymnasium_env
from mjland.tasks import ALL_TASKS, load

if TYPE_CHECKING:
    from mjland.envs.torchrl_env import make_torchrl
    from mjland.evaluation import evaluate

__version__ = "0.1.0"
__all__ = ["ALL_TASKS", "evaluate", "load", "make_torchrl"]
# The torch-side entry points, each loaded from its module on first use (PEP 562).
_ON_FIRST_USE = {"make_torchrl": "mjland.envs.torchrl_env", "evaluate": "mjland.evaluation"}


def __getattr__(name: str) -> Any:
    if name not in _ON_FIRST_USE:
        raise AttributeError(f"module 'mjland' has no attribute {name!r}")
    value = getattr(importlib.import_module(_ON_FIRST_USE[name]), name)
    globals()[name] = value  # later lookups find it without coming here
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_ON_FIRST_USE})


_gymnasium_env.register_all()

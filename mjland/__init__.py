"""mjland: MuJoCo tasks for autonomous landing and interception, with TorchRL training.

    import mjland
    env = mjland.load("ship_landing", "vertical", task_kwargs={"random": 0, "sea_state": 4})
    td_env = mjland.make_torchrl("ship_landing", "vertical", seed=0)
    report = mjland.evaluate("ship_landing/vertical", "pid", episodes=100, seed=7)

Importing mjland registers the Gymnasium ids (`mjland/ShipLandingVertical-v0`, ...).
"""

# mjland.render comes first: it names the headless GL backend before mujoco or dm_control bind one.
from mjland import render  # noqa: F401, I001
from mjland.envs import gymnasium_env as _gymnasium_env
from mjland.envs.torchrl_env import make_torchrl
from mjland.evaluation import evaluate
from mjland.tasks import ALL_TASKS, load

__version__ = "0.1.0"
__all__ = ["ALL_TASKS", "evaluate", "load", "make_torchrl"]

_gymnasium_env.register_all()

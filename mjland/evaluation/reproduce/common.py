"""What the reproduction's paper modules share: the runs they declare and their context."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from mjland.evaluation.curves import History


@dataclasses.dataclass(frozen=True)
class Training:
    """A run a report needs: its label (the CSV's name), recipe and overrides; `committed`,
    where its committed log lies under train/results when not in the paper's own folder
    (a release's runs)."""

    label: str
    recipe: str
    overrides: tuple[str, ...] = ()
    committed: str | None = None


@dataclasses.dataclass
class Context:
    """What a paper's `build` works from."""

    mode: str
    folder: Path  # where figures go
    episodes: int
    seed: int
    curves: dict[str, History]  # training label -> its logged scalars (missing: not found)
    policies: dict[str, str]  # training label -> its policy file, for the runs trained here
    progress: bool = False
    figures: list[dict[str, str]] = dataclasses.field(default_factory=list)

    def figure(self, name: str, caption: str) -> Path:
        """Returns the path of a figure to draw, listed in the report with its caption."""
        self.figures.append({"file": name, "caption": caption})
        return self.folder / name


def success_text(report: Mapping[str, Any]) -> str:
    """Returns an evaluation report's success with its 95 % interval: "85 % [77 %, 91 %]"."""
    low, high = report["success_ci95"]
    return f"{report['success_rate']:.0%} [{low:.0%}, {high:.0%}]"


def quick_overrides(recipe_task: str) -> list[str]:
    """Returns the tiny-budget overrides `quick` trains with (seconds a run)."""
    overrides = [
        "collector.frames_per_batch=64",
        "collector.total_frames=128",
        "collector.init_random_frames=64",
        "optim.updates_per_batch=2",
        "replay_buffer.batch_size=16",
        "replay_buffer.size=1000",
        "eval.episodes=1",
        "eval.interval=0",
        "logger.checkpoint_interval=128",
        "env.num_envs=4",
    ]
    if recipe_task.startswith("ship_landing"):
        overrides.append("env.environment_kwargs={time_limit: 4.0, control_timestep: 0.1}")
    if recipe_task.startswith("intercept"):  # 10 one-second actions, not 200, an episode
        overrides.append("env.environment_kwargs={time_limit: 10.0}")
    return overrides

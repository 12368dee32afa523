"""A run's logs: TorchRL's CSV (and TensorBoard) loggers, the progress bar, learning curves."""

from __future__ import annotations

import importlib.util
import math
import sys
import time
from collections import deque
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from tensordict import TensorDictBase
from torchrl.record.loggers import CSVLogger
from tqdm import tqdm

from mjland.evaluation import plots
from mjland.sim.files import write_text
from mjland.train.config import Run

_RECENT_EPISODES = 100  # (episodes) the progress bar's success rate window


class RunLogger:
    """TorchRL's CSVLogger (and TensorboardLogger when installed), a tqdm progress bar on
    stderr, and the history the learning curve is drawn from."""

    def __init__(self, run: Run, total_frames: int) -> None:
        self.run = run
        self.loggers = [CSVLogger(exp_name="logs", log_dir=str(run.dir))]
        if run.cfg.logger.tensorboard and _has_tensorboard():
            # TensorBoard is optional: its logger is imported only when it is installed.
            from torchrl.record.loggers import TensorboardLogger

            self.loggers.append(TensorboardLogger(exp_name="tensorboard", log_dir=str(run.dir)))
        self.history: dict[str, list[tuple[int, float]]] = read_history(run.dir / "logs")
        self.recent_success: deque[bool] = deque(maxlen=_RECENT_EPISODES)
        self.recent_return: deque[float] = deque(maxlen=_RECENT_EPISODES)
        self.updates = 0
        self._started: float | None = None
        self._frames_at_start = run.frames
        self._updates_at_start = 0
        self.bar = _progress_bar(total_frames, run.frames, run.name)

    def start(self) -> None:
        """Starts the rates (frames/s, updates/s) at the end of the next collected batch.

        The first batch starts the envs (and their renderers) and is left out of the rates.
        """
        self._started = None
        self.updates = 0

    def log(self, values: Mapping[str, float], frames: int) -> None:
        """Logs scalars at a frame count."""
        for name, value in values.items():
            value = float(value)
            if not math.isfinite(value):
                continue
            self.history.setdefault(name, []).append((frames, value))
            for logger in self.loggers:
                logger.log_scalar(name, value, step=frames)

    def episodes(self, batch: TensorDictBase) -> dict[str, float]:
        """Tracks the episodes a collected batch finished; returns their mean return and success.

        Returns come from the env's RewardSum (per world, so batches from several Ray workers
        do not mix); success from the `success` key at each episode's last step.
        """
        done = batch["next", "done"].reshape(-1)
        if not done.any():
            return {}
        returns = batch["next", "episode_reward"].reshape(-1)[done].tolist()
        success = batch["next", "success"].reshape(-1)[done].tolist()
        self.recent_return.extend(returns)
        self.recent_success.extend(bool(s) for s in success)
        return {
            "train/episode_return": float(np.mean(returns)),
            "train/success_rate": float(np.mean(success)),
            "train/episodes": float(len(returns)),
        }

    def progress(self, frames: int, delta: int, extra: Mapping[str, float] = ()) -> None:
        """Advances the progress bar: frames/s, updates/s and the recent success rate."""
        if self._started is None:
            self._started = time.perf_counter()
            self._frames_at_start, self._updates_at_start = frames, self.updates
        rates = self.rates(frames)
        postfix = {
            "frames/s": f"{rates['frames_per_s']:.0f}",
            "updates/s": f"{rates['updates_per_s']:.1f}",
        }
        if self.recent_success:
            postfix["success"] = f"{np.mean(self.recent_success):.0%}"
            postfix["return"] = f"{np.mean(self.recent_return):.3g}"
        postfix.update({k: f"{v:.3g}" for k, v in dict(extra).items()})
        self.bar.set_postfix(postfix, refresh=False)
        self.bar.update(delta)

    def rates(self, frames: int) -> dict[str, float]:
        """Returns frames/s and updates/s, from the end of the first batch on (0 before)."""
        if self._started is None:
            return {"frames_per_s": 0.0, "updates_per_s": 0.0}
        elapsed = max(time.perf_counter() - self._started, 1e-9)
        return {
            "frames_per_s": (frames - self._frames_at_start) / elapsed,
            "updates_per_s": (self.updates - self._updates_at_start) / elapsed,
        }

    def close(self) -> None:
        """Closes the progress bar and draws the learning curve."""
        self.bar.close()
        path = self.run.dir / "learning_curve.png"
        plot_curves({self.run.name: self.history}, RUN_PANELS, path, self.run.name)


def _has_tensorboard() -> bool:
    return importlib.util.find_spec("tensorboard") is not None


def _progress_bar(total: int, initial: int, name: str) -> Any:
    return tqdm(
        total=total,
        initial=initial,
        desc=name,
        unit="frame",
        unit_scale=True,
        file=sys.stderr,
        dynamic_ncols=True,
        mininterval=1.0,
        disable=None,
    )


def read_history(folder: Path) -> dict[str, list[tuple[int, float]]]:
    """Returns a run's logged scalars (CSVLogger's files under `folder`): name -> [(frames,
    value)], in the order they were logged (a resumed run's curve continues the old one)."""
    history: dict[str, list[tuple[int, float]]] = {}
    scalars = folder / "scalars"
    for path in sorted(scalars.rglob("*.csv")) if scalars.is_dir() else []:
        name = str(path.relative_to(scalars).with_suffix(""))
        rows = [line.split(",") for line in path.read_text().splitlines() if line]
        history[name] = [(int(float(step)), float(value)) for step, value in rows]
    return history


def truncate_logs(folder: Path, frames: int) -> None:
    """Drops the rows a run logged after `frames` (and a row a kill cut short) from its CSV
    logs, so a resumed run's logs go on from its checkpoint without repeated steps."""
    scalars = folder / "scalars"
    for path in sorted(scalars.rglob("*.csv")) if scalars.is_dir() else []:
        text = path.read_text()
        kept = [line for line in text.splitlines(keepends=True) if _row_step(line, frames)]
        if "".join(kept) != text:
            write_text(path, "".join(kept))


def _row_step(line: str, frames: int) -> bool:
    """Whether a CSV log line is a whole row logged at or before `frames`."""
    step, sep, value = line.rstrip("\n").partition(",")
    if not line.endswith("\n") or not sep:
        return False
    try:
        float(value)
        return int(float(step)) <= frames
    except ValueError:
        return False


RUN_PANELS = (
    ("eval/success_rate", "evaluation success rate (eval seeds)"),
    ("train/episode_return", "training episode return"),
    ("train/loss", "loss"),
)


def plot_curves(
    runs: Mapping[str, Mapping[str, list[tuple[int, float]]]],
    panels: Sequence[tuple[str, str]],
    path: Path,
    title: str,
) -> None:
    """Draws runs' scalars against frames into a PNG, one panel per (scalar, title)."""
    plots.learning_curves(runs, panels, path, title)

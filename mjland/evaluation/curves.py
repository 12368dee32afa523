"""Learning-curve tables: a run's logged scalars as one CSV, a `frames` column then one per
scalar, as cards (train/results/) and reproductions commit them.

    frames,eval/success_rate,train/episode_return
    25000,0.35,-1.2
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Mapping
from pathlib import Path

History = dict[str, list[tuple[int, float]]]  # scalar name -> [(frames, value), ...]


def scalars_table(history: Mapping[str, list[tuple[int, float]]]) -> str:
    """Returns a run's logged scalars as one CSV: a `frames` column, then one per scalar."""
    columns = {name: dict(points) for name, points in history.items()}
    frames = sorted({step for values in columns.values() for step in values})
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["frames", *columns])
    for step in frames:
        writer.writerow([step, *(_format(values.get(step)) for values in columns.values())])
    return out.getvalue()


def _format(value: float | None) -> str:
    return "" if value is None else f"{value:.6g}"


def read_scalars_table(path: str | os.PathLike) -> History:
    """Returns the history a scalars_table CSV holds (empty cells left out)."""
    rows = list(csv.reader(Path(path).read_text().splitlines()))
    if not rows or rows[0][:1] != ["frames"]:
        raise ValueError(f"{path} is not a scalars table (its first column is not frames)")
    names = rows[0][1:]
    history: History = {name: [] for name in names}
    for row in rows[1:]:
        step = int(float(row[0]))
        for name, cell in zip(names, row[1:], strict=False):
            if cell:
                history[name].append((step, float(cell)))
    return history


__all__ = ["History", "read_scalars_table", "scalars_table"]

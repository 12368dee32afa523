"""Ships trained runs as a task's pretrained policy: checkpoint, JSON card and training logs.

    python -m mjland.train.ship TASK RUN_DIR [RUN_DIR ...] [--episodes 100] [--seed 7]

Every run (one per training seed of the same recipe) is evaluated on the card's episodes
(`random = seed + i`, the task's default kwargs and control step, as `mjland eval TASK
--policy pretrained` runs them), and the task's baseline on the same episodes. Each run offers
its best_policy.safetensors (its best training-time evaluation, on the recipe's eval seeds)
or else its final policy; the run shipped is the one whose offered policy evaluated best
there, so the card's numbers are never picked on the episodes they report. Written:

    train/pretrained/<domain>_<task>.safetensors   the shipped run's policy.safetensors
    train/pretrained/<domain>_<task>.json          the card
    train/results/<domain>_<task>/<run>.csv        each run's logged scalars, one row per frame
    train/results/<domain>_<task>/learning_curve.png

The card records the recipe, frames, training seeds, wall-clock and machine, versions, task
hash, the evaluation of the shipped policy and of the baseline (success rate with its 95 %
Wilson interval, outcomes, the domain's metrics), every seed's success rate with their mean
and spread, the target (issue 8) and whether it was met, and each episode's success so a test
can replay a few episodes and compare.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from mjland.train import common

HERE = Path(__file__).resolve().parent
PRETRAINED = HERE / "pretrained"
RESULTS = HERE / "results"

# Targets of `mjland eval TASK --policy pretrained --episodes 100 --seed 7` (issue 8). A
# "faster_than_baseline" metric must have a lower mean than the baseline's on the same episodes.
TARGETS: dict[str, dict[str, Any]] = {
    "ship_landing/vertical": {"success_rate": 0.97, "faster_than_baseline": "time_to_land_s"},
    "ship_landing/full": {"success_rate": 0.85, "no_worse_than_baseline": True},
    "rocket/discrete": {"success_rate": 0.90},
    "rocket/gimbal": {"success_rate": 0.90},
    "intercept/state": {"success_rate": 0.95},
    "intercept/depth": {"success_rate": 0.85},
}


def _summary(report: Mapping[str, Any]) -> dict[str, Any]:
    """Returns the part of an evaluation report a card keeps (no per-episode rows)."""
    metrics = {
        name: {k: stats.get(k) for k in ("mean", "median", "p95", "count", "unit")}
        for name, stats in report["metrics"].items()
    }
    return {
        "policy": report["policy"],
        "success_rate": report["success_rate"],
        "success_ci95": report["success_ci95"],
        "outcomes": report["outcomes"],
        "metrics": metrics,
        "wall_s": round(report["wall_s"], 1),
    }


def _training_eval(run_dir: Path, metadata: Mapping[str, Any]) -> float:
    """Returns the training-time evaluation of the policy shipped from a run (-1 when none):
    the best policy's own record, else the run's last logged evaluation."""
    if "evaluation" in metadata:
        return float(metadata["evaluation"]["success_rate"])
    path = run_dir / "logs" / "scalars" / "eval" / "success_rate.csv"
    rows = (
        [line.split(",") for line in path.read_text().splitlines() if line]
        if path.is_file()
        else []
    )
    return float(rows[-1][1]) if rows else -1.0


def _wall_s(run_dir: Path) -> float:
    """Returns a whole run's training wall-clock: its final policy's record, else the folder's
    file times (recipe.yaml written at the start, policy.safetensors at the end; runs that were
    not resumed)."""
    from mjland import policies

    _, metadata = policies.load_checkpoint(run_dir / "policy.safetensors")
    if "wall_s" in metadata:
        return float(metadata["wall_s"])
    start = (run_dir / "recipe.yaml").stat().st_mtime
    return (run_dir / "policy.safetensors").stat().st_mtime - start


def scalars_table(run_dir: Path) -> str:
    """Returns a run's logged scalars as one CSV: a `frames` column, then one per scalar."""
    root = run_dir / "logs" / "scalars"
    columns: dict[str, dict[int, float]] = {}
    for path in sorted(root.rglob("*.csv")):
        name = str(path.relative_to(root).with_suffix(""))
        for line in path.read_text().splitlines():
            if line:
                step, value = line.split(",")
                columns.setdefault(name, {})[int(float(step))] = float(value)
    frames = sorted({step for values in columns.values() for step in values})
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["frames", *columns])
    for step in frames:
        writer.writerow([step, *(_fmt(values.get(step)) for values in columns.values())])
    return out.getvalue()


def _fmt(value: float | None) -> str:
    return "" if value is None else f"{value:.6g}"


def plot_runs(tables: Mapping[str, str], path: Path, title: str) -> None:
    """Draws every run's evaluation success rate and training return against frames."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt
    from matplotlib import ticker

    panels = [
        ("eval/success_rate", "evaluation success rate (eval seeds)"),
        ("train/success_rate", "training success rate"),
        ("train/episode_return", "training episode return"),
    ]
    figure, axes = plt.subplots(1, len(panels), figsize=(4.6 * len(panels), 3.4))
    for label, text in tables.items():
        rows = list(csv.DictReader(io.StringIO(text)))
        for axis, (name, _) in zip(axes, panels, strict=True):
            points = [(int(r["frames"]), float(r[name])) for r in rows if r.get(name)]
            if not points:
                continue
            steps, values = map(np.asarray, zip(*points, strict=True))
            if name.startswith("train/") and len(values) > 40:  # smooth the noisy batch means
                width = len(values) // 40
                values = np.convolve(values, np.ones(width) / width, mode="valid")
                steps = steps[width - 1 :]
            axis.plot(
                steps, values, linewidth=1.2, label=label, marker="o" if len(points) < 30 else None
            )
    for axis, (_, name) in zip(axes, panels, strict=True):
        axis.set(title=name, xlabel="frames")
        axis.xaxis.set_major_formatter(ticker.EngFormatter())
        axis.grid(alpha=0.3)
    axes[0].set_ylim(-0.02, 1.02)
    axes[1].set_ylim(-0.02, 1.02)
    axes[0].legend(fontsize=7)
    figure.suptitle(title)
    common.save_figure(figure, path)


def check_target(task: str, policy: Mapping[str, Any], baseline: Mapping[str, Any]) -> dict:
    """Returns the task's target and whether the evaluated policy meets it."""
    target = dict(TARGETS.get(task, {}))
    if not target:
        return {"target": None, "met": None}
    met = policy["success_rate"] >= target["success_rate"]
    metric = target.get("faster_than_baseline")
    if metric:
        ours = policy["metrics"].get(metric, {}).get("mean")
        theirs = baseline["metrics"].get(metric, {}).get("mean")
        met = met and ours is not None and theirs is not None and ours < theirs
    if target.get("no_worse_than_baseline"):
        met = met and policy["success_rate"] >= baseline["success_rate"]
    return {"target": target, "met": bool(met)}


def _evaluate_run(task: str, run_dir: Path, episodes: int, seed: int) -> dict[str, Any]:
    """Evaluates the policy a run offers (best_policy, else its final policy) on the episodes."""
    from mjland import evaluate, policies

    path = run_dir / "best_policy.safetensors"
    if not path.is_file():
        path = run_dir / "policy.safetensors"
    if not path.is_file():
        raise SystemExit(f"error: {run_dir} holds no policy.safetensors")
    _, metadata = policies.load_checkpoint(path)
    if metadata.get("task") != task:
        raise SystemExit(f"error: {run_dir} trained {metadata.get('task')!r}, not {task!r}")
    policy = policies.CheckpointPolicy(path, task)
    print(f"evaluating {run_dir} on {episodes} episodes from seed {seed} ...", file=sys.stderr)
    return {
        "dir": run_dir,
        "path": path,
        "metadata": metadata,
        "report": evaluate.evaluate(task, policy, episodes=episodes, seed=seed),
        "training_eval": _training_eval(run_dir, metadata),
    }


def _seed_rows(runs: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Returns every run's success on the card's episodes, with their mean and spread."""
    rates = np.array([run["report"]["success_rate"] for run in runs])
    return {
        "seeds": [
            {
                "seed": int(run["metadata"]["seed"]),
                "frames": int(run["metadata"]["frames"]),
                "trained_frames": int(run["metadata"]["recipe"]["collector"]["total_frames"]),
                "success_rate": run["report"]["success_rate"],
                "success_ci95": run["report"]["success_ci95"],
                "training_eval": run["training_eval"],
                "wall_clock_s": round(_wall_s(run["dir"]), 1),
                "wall_clock_to_policy_s": (
                    round(run["metadata"]["wall_s"], 1) if "wall_s" in run["metadata"] else None
                ),
            }
            for run in runs
        ],
        "seeds_success_mean": float(rates.mean()),
        "seeds_success_std": float(rates.std(ddof=1)) if len(rates) > 1 else 0.0,
    }


def ship(
    task: str,
    run_dirs: Sequence[Path],
    episodes: int = 100,
    seed: int = 7,
    note: str = "",
    compare: Sequence[Path] = (),
) -> dict[str, Any]:
    """Evaluates the runs and the baseline, writes the pretrained policy, card and logs.

    `compare`: runs of other recipes for the same task (e.g. the plain-DQN headline recipe
    beside a shipped DQfD one), evaluated on the same episodes and reported per recipe.
    """
    from mjland import evaluate, policies, tasks

    domain, name = tasks.split_name(task)
    runs = [_evaluate_run(task, Path(run_dir), episodes, seed) for run_dir in run_dirs]
    recipes = {run["metadata"]["recipe_name"] for run in runs}
    if len(recipes) != 1:
        raise SystemExit(f"error: the runs trained different recipes: {sorted(recipes)}")
    print("evaluating the baseline on the same episodes ...", file=sys.stderr)
    baseline = evaluate.evaluate(task, policies.resolve(_baseline_name(task), task), episodes, seed)
    chosen = max(runs, key=lambda run: run["training_eval"])  # first of equals
    shipped = chosen["metadata"]
    others = [_evaluate_run(task, Path(run_dir), episodes, seed) for run_dir in compare]
    policy_summary = {**_summary(chosen["report"]), "policy": "pretrained"}
    baseline_summary = _summary(baseline)
    card = {
        "task": task,
        "recipe": shipped["recipe_name"],
        "frames": int(shipped["frames"]),  # when the shipped policy was saved
        "trained_frames": int(shipped["recipe"]["collector"]["total_frames"]),
        "training_seeds": [int(run["metadata"]["seed"]) for run in runs],
        "shipped_seed": int(shipped["seed"]),
        "selection": "each run's best policy by its training-time evaluations (the recipe's "
        "eval seeds, not this card's episodes), and the run whose best was highest",
        "wall_clock_s": {
            str(run["metadata"]["seed"]): round(_wall_s(run["dir"]), 1) for run in runs
        },
        "machine": shipped.get("machine") or common.machine(),
        "versions": shipped["versions"],
        "task_hash": shipped["task_hash"],
        "task_hash_now": tasks.task_hash(domain, name),
        "control_timestep": shipped["policy"].get("control_timestep"),
        "recipe_config": shipped["recipe"],
        "evaluation": {
            "command": f"mjland eval {task} --policy pretrained --episodes {episodes} "
            f"--seed {seed}",
            "episodes": episodes,
            "seed": seed,
            "task_kwargs": {},
            "policy": policy_summary,
            "baseline": baseline_summary,
            **_seed_rows(runs),
            "other_recipes": {
                recipe: _seed_rows([r for r in others if r["metadata"]["recipe_name"] == recipe])
                for recipe in sorted({r["metadata"]["recipe_name"] for r in others})
            },
            "per_episode_success": "".join(
                "1" if row["success"] else "0" for row in chosen["report"]["per_episode"]
            ),
        },
        **check_target(task, policy_summary, baseline_summary),
        "note": note,
    }
    stem = task.replace("/", "_")
    PRETRAINED.mkdir(parents=True, exist_ok=True)
    tensors, metadata = policies.load_checkpoint(chosen["path"])
    metadata["card"] = {k: card[k] for k in ("recipe", "frames", "shipped_seed", "task_hash")}
    policies.save_checkpoint(PRETRAINED / f"{stem}.safetensors", tensors, metadata)
    policies.atomic_write_text(PRETRAINED / f"{stem}.json", json.dumps(card, indent=2) + "\n")
    folder = RESULTS / stem
    folder.mkdir(parents=True, exist_ok=True)
    tables = {}
    for run in [*runs, *others]:
        label = f"{run['metadata']['recipe_name']}-seed{run['metadata']['seed']}"
        tables[label] = scalars_table(run["dir"])
        policies.atomic_write_text(folder / f"{label}.csv", tables[label])
    plot_runs(tables, folder / "learning_curve.png", f"{task}: {card['recipe']}")
    return card


def _baseline_name(task: str) -> str:
    return "pid" if task.startswith("ship_landing/") else "scripted"


def describe(card: Mapping[str, Any]) -> str:
    """Returns the lines `ship` prints: the policy's and baseline's figures and the target."""
    evaluation = card["evaluation"]
    lines = [f"{card['task']}  recipe {card['recipe']}  frames {card['frames']}"]
    for key in ("policy", "baseline"):
        entry = evaluation[key]
        low, high = entry["success_ci95"]
        metrics = ", ".join(
            f"{name} {stats['mean']:.3g}"
            for name, stats in entry["metrics"].items()
            if stats.get("mean") is not None
        )
        lines.append(
            f"  {key:8s} success {entry['success_rate']:.0%} (CI {low:.1%}-{high:.1%}); {metrics}"
        )
    groups = {card["recipe"]: evaluation, **evaluation.get("other_recipes", {})}
    for recipe, group in groups.items():
        seeds = ", ".join(f"{s['seed']}: {s['success_rate']:.0%}" for s in group["seeds"])
        lines.append(
            f"  {recipe}: seeds {seeds}; mean {group['seeds_success_mean']:.1%}, "
            f"std {group['seeds_success_std']:.1%}"
        )
    lines.append(f"  target   {card['target']}  met: {card['met']}")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m mjland.train.ship", description=__doc__.split("\n")[0]
    )
    parser.add_argument("task", help="domain/task")
    parser.add_argument("runs", nargs="+", type=Path, help="run folders (one per training seed)")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--note", default="", help="what limits the result, for the card")
    parser.add_argument(
        "--compare", nargs="+", type=Path, default=[], help="runs of other recipes to report"
    )
    args = parser.parse_args(argv)
    card = ship(args.task, args.runs, args.episodes, args.seed, args.note, args.compare)
    print(describe(card))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

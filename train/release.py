"""Releases trained runs as a task's pretrained policy, and checks shipped cards still hold.

    python -m mjland.train.release TASK RUN_DIR [RUN_DIR ...] [--episodes 100] [--seed 7]
        [--variant robust]
    python -m mjland.train.release --check [TASK ...] [--update]
    python -m mjland.train.release --exports [TASK ...]

Release: every run (one per training seed of the same recipe) is evaluated on the card's
episodes (`random = seed + i`, the task's default kwargs and control step, as `mjland eval
TASK --policy pretrained` runs them), and the task's baseline on the same episodes. Each run
offers its best_policy.safetensors (its best training-time evaluation, on the recipe's eval
seeds) or else its final policy; the run shipped is the one whose offered policy evaluated
best there, so the card's numbers are never picked on the episodes they report. Written:

    train/pretrained/<domain>_<task>.safetensors   the shipped run's policy
    train/pretrained/<domain>_<task>.json          the card
    train/results/<domain>_<task>/<run>.csv        each run's logged scalars, one row per frame
    train/results/<domain>_<task>/learning_curve.png

A `--variant robust` release (runs trained on randomised dynamics and degraded sensing) is
shipped beside the task's own policy as `<domain>_<task>_robust.*` (`--policy
pretrained:robust`): its card evaluates it on the task's default episodes like any card, and
adds `robustness`, the success of it, of the task's own shipped policy and of the baseline on
the same episodes nominal and randomised (the suite's `randomised` condition). A later
release of the task's own policy re-evaluates that policy's row there.

The card records the recipe and the overrides its run used, frames, training seeds,
wall-clock and machine, versions, the task fingerprint, the evaluation of the shipped policy
and of the baseline (success rate with its 95 % Wilson interval, outcomes, the domain's
metrics), every seed's success rate with their mean and spread, the task's target (its
Variant declaration) and whether it was met, and each episode's success.

The card also records `exports`: the SHA-256 of the ONNX and TorchScript files `mjland export
pretrained --task TASK` writes (each made in a fresh process, as a user's command makes it:
torch.jit renames a class traced a second time in one process), so the file a user deploys can
be checked against the one that was judged (tests/test_export.py evaluates both). `--exports`
records them in existing cards without re-evaluating.

Check: re-evaluates each shipped policy and its baseline with the card's command and compares
every number with the card's; `--update` then writes today's fingerprint into the card (the
one field a change of code, not of behaviour, may move).
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from mjland import evaluation, policies, tasks
from mjland.evaluation.curves import scalars_table
from mjland.sim.files import write_text
from mjland.tasks.declarations import FIDELITY_CONDITIONS
from mjland.train import checkpoints
from mjland.train.config import field_docs, to_mapping
from mjland.train.logs import plot_curves, read_history
from mjland.train.run import RECIPES, load_recipe

HERE = Path(__file__).resolve().parent
PRETRAINED = HERE / "pretrained"
RESULTS = HERE / "results"
_IGNORED_IN_OVERRIDES = ("logger.dir",)  # where the run was written, not how it trained
# (-) relative spread of a metric between CPU kinds: the shipped cards' metrics reproduced on an
# AVX2 machine differ from the AVX-512 one's by up to 8e-6 (ship_landing_full's landing error:
# the float32 networks and numpy's float64 kernels round differently, and a flight carries
# those roundings to its touchdown), the PIDs' by about 1e-15
_METRIC_REL_TOL = 1e-4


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
    _, metadata = policies.load_checkpoint(run_dir / "policy.safetensors")
    if "wall_s" in metadata:
        return float(metadata["wall_s"])
    start = (run_dir / "recipe.yaml").stat().st_mtime
    return (run_dir / "policy.safetensors").stat().st_mtime - start


_CARD_PANELS = (
    ("eval/success_rate", "evaluation success rate (eval seeds)"),
    ("train/success_rate", "training success rate"),
    ("train/episode_return", "training episode return"),
)


def check_target(task: str, policy: Mapping[str, Any], baseline: Mapping[str, Any]) -> dict:
    """Returns the task's target (its Variant's) and whether the evaluated policy meets it.

    Besides the success rate: "of_baseline" maps metrics to the most their mean may be as a
    fraction of the baseline's mean on the same episodes; "p95_at_most" maps metrics to a
    bound on their 95th percentile.
    """
    target = dict(tasks.variant(*tasks.split_name(task)).target or {})
    if not target:
        return {"target": None, "met": None}

    def stat(report: Mapping[str, Any], metric: str, name: str) -> float:
        return report["metrics"].get(metric, {}).get(name, math.nan)  # NaN compares False

    met = policy["success_rate"] >= target["success_rate"]
    for metric, ratio in target.get("of_baseline", {}).items():
        met = met and stat(policy, metric, "mean") <= ratio * stat(baseline, metric, "mean")
    for metric, bound in target.get("p95_at_most", {}).items():
        met = met and stat(policy, metric, "p95") <= bound
    return {"target": target, "met": bool(met)}


def algorithm(config: Mapping[str, Any]) -> dict[str, Any]:
    """Returns a run config's algorithm by name (e.g. "Double DQN, n-step 3", "TD3") and
    whether it learned from demonstrations."""
    if config["algorithm"] in ("ppo", "sac"):  # no demonstrations, no variants
        return {"algorithm": config["algorithm"].upper(), "demonstrations": False}
    if config["algorithm"] == "ddpg":
        demonstrations = config.get("demonstrations", {})
        demos = int(demonstrations.get("episodes", 0)) > 0
        name = ("TD3" if config.get("loss", {}).get("td3") else "DDPG") + ("fD" if demos else "")
        if int(demonstrations.get("dagger_rounds", 0)) > 0:  # a teacher's labels: imitation
            return {"algorithm": f"DAgger, then {name}", "demonstrations": True}
        return {"algorithm": name, "demonstrations": demos}
    loss, dqfd = config.get("loss", {}), config.get("dqfd", {})
    demos = bool(dqfd.get("enabled"))
    switches = [
        label
        for label, on in (
            ("Double", loss.get("double")),
            ("Dueling", config.get("network", {}).get("dueling")),
            ("Prioritized", config.get("replay_buffer", {}).get("prioritized")),
        )
        if on
    ]
    name = " ".join([*switches, "DQfD" if demos else "DQN"])
    if int(loss.get("n_steps", 1)) > 1:
        name += f", n-step {loss['n_steps']}"
    return {"algorithm": name, "demonstrations": demos}


def _evaluate_run(task: str, run_dir: Path, episodes: int, seed: int) -> dict[str, Any]:
    """Evaluates the policy a run offers (best_policy, else its final policy) on the episodes."""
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
        "report": evaluation.evaluate_fastest(task, policy, episodes=episodes, seed=seed),
        "training_eval": _training_eval(run_dir, metadata),
        "tie_break": _tie_break(task, policy, metadata),
    }


def _tie_break(task: str, policy: Any, metadata: Mapping[str, Any]) -> tuple[float, ...]:
    """Returns what orders runs of equal training-time success (larger is better): minus the
    means of the task's target metrics (its "of_baseline" ones, e.g. the time to land) on the
    recipe's own evaluation episodes, never the card's; () for a task without such metrics."""
    metrics = list((tasks.variant(*tasks.split_name(task)).target or {}).get("of_baseline", {}))
    if not metrics:
        return ()
    recipe = metadata["recipe"]
    settings = recipe["eval"]
    environment_kwargs = dict(recipe["env"]["environment_kwargs"])
    environment_kwargs.pop("control_timestep", None)
    report = evaluation.evaluate_fastest(  # as the run's own evaluations were (mjland.train.loop)
        task,
        policy,
        episodes=settings["episodes"],
        seed=settings["seed"],
        task_kwargs={**recipe["env"]["task_kwargs"], **settings["task_kwargs"]},
        environment_kwargs=environment_kwargs or None,
    )
    means = [report["metrics"].get(name, {}).get("mean") for name in metrics]
    return tuple(-math.inf if mean is None else -float(mean) for mean in means)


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


def recipe_overrides(recipe: str, config: Mapping[str, Any]) -> list[str]:
    """Returns the `section.key=value` overrides that turn a recipe into a run's config.

    Fields the config lacks (a run older than the field) keep the recipe's value.
    """
    _, resolved = load_recipe(recipe)
    current = to_mapping(resolved)
    overrides = []
    for name in field_docs(RECIPES[resolved.algorithm]):
        section, _, key = name.rpartition(".")
        ours = current[section][key] if section else current[key]
        saved = config.get(section, {}) if section else config
        if key in saved and saved[key] != ours and name not in _IGNORED_IN_OVERRIDES:
            overrides.append(f"{name}={json.dumps(saved[key])}")
    return overrides


def _card(
    task: str,
    runs: Sequence[Mapping[str, Any]],
    others: Sequence[Mapping[str, Any]],
    baseline: Mapping[str, Any],
    episodes: int,
    seed: int,
    note: str,
    variant: str | None = None,
) -> tuple[dict[str, Any], Mapping[str, Any]]:
    """Returns (the card, the chosen run) of evaluated runs and the baseline's report."""
    chosen = max(runs, key=lambda run: (run["training_eval"], run["tie_break"]))  # first of equals
    shipped = chosen["metadata"]
    spec = policy_spec(variant)
    policy_summary = {**_summary(chosen["report"]), "policy": spec}
    baseline_summary = _summary(baseline)
    card = {
        "task": task,
        "variant": variant,
        "recipe": shipped["recipe_name"],
        **algorithm(shipped["recipe"]),
        "overrides": recipe_overrides(shipped["recipe_name"], shipped["recipe"]),
        "frames": int(shipped["frames"]),  # when the shipped policy was saved
        "trained_frames": int(shipped["recipe"]["collector"]["total_frames"]),
        "training_seeds": [int(run["metadata"]["seed"]) for run in runs],
        "shipped_seed": int(shipped["seed"]),
        "selection": "each run's best policy by its training-time evaluations (the recipe's "
        "eval seeds, not this card's episodes), and the run whose best was highest; among "
        "equals, the best on the task's target metrics on those same eval seeds",
        "wall_clock_s": {
            str(run["metadata"]["seed"]): round(_wall_s(run["dir"]), 1) for run in runs
        },
        "machine": shipped.get("machine") or checkpoints.machine(),
        "versions": shipped["versions"],
        "fingerprint": chosen["report"]["fingerprint"],
        "control_timestep": shipped["policy"].get("control_timestep"),
        "recipe_config": shipped["recipe"],
        "evaluation": {
            "command": f"mjland eval {task} --policy {spec} --episodes {episodes} --seed {seed}",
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
            "per_episode_success": _successes(chosen["report"]),
        },
        **check_target(task, policy_summary, baseline_summary),
        "note": note,
    }
    return card, chosen


def policy_spec(variant: str | None) -> str:
    """Returns the `--policy` of a card's shipped policy: pretrained or pretrained:<variant>."""
    return f"pretrained:{variant}" if variant else "pretrained"


def card_stem(task: str, variant: str | None = None) -> str:
    """Returns a card's file stem: its shipped policy's (<domain>_<task>[_<variant>])."""
    return policies.pretrained_path(task, variant).stem


def robustness(
    task: str,
    robust: Any,
    nominal: Mapping[str, Mapping[str, Any]],
    episodes: int,
    seed: int,
    condition: str = "randomised",
) -> dict[str, Any]:
    """Returns the success of a variant's policy, the task's own shipped one (where there is
    one) and the baseline on the same episodes, nominal and under a fidelity condition.

    `nominal`: the reports already evaluated on the nominal episodes ({"pretrained:robust",
    "baseline"}: the card's own two), which are not run again.
    """
    contenders = {"pretrained:robust": robust, "baseline": None}
    if policies.pretrained_path(task).is_file():
        contenders["pretrained"] = policies.resolve("pretrained", task)
    table = {
        name: _robustness_row(task, name, policy, nominal.get(name), episodes, seed, condition)
        for name, policy in contenders.items()
    }
    kwargs = FIDELITY_CONDITIONS[condition]
    return {"condition": condition, "task_kwargs": dict(kwargs), "success": table}


def _robustness_row(
    task: str,
    name: str,
    policy: Any,
    nominal: Mapping[str, Any] | None,
    episodes: int,
    seed: int,
    condition: str,
) -> dict[str, Any]:
    """Returns one contender's success nominal (`nominal`, or evaluated when None) and under
    the condition; `policy` None is the task's baseline."""
    row = {}
    for label, task_kwargs in (("nominal", {}), (condition, FIDELITY_CONDITIONS[condition])):
        report = nominal if label == "nominal" else None
        if report is None:
            print(f"robustness: {name} on {label} episodes ...", file=sys.stderr)
            agent = policy if policy is not None else _baseline(task)
            report = evaluation.evaluate_fastest(
                task, agent, episodes, seed, task_kwargs=dict(task_kwargs)
            )
        low, high = report["success_ci95"]
        row[label] = {"success_rate": report["success_rate"], "success_ci95": [low, high]}
    return row


def refresh_robustness(task: str, nominal: Mapping[str, Any]) -> list[str]:
    """Re-evaluates the task's own shipped policy in its variant cards' `robustness` (the row
    "pretrained"), after a release replaced that policy; returns the cards rewritten.

    `nominal`: the new policy's report on its own card's episodes, which a variant card
    shares when its episodes and seed are the same (else they are evaluated too).
    """
    written = []
    for variant in policies.VARIANTS:
        path = PRETRAINED / f"{card_stem(task, variant)}.json"
        if not path.is_file():
            continue
        card = json.loads(path.read_text())
        table = card.get("robustness")
        if table is None:
            continue
        episodes, seed = card["evaluation"]["episodes"], card["evaluation"]["seed"]
        same = (nominal["episodes"], nominal["seed"]) == (episodes, seed)
        table["success"]["pretrained"] = _robustness_row(
            task,
            "pretrained",
            policies.resolve("pretrained", task),
            nominal if same else None,
            episodes,
            seed,
            table["condition"],
        )
        write_text(path, json.dumps(card, indent=2) + "\n")
        written.append(path.stem)
    return written


def _successes(report: Mapping[str, Any]) -> str:
    return "".join("1" if row["success"] else "0" for row in report["per_episode"])


def release(
    task: str,
    run_dirs: Sequence[Path],
    episodes: int = 100,
    seed: int = 7,
    note: str = "",
    compare: Sequence[Path] = (),
    variant: str | None = None,
) -> dict[str, Any]:
    """Evaluates the runs and the baseline, writes the pretrained policy, card and logs.

    `compare`: runs of other recipes for the same task (e.g. the plain-DQN headline recipe
    beside a shipped DQfD one), evaluated on the same episodes and reported per recipe.
    `variant`: ships beside the task's own policy (module docstring), with `robustness`.
    """
    if variant is not None and variant not in policies.VARIANTS:
        raise SystemExit(f"error: unknown variant {variant!r}; known: {policies.VARIANTS}")
    runs = [_evaluate_run(task, Path(run_dir), episodes, seed) for run_dir in run_dirs]
    recipes = {run["metadata"]["recipe_name"] for run in runs}
    if len(recipes) != 1:
        raise SystemExit(f"error: the runs trained different recipes: {sorted(recipes)}")
    print("evaluating the baseline on the same episodes ...", file=sys.stderr)
    baseline = evaluation.evaluate(task, _baseline(task), episodes, seed)
    others = [_evaluate_run(task, Path(run_dir), episodes, seed) for run_dir in compare]
    card, chosen = _card(task, runs, others, baseline, episodes, seed, note, variant)
    stem = card_stem(task, variant)
    if variant is not None:
        shipped = policies.CheckpointPolicy(chosen["path"], task)
        nominal = {"pretrained:robust": chosen["report"], "baseline": baseline}
        card["robustness"] = robustness(task, shipped, nominal, episodes, seed)
    tensors, metadata = policies.load_checkpoint(chosen["path"])
    metadata["card"] = {k: card[k] for k in ("recipe", "frames", "shipped_seed", "fingerprint")}
    policies.save_checkpoint(PRETRAINED / f"{stem}.safetensors", tensors, metadata)
    card["exports"] = export_checksums(task, variant)
    write_text(PRETRAINED / f"{stem}.json", json.dumps(card, indent=2) + "\n")
    histories = {}
    for run in [*runs, *others]:
        label = f"{run['metadata']['recipe_name']}-seed{run['metadata']['seed']}"
        histories[label] = read_history(run["dir"] / "logs")
        write_text(RESULTS / stem / f"{label}.csv", scalars_table(histories[label]))
    title = f"{task}: {card['recipe']}"
    plot_curves(histories, _CARD_PANELS, RESULTS / stem / "learning_curve.png", title)
    if variant is None:  # the variant cards compare themselves with the policy just shipped
        for name in refresh_robustness(task, chosen["report"]):
            print(f"refreshed {name}'s robustness row of the shipped policy", file=sys.stderr)
    return card


def export_checksums(task: str, variant: str | None = None) -> dict[str, dict[str, str]]:
    """Returns {format: {"file", "sha256"}} of the shipped policy's exports, each written by
    `mjland export` in its own process (the bytes a user's command writes)."""
    stem, spec = card_stem(task, variant), policy_spec(variant)
    checksums = {}
    with tempfile.TemporaryDirectory() as folder:
        for fmt, suffix in policies.export.FORMATS.items():
            out = Path(folder) / f"{stem}{suffix}"
            command = [sys.executable, "-m", "mjland.cli", "export", spec, "--task", task]
            subprocess.run([*command, "--format", fmt, "--out", str(out)], check=True)
            checksums[fmt] = {"file": out.name, "sha256": policies.export.file_sha256(out)}
    return checksums


def record_exports(path: Path) -> dict[str, dict[str, str]]:
    """Writes the exports' checksums of a shipped card's policy into the card."""
    card = json.loads(path.read_text())
    card["exports"] = export_checksums(card["task"], card.get("variant"))
    write_text(path, json.dumps(card, indent=2) + "\n")
    return card["exports"]


def _baseline(task: str) -> Any:
    return tasks.baseline(*tasks.split_name(task))


def metrics_agree(
    now: Mapping[str, Mapping[str, Any]],
    then: Mapping[str, Mapping[str, Any]],
    rel: float = _METRIC_REL_TOL,
) -> bool:
    """Returns whether two cards' metrics are the same: the same names, counts and units, and
    each mean, median and p95 equal to within `rel` of its size, or of 1 near zero (or both
    missing)."""
    if set(now) != set(then):
        return False
    for name, stats in now.items():
        old = then[name]
        if stats.get("count") != old.get("count") or stats.get("unit") != old.get("unit"):
            return False
        for key in ("mean", "median", "p95"):
            a, b = stats.get(key), old.get(key)
            if (a is None) != (b is None):
                return False
            if a is not None and not math.isclose(a, b, rel_tol=rel, abs_tol=rel):
                return False
    return True


def check_card(path: Path, update: bool = False) -> list[str]:
    """Re-evaluates a shipped card's policy and baseline; returns what differs from the card.

    Compared: success rates, intervals, outcomes and each episode's success exactly, every
    metric statistic to within float rounding (`metrics_agree`: a card measured on another
    kind of CPU differs in its last digits, as float kernels round by SIMD level).
    With `update`, writes today's fingerprint, the run's overrides, its algorithm's name and
    whether today's target is met into the card.
    """
    card = json.loads(path.read_text())
    task, evaluated = card["task"], card["evaluation"]
    episodes, seed = evaluated["episodes"], evaluated["seed"]
    print(f"checking {path.name}: {evaluated['command']} ...", file=sys.stderr)
    shipped = policies.resolve(policy_spec(card.get("variant")), task)
    policy = evaluation.evaluate_fastest(task, shipped, episodes, seed)
    baseline = evaluation.evaluate(task, _baseline(task), episodes, seed)
    differences = []
    for key, report in (("policy", policy), ("baseline", baseline)):
        now, then = _summary(report), evaluated[key]
        for field in ("success_rate", "success_ci95", "outcomes"):
            if now[field] != then[field]:
                differences.append(f"{key}.{field}: card {then[field]!r}, now {now[field]!r}")
        if not metrics_agree(now["metrics"], then["metrics"]):
            differences.append(f"{key}.metrics: card {then['metrics']!r}, now {now['metrics']!r}")
    if _successes(policy) != evaluated["per_episode_success"]:
        differences.append("per_episode_success differs")
    if update and not differences:
        card.pop("task_hash", None)
        card.pop("task_hash_now", None)
        card["fingerprint"] = policy["fingerprint"]
        card["overrides"] = recipe_overrides(card["recipe"], card["recipe_config"])
        card.update(algorithm(card["recipe_config"]))
        card.update(check_target(task, evaluated["policy"], evaluated["baseline"]))
        write_text(path, json.dumps(card, indent=2) + "\n")
    return differences


def describe(card: Mapping[str, Any]) -> str:
    """Returns the lines `release` prints: the policy's and baseline's figures and the target."""
    evaluated = card["evaluation"]
    lines = [f"{card['task']}  recipe {card['recipe']}  frames {card['frames']}"]
    for key in ("policy", "baseline"):
        entry = evaluated[key]
        low, high = entry["success_ci95"]
        metrics = ", ".join(
            f"{name} {stats['mean']:.3g}"
            for name, stats in entry["metrics"].items()
            if stats.get("mean") is not None
        )
        lines.append(
            f"  {key:8s} success {entry['success_rate']:.0%} (CI {low:.1%}-{high:.1%}); {metrics}"
        )
    groups = {card["recipe"]: evaluated, **evaluated.get("other_recipes", {})}
    for recipe, group in groups.items():
        seeds = ", ".join(f"{s['seed']}: {s['success_rate']:.0%}" for s in group["seeds"])
        lines.append(
            f"  {recipe}: seeds {seeds}; mean {group['seeds_success_mean']:.1%}, "
            f"std {group['seeds_success_std']:.1%}"
        )
    lines.append(f"  target   {card['target']}  met: {card['met']}")
    for name, rows in card.get("robustness", {}).get("success", {}).items():
        cells = ", ".join(f"{label} {row['success_rate']:.0%}" for label, row in rows.items())
        lines.append(f"  robustness {name}: {cells}")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Runs the release command line; returns the exit status."""
    parser = argparse.ArgumentParser(
        prog="python -m mjland.train.release", description=__doc__.split("\n")[0]
    )
    parser.add_argument("task", nargs="?", help="domain/task (release); with --check, optional")
    parser.add_argument("runs", nargs="*", type=Path, help="run folders (one per training seed)")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--note", default="", help="what limits the result, for the card")
    parser.add_argument(
        "--compare", nargs="+", type=Path, default=[], help="runs of other recipes to report"
    )
    parser.add_argument(
        "--variant", choices=policies.VARIANTS, help="ship beside the task's own policy"
    )
    parser.add_argument("--check", action="store_true", help="re-evaluate shipped cards")
    parser.add_argument("--update", action="store_true", help="--check: refresh fingerprints")
    parser.add_argument(
        "--exports", action="store_true", help="record the exported files' checksums in cards"
    )
    args = parser.parse_args(argv)
    names = [card_stem(args.task, args.variant)] if args.task else None
    cards = [p for p in sorted(PRETRAINED.glob("*.json")) if not names or p.stem in names]
    if args.exports:
        for path in cards:
            checksums = record_exports(path)
            print(
                f"{path.stem}: "
                + ", ".join(f"{f} {c['sha256'][:12]}" for f, c in checksums.items())
            )
        return 0
    if args.check:
        failed = False
        for path in cards:
            differences = check_card(path, update=args.update)
            print(f"{path.stem}: {'reproduced' if not differences else 'DIFFERS'}")
            for line in differences:
                print(f"  {line}")
            failed |= bool(differences)
        return 1 if failed else 0
    if not args.task or not args.runs:
        parser.error("name a task and its run folders, or --check")
    card = release(
        args.task, args.runs, args.episodes, args.seed, args.note, args.compare, args.variant
    )
    print(describe(card))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

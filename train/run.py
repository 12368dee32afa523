"""Starting and resuming training runs: recipes by name, run folders, the algorithm's loop.

A run folder holds:

| file | what |
|---|---|
| recipe.yaml | the resolved recipe (defaults and overrides applied) |
| checkpoint.safetensors | networks, targets, optimizer, exploration, RNG states, frame count |
| buffer.safetensors | the replay buffer (transitions, priorities, cursor), when saved |
| policy.safetensors | the greedy policy alone: `mjland eval TASK --policy RUN/policy.safetensors` |
| best_policy.safetensors | the policy of the run's best evaluation so far |
| logs/scalars/*.csv | TorchRL's CSVLogger: one `step,value` file per scalar (TensorBoard too) |
| learning_curve.png | evaluation success rate and training return over frames |

`--resume RUN_DIR` continues a run from its checkpoint (mjland.train.loop). With
`replay_buffer.checkpoint: false` (image recipes: gigabytes) the buffer refills instead and
DQfD re-records its demonstrations (same seeds, same transitions).
"""

from __future__ import annotations

import datetime
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import torch
import yaml

from mjland import evaluation, policies, tasks
from mjland.sim.files import write_text
from mjland.train import ddpg, dqn, ppo, sac
from mjland.train.config import (
    CONFIG_DIR,
    NETWORK_PRESETS,
    RecipeError,
    Run,
    apply_overrides,
    from_mapping,
    to_mapping,
)
from mjland.train.logs import read_history

ALGORITHMS = {"ddpg": ddpg, "dqn": dqn, "sac": sac, "ppo": ppo}
RECIPES = {
    "ddpg": ddpg.DDPGRecipe,
    "dqn": dqn.DQNRecipe,
    "sac": sac.SACRecipe,
    "ppo": ppo.PPORecipe,
}


def recipe_names() -> list[str]:
    """Returns the names of the recipes in configs/."""
    return sorted(path.stem for path in CONFIG_DIR.glob("*.yaml"))


def parse_recipe(data: Any, source: str) -> Any:
    """Returns the recipe a mapping describes (defaults for what it leaves out), checked."""
    if not isinstance(data, dict):
        raise RecipeError(f"recipe {source} must be a mapping of sections")
    algorithm = data.get("algorithm")
    if algorithm not in RECIPES:
        raise RecipeError(f"algorithm must be one of {', '.join(RECIPES)}, got {algorithm!r}")
    return check(from_mapping(RECIPES[algorithm], data))


def check(recipe: Any) -> Any:
    """Returns the recipe after the checks that span fields (task, presets, seeds, layers)."""
    if not recipe.env.task:
        raise RecipeError("recipe lacks env.task (DOMAIN/TASK)")
    tasks.split_name(recipe.env.task)
    network = recipe.network
    for name in ("hidden", "actor_hidden", "critic_hidden"):
        value = getattr(network, name, None)
        if isinstance(value, str) and value not in NETWORK_PRESETS:
            raise RecipeError(
                f"network.{name} must be a list of layer sizes like [256, 256] or a preset "
                f"{', '.join(NETWORK_PRESETS)}, got {value!r}"
            )
    convolutions = [getattr(network, f"cnn_{n}", None) for n in ("channels", "kernels", "strides")]
    if convolutions[0] is not None and len({len(c) for c in convolutions}) != 1:
        raise RecipeError(
            "network.cnn_channels, cnn_kernels and cnn_strides need one entry per convolution, "
            f"got {', '.join(str(len(c)) for c in convolutions)}"
        )
    _check_shaping_discount(recipe)
    demonstrations = getattr(recipe, "demonstrations", None)
    if getattr(recipe.loss, "td3", False) and demonstrations and demonstrations.bc_weight > 0:
        raise RecipeError(
            "loss.td3 takes no behaviour cloning (demonstrations.bc_weight must be 0): its "
            "delayed actor updates and twin critics are DDPG's own here"
        )
    if demonstrations and (demonstrations.dagger_rounds or demonstrations.expert == "teacher"):
        try:
            tasks.teacher(*tasks.split_name(recipe.env.task))
        except ValueError as error:
            raise RecipeError(f"demonstrations: {error}") from None
    try:
        evaluation.check_arguments(recipe.eval.episodes, recipe.eval.seed)
    except evaluation.EvaluationError as error:
        raise RecipeError(f"eval: {error}") from None
    return recipe


def _check_shaping_discount(recipe: Any) -> None:
    """A potential-shaped reward leaves the optimum unchanged only at the learner's discount;
    1.0 (plain differences Phi(s') - Phi(s), as Gymnasium's LunarLander pays them) is the one
    other value taken: it pays no bonus for lingering where Phi < 0, at the price of favouring
    progress made sooner."""
    kwargs = recipe.env.task_kwargs
    if kwargs.get("reward") != "potential":
        return
    domain, name = tasks.split_name(recipe.env.task)
    discount = kwargs.get("discount", tasks.variant(domain, name).config.discount)
    if discount not in (recipe.loss.gamma, 1.0):
        raise RecipeError(
            f"env.task_kwargs.discount ({discount}) must equal loss.gamma ({recipe.loss.gamma}) "
            "or be 1.0: reward=potential's shaping keeps the best policy only at the learner's "
            "discount"
        )


def load_recipe(recipe: str, overrides: Sequence[str] = ()) -> tuple[str, Any]:
    """Returns (name, checked recipe) of a recipe name in configs/ or a YAML path."""
    path = Path(recipe)
    if recipe.endswith((".yaml", ".yml")):
        if not path.is_file():
            raise RecipeError(f"recipe file not found: {recipe}")
    else:
        path = CONFIG_DIR / f"{recipe}.yaml"
        if not path.is_file():
            raise RecipeError(f"unknown recipe {recipe!r}; known: {', '.join(recipe_names())}")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as error:
        raise RecipeError(f"recipe {path} is not valid YAML: {error}") from None
    parsed = parse_recipe(data, str(path))
    return path.stem, check(apply_overrides(parsed, overrides))


def _device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise RecipeError("device=cuda but no CUDA device is available; use device=cpu")
    return torch.device(name)


def _resumed(folder: Path, recipe: str | None, overrides: Sequence[str]) -> tuple[str, Any, dict]:
    """Returns (name, recipe, saved state) of a run folder to continue."""
    if not (folder / "recipe.yaml").is_file() or not (folder / "checkpoint.safetensors").is_file():
        raise RecipeError(f"cannot resume {folder}: no recipe.yaml and checkpoint.safetensors")
    saved = yaml.safe_load((folder / "recipe.yaml").read_text())
    if not isinstance(saved, dict) or "recipe" not in saved:
        raise RecipeError(f"cannot resume {folder}: recipe.yaml is not an mjland run's")
    name = saved.pop("recipe")
    if recipe is not None and recipe != name:
        raise RecipeError(f"run {folder} trained recipe {name!r}, not {recipe!r}")
    cfg = check(apply_overrides(parse_recipe(saved, str(folder / "recipe.yaml")), overrides))
    tensors, metadata = policies.load_checkpoint(folder / "checkpoint.safetensors")
    if metadata["frames"] >= cfg.collector.total_frames:
        raise RecipeError(
            f"run {folder} already trained {metadata['frames']} frames; continue it with "
            f"collector.total_frames=N (N > {metadata['frames']})"
        )
    return name, cfg, {"tensors": tensors, "metadata": metadata}


def _initial(cfg: Any) -> dict[str, Any] | None:
    """Returns the checkpoint a new run's networks start from (`init_from`), read and checked
    as a file; None when the recipe starts from scratch."""
    source = cfg.init_from
    if source is None:
        return None
    if source == "pretrained":
        path = policies.pretrained_path(cfg.env.task)
        if not path.is_file():
            raise RecipeError(f"init_from=pretrained: no policy is shipped for {cfg.env.task}")
    else:
        path = Path(source)
        if path.is_dir():
            found = [path / n for n in ("checkpoint.safetensors", "policy.safetensors")]
            path = next((p for p in found if p.is_file()), found[0])
        if not path.is_file():
            raise RecipeError(f"init_from {source}: no such run folder or checkpoint file")
    tensors, metadata = policies.load_checkpoint(path)  # PolicyError when corrupt
    if "policy" not in metadata and "modules" not in metadata:
        raise RecipeError(f"init_from {path}: not a training checkpoint or a policy file")
    return {"tensors": tensors, "metadata": metadata, "path": str(path)}


def start_run(
    recipe: str | None,
    overrides: Sequence[str] = (),
    resume: str | Path | None = None,
    out: str | Path | None = None,
) -> Run:
    """Returns a new run (recipe + overrides) or a resumed one (RUN_DIR/recipe.yaml + overrides)."""
    if resume is not None:
        folder = Path(resume)
        name, cfg, resumed = _resumed(folder, recipe, overrides)
    else:
        if recipe is None:
            raise RecipeError(f"name a recipe ({', '.join(recipe_names())}) or --resume RUN_DIR")
        name, cfg = load_recipe(recipe, overrides)
        stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
        folder = Path(out or cfg.logger.dir or Path("runs") / f"{name}-{stamp}")
        if (folder / "checkpoint.safetensors").exists():
            raise RecipeError(f"{folder} already holds a run; use --resume {folder} or --out")
        resumed = None
    initial = None if resumed is not None else _initial(cfg)  # a resume keeps its own state
    env = tasks.load(
        *tasks.split_name(cfg.env.task), cfg.env.task_kwargs, cfg.env.environment_kwargs
    )
    env.close()  # built only to check the task and its kwargs
    device = _device(cfg.device)
    folder.mkdir(parents=True, exist_ok=True)
    cfg.logger.dir = str(folder)
    text = yaml.safe_dump({"recipe": name, **to_mapping(cfg)}, sort_keys=False)
    write_text(folder / "recipe.yaml", text)
    return Run(name, cfg, folder, device, resumed, initial)


def train(
    recipe: str | None,
    overrides: Sequence[str] = (),
    resume: str | Path | None = None,
    out: str | Path | None = None,
) -> dict[str, Any]:
    """Starts (or resumes) a run and trains it with its algorithm's loop; returns its summary."""
    run = start_run(recipe, overrides, resume, out)
    summary = ALGORITHMS[run.cfg.algorithm].main(run)
    return {"run_dir": str(run.dir), **summary}


def train_in(recipe: str, overrides: Sequence[str], folder: Path) -> tuple[Path, dict]:
    """Trains a recipe in `folder`, continuing the run already there (a finished one is kept);
    returns its policy (the best by its evaluations, else the last) and its logged scalars.
    The trainer `mjland reproduce --train` runs its runs with."""
    folder = Path(folder)
    checkpoint = folder / "checkpoint.safetensors"
    if checkpoint.is_file():
        metadata = policies.read_metadata(checkpoint)
        if metadata["frames"] < metadata["recipe"]["collector"]["total_frames"]:
            train(recipe, resume=folder)
    else:
        train(recipe, overrides, out=folder)
    best = folder / "best_policy.safetensors"
    return (best if best.is_file() else folder / "policy.safetensors"), read_history(
        folder / "logs"
    )

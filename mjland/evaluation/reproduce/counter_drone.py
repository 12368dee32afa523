"""The counter-drone paper on mjland: its model variants' training and test tables, and DQfD's.

Each of the paper's Models 1-9 is the shipped intercept/depth recipe (Dueling Double DQN with
prioritized replay and 10-step returns on reward=potential, the paper's Model-3) with the
switches that model changes: the 256x144 depth image without the detection box
(intercept/depth_wide, Model-1), a 10 m start, the teleport spawn or a random heading, the
dueling head off, the annealing length and the training budget, and for Model-2 transfer
learning (`init_from`: the shipped intercept/depth policy, trained at 8 m). The training
columns come from the runs' logs (training episodes); the test columns from evaluations on the
paper's reward (+100 for the catch, -1 to -4 a step): the shipped policies evaluated here, the
others' last evaluation in their logs (or, with --train, their policies evaluated here).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from mjland.evaluation import plots
from mjland.evaluation.batched import evaluate_fastest
from mjland.evaluation.protocol import headline, wilson_interval
from mjland.evaluation.reproduce.common import Context, Training, quick_overrides

PAPER = {
    "title": "Countering a drone: DQN variants and DQfD from depth images",
    "source": "the counter-drone paper (docs/papers.md): Cetin, Barrado and Pastor, Countering "
    "a Drone in a 3D Space: Analyzing Deep Reinforcement Learning Methods, Sensors 22 (2022) "
    "8863",
}
# Its two result tables (cumulative reward average / max / min, success; test adds average
# steps) and DQfD's.
NUMBERS = {
    "train": {
        "Model-1": (83.11, 94.48, -429.27, 0.95),
        "Model-2": (83.82, 94.12, -420.99, 0.98),
        "Model-3": (-3.73, 97.33, -426.16, 0.47),
        "Model-4": (65.91, 98.09, -427.04, 0.88),
        "Model-5": (65.24, 96.16, -424.30, 0.88),
        "Model-6": (64.49, 98.21, -416.40, 0.83),
        "Model-7": (-29.40, 96.25, -252.38, 0.05),
        "Model-8": (71.80, 97.16, -421.06, 0.86),
        "Model-9": (72.08, 97.14, -418.69, 0.85),
        "DQfD": (7.95, 93.67, -403.94, 0.55),
    },
    "test": {
        "Model-1": (90.86, 91.12, 90.69, 1.00, 8.98),
        "Model-2": (89.38, 92.93, 82.93, 1.00, 11.92),
        "Model-7": (-87.55, 73.78, -408.58, 0.03, 56.97),
        "Model-8": (65.73, 95.06, -220.29, 0.92, 32.01),
        "DQfD": (65.96, 94.07, -79.29, 0.81, 16.82),
    },
}
RECIPE = "intercept_depth_dqn"  # the shipped intercept/depth card's: the paper's Model-3
DQFD_RECIPE = "intercept_depth_dqfd"
SEEDS = (1073741824, 1074741824)
_LEARNING = "{reward: potential, discount: 0.99}"  # the recipe's task kwargs
_TEST_KWARGS = {"reward": "paper"}
# Every variant's evaluations score the paper's reward, 100 episodes, twice in a run.
_EVAL_EPISODES = 100
_EVAL = (
    "eval.task_kwargs={reward: paper}",
    f"eval.episodes={_EVAL_EPISODES}",
    "eval.interval=20000",
)


@dataclasses.dataclass(frozen=True)
class Model:
    """One of the paper's variants: what it sets (its table's columns) and mjland's run."""

    task: str = "intercept/depth"
    start: dict[str, Any] = dataclasses.field(default_factory=dict)  # extra task kwargs
    dueling: bool = True
    annealing: int = 15000  # (frames) epsilon 1 -> 0.1
    frames: int = 40000  # the paper's "<50,000" training steps (">50,000": 60000)
    transfer: bool = False
    seed: int = SEEDS[0]
    buffer: int | None = None  # replay size where the recipe's 50k would not fit in memory
    shipped: str | None = None  # the card whose run this is (its log and policy are the card's)

    def overrides(self) -> tuple[str, ...]:
        kwargs = _LEARNING[:-1] + "".join(f", {k}: {v}" for k, v in self.start.items()) + "}"
        overrides = [f"env.task={self.task}", f"env.task_kwargs={kwargs}"]
        overrides += [
            f"network.dueling={str(self.dueling).lower()}",
            f"exploration.annealing_frames={self.annealing}",
            f"collector.total_frames={self.frames}",
            f"seed={self.seed}",
        ]
        if self.buffer is not None:
            overrides.append(f"replay_buffer.size={self.buffer}")
        if self.transfer:
            overrides.append("init_from=pretrained")
        return (*overrides, *_EVAL)


_LONG = 60000
MODELS = {
    # 256x144 depth without the detection box; its float32 transitions hold 295 kB
    "Model-1": Model(task="intercept/depth_wide", buffer=15000),
    "Model-2": Model(start={"target_distance": 10.0}, annealing=20000, frames=_LONG, transfer=True),
    "Model-3": Model(shipped="intercept_depth"),
    "Model-4": Model(annealing=20000, frames=_LONG),
    "Model-5": Model(start={"target_distance": 10.0}),
    "Model-6": Model(dueling=False),
    "Model-7": Model(start={"spawn": "teleport"}, dueling=False, annealing=100000),
    "Model-8": Model(task="intercept/random_heading", dueling=False, annealing=50000, frames=_LONG),
    # the paper's table gives Model-9 Model-6's settings: here, Model-6 on another seed
    "Model-9": Model(dueling=False, seed=SEEDS[1]),
}
# DQfD's settings in the tables: its recipe's (intercept/depth, dueling, annealing 15k, 40k)
_DQFD = Model()
_WHY = {
    "train": "mjland's training episodes score reward=potential, so only success compares; "
    "MuJoCo's arena and flight model, not AirSim's",
    "dqfd": "both on the paper's reward; mjland's demonstrations: 50 scripted-pursuit "
    "episodes, 10-step returns",
    "budget": "mjland: {frames} frames, one seed (the paper: {budget} steps of 75k)",
    "test": "mjland: {how}; its averages count the failed episodes (a timeout after 200 "
    "actions scores -500), and its arena, flight model and budget differ from the paper's "
    "(which gives no test episode count)",
}


_TEST_COLUMNS = ("average", "max", "min", "success", "steps")


def _label(name: str) -> str:
    return name.lower().replace("-", "_")


def trainings(mode: str) -> list[Training]:
    """Returns the runs the report needs: every model (Model-3 is the shipped card's run) and
    DQfD on the paper's reward, one seed each."""
    quick = quick_overrides("intercept/depth") if mode == "quick" else []
    runs = []
    for name, model in MODELS.items():
        if model.shipped is not None:
            committed = f"{model.shipped}/{RECIPE}-seed{model.seed}.csv"
            runs.append(Training(_label(name), RECIPE, (f"seed={model.seed}", *quick), committed))
        else:
            runs.append(Training(_label(name), RECIPE, (*model.overrides(), *quick)))
    if quick:
        quick += ["dqfd.demo_episodes=2", "dqfd.pretrain_updates=2"]
    runs.append(Training("dqfd", DQFD_RECIPE, (f"seed={SEEDS[0]}", *_EVAL, *quick)))
    return runs


def _training(history: dict[str, list[tuple[int, float]]]) -> tuple[int, float, float] | None:
    """Returns a run's (training episodes, share caught, mean return) over all its training
    episodes, from the logged batch means weighted by the episodes each batch finished."""
    counts = dict(history.get("train/episodes", []))
    weights, success, returns = [], [], []
    caught = dict(history.get("train/success_rate", []))
    for frames, value in history.get("train/episode_return", []):
        if counts.get(frames) and frames in caught:
            weights.append(counts[frames])
            success.append(caught[frames])
            returns.append(value)
    if not weights:
        return None
    return (
        int(sum(weights)),
        float(np.average(success, weights=weights)),
        float(np.average(returns, weights=weights)),
    )


def _logged_test(history: dict[str, list[tuple[int, float]]]) -> dict[str, Any] | None:
    """Returns a run's last logged evaluation as a test row's values (None: none logged)."""
    values: dict[str, Any] = {"episodes": _EVAL_EPISODES}
    for name in ("return", "return_max", "return_min", "success_rate", "steps"):
        logged = history.get(f"eval/{name}", [])
        values[name] = logged[-1][1] if logged else None
    if values["success_rate"] is None:
        return None
    return values


def _evaluated_test(report: dict[str, Any]) -> dict[str, Any]:
    """Returns an evaluation report as a test row's values."""
    return {**headline(report), "episodes": report["episodes"]}


def _test_cells(values: dict[str, Any] | None) -> list[Any]:
    """Returns a test table's cells: average, max, min, success and average steps."""
    if values is None:
        return [None] * 5
    keys = ("return", "return_max", "return_min")
    return [*(values[k] for k in keys), f"{values['success_rate']:.0%}", values["steps"]]


def _test(context: Context, name: str, model: Model) -> tuple[Any, str]:
    """Returns (a model's test values or None, how they were measured): the shipped policy or
    a run trained here evaluated on the card's episodes, else its last logged evaluation."""
    label = _label(name)
    policy = None
    if label in context.policies:
        policy, how = context.policies[label], f"the {label} run's policy"
    elif model.shipped is not None:
        policy, how = "pretrained", f"the shipped {model.task} policy"
    if policy is not None:
        kwargs = {**model.start, **_TEST_KWARGS}
        report = evaluate_fastest(model.task, policy, context.episodes, context.seed, kwargs)
        return _evaluated_test(report), f"{how}, {context.episodes} episodes"
    if label in context.curves and (values := _logged_test(context.curves[label])) is not None:
        return values, f"the {label} run's last evaluation ({_EVAL_EPISODES} eval-seed episodes)"
    return None, f"not trained ({label}: `mjland reproduce counter_drone --train` trains it)"


def _settings(name: str, model: Model) -> list[Any]:
    """Returns the table's columns of a model's settings."""
    start = ", ".join(f"{k}={v}" for k, v in model.start.items()) or "-"
    transfer = "from the shipped 8 m policy" if model.transfer else "no"
    if name == "DQfD":
        transfer = "no (demonstrations)"
    dueling = "yes" if model.dueling else "no"
    return [model.task, start, dueling, model.annealing, model.frames, transfer]


def build(context: Context) -> dict[str, Any]:
    """Evaluates, compares and draws; returns the report's rows, tables and notes."""
    rows, training_table, test_table, bars = [], [], [], []
    names = [*MODELS, "DQfD"]
    for name in names:
        label = _label(name)
        paper = NUMBERS["train"][name]
        trained = _training(context.curves[label]) if label in context.curves else None
        model = MODELS.get(name, _DQFD)
        budget = ">50,000" if model.frames > 50000 else "<50,000"
        why = _WHY["dqfd" if name == "DQfD" else "train"]
        why += "; " + _WHY["budget"].format(frames=model.frames, budget=budget)
        rows.append(
            {
                "quantity": f"{name}: training episodes caught",
                "paper": f"{paper[3]:.0%}",
                "mjland": None if trained is None else f"{trained[1]:.0%}",
                "why": why,
            }
        )
        if name == "DQfD":
            rows.append(
                {
                    "quantity": "DQfD: training average reward",
                    "paper": paper[0],
                    "mjland": None if trained is None else round(trained[2], 2),
                    "why": why,
                }
            )
        training_table.append(
            [name, *_settings(name, model), *paper[:3], f"{paper[3]:.0%}"]
            + ([None] * 3 if trained is None else [trained[0], f"{trained[1]:.0%}", trained[2]])
        )
        values, how = _test(context, name, model)
        published = NUMBERS["test"].get(name)
        if values is not None:
            caught = round(values["success_rate"] * values["episodes"])
            low, high = wilson_interval(caught, values["episodes"])
            bars.append((name, values["success_rate"], low, high))
        if published is not None:
            for what, index, key, unit in (
                ("average reward", 0, "return", ""),
                ("success", 3, "success_rate", ""),
                ("average steps", 4, "steps", "actions"),
            ):
                ours = None if values is None else values[key]
                if ours is not None and key == "success_rate":
                    ours = f"{ours:.0%}"
                elif ours is not None:
                    ours = round(ours, 2)
                rows.append(
                    {
                        "quantity": f"{name}: test {what}",
                        "paper": f"{published[index]:.0%}"
                        if key == "success_rate"
                        else published[index],
                        "mjland": ours,
                        "unit": unit,
                        "why": _WHY["test"].format(how=how),
                    }
                )
        paper_cells = (
            [None] * 5
            if published is None
            else [*published[:3], f"{published[3]:.0%}", published[4]]
        )
        test_table.append([name, *paper_cells, *_test_cells(values), how])

    # mjland's own recipe on Model-8's task: the shipped random_heading card
    shipped = evaluate_fastest(
        "intercept/random_heading", "pretrained", context.episodes, context.seed, _TEST_KWARGS
    )
    test_table.append(
        [
            "mjland's random_heading card (dueling, annealing 15k, 40k frames)",
            *[None] * 5,
            *_test_cells(_evaluated_test(shipped)),
            f"the shipped intercept/random_heading policy, {context.episodes} episodes",
        ]
    )
    low, high = shipped["success_ci95"]
    bars.append(("random_heading card", shipped["success_rate"], low, high))
    tables = [
        {
            "title": "Training (the paper's first results table): the models' settings, the "
            "paper's cumulative reward average / max / min and success over its training "
            "episodes, mjland's training episodes, share caught and mean return "
            "(reward=potential; DQfD's the paper's reward)",
            "columns": [
                "model",
                "task",
                "start",
                "dueling",
                "annealing",
                "frames",
                "transfer",
                "paper average",
                "paper max",
                "paper min",
                "paper success",
                "mjland episodes",
                "mjland caught",
                "mjland return",
            ],
            "rows": training_table,
        },
        {
            "title": "Test (the paper's second table and DQfD's) beside mjland's: cumulative "
            "reward (the paper's) average / max / min, success and average steps",
            "columns": [
                "model",
                *(f"paper {c}" for c in _TEST_COLUMNS),
                *(f"mjland {c}" for c in _TEST_COLUMNS),
                "measured",
            ],
            "rows": test_table,
        },
    ]
    groups = {
        name: [context.curves[_label(name)]] for name in names if _label(name) in context.curves
    }
    if groups:
        plots.seed_bands(
            groups,
            (
                ("eval/success_rate", "evaluation catches (eval seeds)"),
                ("train/success_rate", "training episodes caught"),
            ),
            context.figure(
                "training_success.png", "Catches while training, per model (one seed each)"
            ),
            "intercept: the paper's models on mjland",
        )
    if bars:
        plots.success_bars(
            {"test success": {"mjland": bars}},
            context.figure(
                "test_success.png",
                "Test catches per model with 95 % Wilson intervals (the paper's reward)",
            ),
            "intercept: the paper's models on mjland",
        )
    return {
        "rows": rows,
        "tables": tables,
        "notes": [
            "Every model is one mjland run of the shipped intercept/depth recipe with the "
            "model's switches (docstring of mjland/evaluation/reproduce/counter_drone.py); "
            "the paper's table gives Model-9 the settings of Model-6, so mjland's Model-9 is "
            "Model-6 on a second seed. The paper's labels: Model-1 is the 256x144 depth "
            "image without the detection box (intercept/depth_wide), Model-3 the 84x84 image "
            "with it (intercept/depth). mjland's episodes end after 200 one-second actions.",
        ],
    }

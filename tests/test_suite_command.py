"""`mjland suite`, the batched evaluation under it, and suite comparisons."""

from __future__ import annotations

import copy
import json
import shutil

import jsonschema
import numpy as np
import pytest

from mjland import cli, evaluation, policies, tasks
from mjland.evaluation import EvaluationError, suite

_SHIPPED = [
    f"{domain}/{task}"
    for domain, task in tasks.ALL_TASKS
    if policies.pretrained_path(f"{domain}/{task}").is_file()
]


def _without_wall(report):
    return {k: v for k, v in report.items() if k != "wall_s"}


@pytest.mark.parametrize("task", _SHIPPED)
def test_batched_evaluation_repeats_evaluate_episode_for_episode(task):
    """World i of the batch is episode i of mjland.evaluate: the same report, bit for bit
    (per-episode outcomes, metrics, returns and trajectories), for the shipped network."""
    kwargs = {"sea_state": 6} if task.startswith("ship_landing") else {}
    single = evaluation.evaluate(task, "pretrained", episodes=3, seed=11, task_kwargs=kwargs)
    batched = evaluation.evaluate_batched(
        task, "pretrained", episodes=3, seed=11, task_kwargs=kwargs, worlds=2
    )
    assert _without_wall(batched) == _without_wall(single)
    json.dumps(batched)  # what mjland eval --out writes: plain numbers, not numpy's


@pytest.mark.parametrize("task", ["rocket/gimbal_3d", "intercept/state"])
def test_batched_random_policy_draws_as_the_single_env(task):
    single = evaluation.evaluate(task, "random", episodes=3, seed=5)
    batched = evaluation.evaluate_batched(task, "random", episodes=3, seed=5)
    assert _without_wall(batched) == _without_wall(single)
    assert batched["per_episode"][0]["return"] != batched["per_episode"][1]["return"]


def test_baselines_are_not_batched_and_say_so():
    assert not evaluation.batchable(policies.resolve("pid", "ship_landing/vertical"))
    with pytest.raises(EvaluationError, match="mjland.evaluate"):
        evaluation.evaluate_batched("ship_landing/vertical", "pid", episodes=2)


def test_plan_crosses_tasks_policies_and_the_conditions_that_apply():
    cells = suite.plan(["ship_landing"], ["random", "baseline"], ["default", "wind_6"])
    keys = {cell.key for cell in cells}
    assert ("ship_landing/full", "pid", "wind_6") in keys
    assert ("ship_landing/vertical", "random", "default") in keys
    assert not any(k[0] == "ship_landing/vertical" and k[2] == "wind_6" for k in keys)
    assert {c.task_kwargs["wind"] for c in cells if c.condition == "wind_6"} == {6.0}
    every = suite.plan()
    shipped = {c.task for c in every if c.policy == "pretrained"}
    assert shipped == set(_SHIPPED)
    assert len({c.task for c in every}) == len(tasks.ALL_TASKS)


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        ((["rockt/gimbal"], None, None), "unknown domain"),
        ((None, ["pid"], None), "unknown suite policy"),
        ((["rocket"], None, ["sea_state_3"]), "no selected task has the condition"),
        ((["intercept/depth_wide"], ["pretrained"], None), "no cells"),
    ],
)
def test_plan_rejects_names_that_select_nothing(arguments, message):
    with pytest.raises((EvaluationError, tasks.TaskError), match=message):
        suite.plan(*arguments)


@pytest.fixture(scope="module")
def small_suite(tmp_path_factory):
    """A real `mjland suite` run: two tasks (batched and single-env cells), two conditions."""
    folder = tmp_path_factory.mktemp("suite")
    status = cli.main(
        [
            "suite",
            "--tasks",
            "rocket/gimbal,intercept/state",
            "--conditions",
            "default,static_pad,no_obstacles",
            "--episodes",
            "2",
            "--out",
            str(folder),
        ]
    )
    assert status == 0
    return folder


def test_suite_writes_every_file_it_promises(small_suite, capsys):
    results = json.loads((small_suite / "suite.json").read_text())
    jsonschema.validate(results, suite.SUITE_SCHEMA)
    keys = {(c["task"], c["policy"], c["condition"]) for c in results["cells"]}
    # 2 conditions apply to each task; rocket/gimbal has 4 policies (its robust one too)
    assert len(keys) == (4 + 3) * 2
    assert ("rocket/gimbal", "scripted", "static_pad") in keys
    assert ("intercept/state", "pretrained", "no_obstacles") in keys
    runners = {(c["policy"], c["runner"]) for c in results["cells"]}
    assert runners == {
        ("random", "batched"),
        ("pretrained", "batched"),
        ("pretrained:robust", "batched"),
        ("scripted", "single"),
    }
    cell = next(c for c in results["cells"] if c["policy"] == "scripted")
    assert cell["outcomes"] and sum(cell["outcomes"].values()) == 2
    assert cell["episodes_per_s"] > 0 and cell["return"]["min"] <= cell["return"]["max"]
    markdown = (small_suite / "suite.md").read_text()
    assert "## rocket/gimbal" in markdown and "| static_pad |" in markdown
    for name in ("suite_heatmap.png", "suite_rocket.png", "suite_intercept.png"):
        assert (small_suite / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
        assert (small_suite / name).stat().st_size > 10_000


def test_suite_cell_repeats_the_single_evaluation(small_suite):
    results = suite.load_suite(small_suite / "suite.json")
    cell = next(
        c
        for c in results["cells"]
        if (c["task"], c["policy"], c["condition"]) == ("rocket/gimbal", "pretrained", "static_pad")
    )
    report = evaluation.evaluate("rocket/gimbal", "pretrained", 2, 7, {"pad_speed": 0.0})
    assert cell["success_rate"] == report["success_rate"]
    assert cell["outcomes"] == report["outcomes"]
    assert cell["return"]["mean"] == pytest.approx(
        np.mean([row["return"] for row in report["per_episode"]]), abs=0
    )


def test_compare_flags_a_planted_regression(small_suite, tmp_path, capsys):
    old = suite.load_suite(small_suite / "suite.json")
    new = copy.deepcopy(old)
    planted = next(c for c in new["cells"] if c["success_rate"] == 1.0)
    planted["success_rate"], planted["success_ci95"] = 0.0, [0.0, 0.05]
    nudged = next(c for c in new["cells"] if c is not planted)
    nudged["success_rate"] = 0.5  # moved, but its interval still overlaps: not flagged
    result = suite.compare(old, new)
    assert [(e["task"], e["policy"], e["condition"]) for e in result["flagged"]] == [
        (planted["task"], planted["policy"], planted["condition"])
    ]
    assert result["flagged"][0]["worse"] and len(result["changed"]) == 2
    assert suite.compare(old, old)["flagged"] == []
    path = tmp_path / "new.json"
    path.write_text(json.dumps(new))
    capsys.readouterr()
    status = cli.main(
        ["suite", "--compare", str(small_suite / "suite.json"), "--results", str(path)]
    )
    out = capsys.readouterr().out
    assert status == 3
    assert "!! " + " ".join((planted["task"], planted["policy"], planted["condition"])) in out
    status = cli.main(["suite", "--compare", str(path), "--results", str(path)])
    assert status == 0 and "no regression" in capsys.readouterr().out


def test_update_reruns_the_selected_cells_and_keeps_the_rest(small_suite, tmp_path, capsys):
    folder = tmp_path / "suite"
    shutil.copytree(small_suite, folder)
    before = suite.load_suite(folder / "suite.json")
    rerun_key = ("rocket/gimbal", "scripted", "static_pad")
    planted = next(c for c in before["cells"] if suite.cell_key(c) == rerun_key)
    planted["success_rate"] = 0.123  # stands for an older result: the rerun must replace it
    (folder / "suite.json").write_text(json.dumps(before))
    argv = ["suite", "--tasks", "rocket/gimbal", "--policies", "baseline", "--conditions"]
    argv += ["static_pad", "--episodes", "2", "--out", str(folder), "--update"]
    assert cli.main(argv) == 0
    after = suite.load_suite(folder / "suite.json")
    jsonschema.validate(after, suite.SUITE_SCHEMA)
    assert [suite.cell_key(c) for c in after["cells"]] == [
        suite.cell_key(c) for c in before["cells"]
    ]
    for old_cell, new_cell in zip(before["cells"], after["cells"], strict=True):
        if suite.cell_key(old_cell) == rerun_key:
            assert new_cell["success_rate"] in (0.0, 0.5, 1.0)  # two real episodes
        else:
            assert new_cell == old_cell
    assert "| static_pad |" in (folder / "suite.md").read_text()
    argv[argv.index("2")] = "3"
    capsys.readouterr()
    assert cli.main(argv) == 2
    assert "cannot update a suite of episodes 2" in capsys.readouterr().err


def test_a_merged_policy_takes_its_place_beside_its_tasks_cells(small_suite):
    """Cells of a policy new to a suite (a newly shipped card's) go where a whole run puts
    them, after the task's cells of each condition, not after every other task."""
    whole = suite.load_suite(small_suite / "suite.json")
    last = [c for c in whole["cells"] if c["task"] == "rocket/gimbal"][-1]  # a run's last policy
    row = ("rocket/gimbal", last["policy"])
    old = copy.deepcopy(whole)
    old["cells"] = [c for c in whole["cells"] if (c["task"], c["policy"]) != row]
    new = copy.deepcopy(whole)
    new["cells"] = [c for c in whole["cells"] if (c["task"], c["policy"]) == row]
    assert len(old["cells"]) > len(new["cells"]) > 1
    merged = suite.merge(old, new)
    assert [suite.cell_key(c) for c in merged["cells"]] == [
        suite.cell_key(c) for c in whole["cells"]
    ]


def test_load_suite_rejects_other_files(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(EvaluationError, match="not a suite.json"):
        suite.load_suite(bad)
    bad.write_text(json.dumps({"schema": suite.SCHEMA, "schema_version": 99, "cells": []}))
    with pytest.raises(EvaluationError, match="version 99"):
        suite.load_suite(bad)
    with pytest.raises(EvaluationError, match="no suite results"):
        suite.load_suite(tmp_path / "missing.json")


def test_suite_bad_input_exits_2_in_one_line(capsys, tmp_path):
    for argv in (
        ["suite", "--tasks", "rocket/nope"],
        ["suite", "--episodes", "0"],
        ["suite", "--results", str(tmp_path / "x.json")],
        ["suite", "--tasks", ","],
    ):
        assert cli.main(argv) == 2, argv
        err = capsys.readouterr().err
        assert err.startswith("mjland: error: ") and err.count("\n") == 1, err


def test_workers_evaluate_the_same_cells_in_parallel(small_suite):
    """Two processes give the records one gives (but for the time taken), in the cells' order."""
    cells = suite.plan(["rocket/gimbal"], None, ["default", "static_pad"])
    parallel = suite.run_suite(cells, episodes=2, seed=7, workers=2)
    assert parallel["workers"] == 2
    serial = suite.load_suite(small_suite / "suite.json")
    timing = ("wall_s", "episodes_per_s")
    expected = [
        {k: v for k, v in c.items() if k not in timing}
        for c in serial["cells"]
        if c["task"] == "rocket/gimbal"
    ]
    got = [{k: v for k, v in c.items() if k not in timing} for c in parallel["cells"]]
    assert got == expected
    with pytest.raises(EvaluationError, match="workers"):
        suite.run_suite(cells, episodes=2, workers=0)

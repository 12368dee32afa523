"""The evaluation protocol: seeds, Wilson intervals, metric statistics, reports."""

from __future__ import annotations

import json

import numpy as np
import pytest

import mjland
from mjland import evaluation, tasks
from mjland.tasks.fingerprint import rollout_fingerprint


@pytest.mark.parametrize(
    "successes, trials, low, high",
    # Reference values of the Wilson score interval at z = 1.96.
    [
        (97, 100, 0.9155, 0.9897),
        (0, 10, 0.0, 0.2775),
        (10, 10, 0.7225, 1.0),
        (5, 10, 0.2366, 0.7634),
    ],
)
def test_wilson_interval_matches_reference_values(successes, trials, low, high):
    interval = evaluation.wilson_interval(successes, trials)
    assert interval == pytest.approx((low, high), abs=5e-4)


def test_summary_leaves_out_metrics_that_do_not_apply():
    stats = evaluation.summarize([1.0, None, 3.0], "s")
    assert stats["mean"] == 2.0 and stats["count"] == 2 and stats["unit"] == "s"
    assert evaluation.summarize([None], "s")["mean"] is None


def test_episode_i_can_be_rebuilt_alone_from_seed_plus_i():
    report = evaluation.evaluate("ship_landing/vertical", "pid", episodes=3, seed=20)
    third = report["per_episode"][2]
    env = mjland.load("ship_landing", "vertical", {"random": 22})
    alone = evaluation.run_episode(env, mjland.policies.resolve("pid", "ship_landing/vertical"), 22)
    assert third["seed"] == 22
    assert alone["outcome"]["time_to_land_s"] == third["time_to_land_s"]
    assert alone["outcome"]["hs_m"] == third["hs_m"]


def test_report_has_the_contracts_fields_and_is_json(tmp_path):
    report = evaluation.evaluate(
        "ship_landing/vertical", "pid", episodes=2, seed=7, task_kwargs={"sea_state": 4}
    )
    for key in (
        "task", "policy", "episodes", "seed", "task_kwargs", "success_rate", "success_ci95",
        "outcomes", "metrics", "per_episode", "versions", "fingerprint", "wall_s",
    ):  # fmt: skip
        assert key in report
    assert report["task_kwargs"] == {"sea_state": 4}
    assert set(report["metrics"]["time_to_land_s"]) >= {"mean", "median", "p95", "unit"}
    assert report["versions"]["mujoco"] == "4.0.1"
    paths = evaluation.write_report(report, tmp_path / "r.json")
    assert json.loads(paths[0].read_text())["fingerprint"] == report["fingerprint"]


def test_same_seed_gives_the_same_report():
    a = evaluation.evaluate("ship_landing/vertical", "random", episodes=2, seed=3)
    b = evaluation.evaluate("ship_landing/vertical", "random", episodes=2, seed=3)
    assert a["per_episode"] == b["per_episode"]


def test_random_policy_fails_where_pid_succeeds():
    random = evaluation.evaluate("ship_landing/vertical", "random", episodes=5, seed=0)
    pid = evaluation.evaluate("ship_landing/vertical", "pid", episodes=5, seed=0)
    assert random["success_rate"] < pid["success_rate"] == 1.0
    assert np.isfinite(random["metrics"]["return"]["mean"])


def test_fingerprint_is_eight_stable_hex_digits():
    digest = tasks.fingerprint("ship_landing", "vertical")
    fresh = mjland.load("ship_landing", "vertical", {"random": 0})
    assert digest == rollout_fingerprint(fresh)  # recomputed, not only cached
    assert len(digest) == 8 and int(digest, 16) >= 0


def test_every_task_has_its_own_fingerprint():
    digests = {tasks.fingerprint(domain, task) for domain, task in mjland.ALL_TASKS}
    assert len(digests) == len(mjland.ALL_TASKS)


@pytest.mark.parametrize(
    "changed", [{"mass_scale": 1.1}, {"reward": "plain"}, {"pad_speed": 0.3}], ids=str
)
def test_fingerprint_changes_when_the_behaviour_changes(changed):
    nominal = rollout_fingerprint(mjland.load("rocket", "gimbal", {"random": 0}))
    other = rollout_fingerprint(mjland.load("rocket", "gimbal", {"random": 0, **changed}))
    assert nominal != other

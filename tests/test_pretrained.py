"""The shipped policies: each loads by `--policy pretrained`, its card is complete and matches
today's task (fingerprint) and recipe, and the card's first episodes replay with the same
outcomes.

The full reproduction is the card's own command (`mjland eval TASK --policy pretrained
--episodes 100 --seed 7`, minutes per task); here three episodes per policy keep the suite fast
while a change to the task, the policy loading or the action hold would show in an outcome.
"""

import json

import pytest

import mjland
from mjland import evaluation, policies, tasks
from mjland.train import config, release, run

CARDS = sorted(release.PRETRAINED.glob("*.json"))
_REPLAYED = 3  # (episodes) per shipped policy

_CARD_KEYS = {
    "task",
    "recipe",
    "algorithm",
    "demonstrations",
    "frames",
    "training_seeds",
    "shipped_seed",
    "wall_clock_s",
    "machine",
    "versions",
    "fingerprint",
    "overrides",
    "evaluation",
    "target",
    "met",
}


def _card(path):
    return json.loads(path.read_text())


def test_a_policy_is_shipped():
    assert CARDS, "no pretrained policy in train/pretrained"


@pytest.mark.parametrize("path", CARDS, ids=[p.stem for p in CARDS])
def test_card_is_complete_and_matches_the_task(path):
    card = _card(path)
    assert set(card) >= _CARD_KEYS, _CARD_KEYS - set(card)
    domain, name = tasks.split_name(card["task"])
    assert (domain, name) in mjland.ALL_TASKS
    assert path.stem == release.card_stem(card["task"], card.get("variant"))
    assert card["fingerprint"] == tasks.fingerprint(domain, name), "task changed since the card"
    evaluated = card["evaluation"]
    low, high = evaluated["policy"]["success_ci95"]
    assert low - 1e-12 <= evaluated["policy"]["success_rate"] <= high + 1e-12  # float bounds
    assert len(evaluated["per_episode_success"]) == evaluated["episodes"]
    successes = evaluated["per_episode_success"].count("1")
    assert successes == round(evaluated["policy"]["success_rate"] * evaluated["episodes"])
    assert card["shipped_seed"] in card["training_seeds"]
    assert all(seed >= 2**30 for seed in card["training_seeds"])
    assert len(evaluated["seeds"]) == len(card["training_seeds"])
    results = release.RESULTS / path.stem
    assert (results / "learning_curve.png").is_file()
    assert len(list(results.glob("*.csv"))) >= len(card["training_seeds"])


@pytest.mark.parametrize("path", CARDS, ids=[p.stem for p in CARDS])
def test_the_cards_recipe_and_overrides_still_give_its_runs_config(path):
    """The recipe file reproduces the shipped run: a recipe edit that would change it fails."""
    card = _card(path)
    _, recipe = run.load_recipe(card["recipe"], card["overrides"])
    resolved = config.to_mapping(recipe)
    for section, values in card["recipe_config"].items():
        if not isinstance(values, dict):
            assert resolved[section] == values, section
            continue
        for key, value in values.items():
            if f"{section}.{key}" != "logger.dir":
                assert resolved[section][key] == value, f"{section}.{key}"


@pytest.mark.parametrize("path", CARDS, ids=[p.stem for p in CARDS])
def test_card_episodes_replay(path):
    card = _card(path)
    policy = policies.resolve(release.policy_spec(card.get("variant")), card["task"])
    assert isinstance(policy, policies.CheckpointPolicy)
    evaluated = card["evaluation"]
    report = evaluation.evaluate(card["task"], policy, episodes=_REPLAYED, seed=evaluated["seed"])
    replayed = "".join("1" if row["success"] else "0" for row in report["per_episode"])
    assert replayed == evaluated["per_episode_success"][:_REPLAYED]


@pytest.mark.parametrize("path", CARDS, ids=[p.stem for p in CARDS])
def test_a_variant_card_gives_nominal_and_randomised_success_of_every_contender(path):
    card = _card(path)
    if card.get("variant") is None:
        assert "robustness" not in card
        return
    robustness = card["robustness"]
    assert robustness["task_kwargs"] == {"dynamics": "wide", "sensing": "degraded"}
    contenders = {"pretrained:robust", "baseline"}
    if policies.pretrained_path(card["task"]).is_file():
        contenders.add("pretrained")
    assert set(robustness["success"]) == contenders
    for rows in robustness["success"].values():
        assert set(rows) == {"nominal", robustness["condition"]}
    nominal = robustness["success"]["pretrained:robust"]["nominal"]["success_rate"]
    assert nominal == card["evaluation"]["policy"]["success_rate"]  # the same episodes


def _report(success_rate, **metrics):
    stats = {name: {"mean": mean, "p95": p95} for name, (mean, p95) in metrics.items()}
    return {"success_rate": success_rate, "metrics": stats}


def test_a_target_holds_only_when_each_of_its_parts_does():
    pid = _report(0.99, time_to_land_s=(10.0, 14.0))
    good = _report(0.98, time_to_land_s=(8.0, 9.0), touchdown_vz_rel_mps=(0.5, 0.8))
    assert release.check_target("ship_landing/vertical", good, pid)["met"]
    slow = _report(0.99, time_to_land_s=(8.1, 9.0), touchdown_vz_rel_mps=(0.5, 0.7))
    hard = _report(0.99, time_to_land_s=(6.0, 9.0), touchdown_vz_rel_mps=(0.5, 0.81))
    missing = _report(1.0, time_to_land_s=(6.0, 9.0))
    rare = _report(0.97, time_to_land_s=(6.0, 9.0), touchdown_vz_rel_mps=(0.5, 0.7))
    for report in (slow, hard, missing, rare):
        assert not release.check_target("ship_landing/vertical", report, pid)["met"]
    assert release.check_target("intercept/depth_wide", good, pid) == {"target": None, "met": None}


def test_card_metrics_agree_to_float_rounding_and_no_further():
    """A card re-evaluated on another kind of CPU matches to the last digits, not beyond."""
    card = {
        "vz": {"mean": 0.5994113395071764, "median": 0.6, "p95": 0.65, "count": 100, "unit": "m/s"}
    }
    rounded = {"vz": {**card["vz"], "mean": 0.5994113356554188}}  # AVX2 beside AVX-512
    assert release.metrics_agree({"vz": {**card["vz"], "mean": 0.59941 * (1 + 8e-6)}}, card)
    assert release.metrics_agree(rounded, card)
    for changed in (
        {"vz": {**card["vz"], "mean": 0.6}},
        {"vz": {**card["vz"], "count": 99}},
        {"vz": {**card["vz"], "p95": None}},
        {**card, "tilt": card["vz"]},
    ):
        assert not release.metrics_agree(changed, card)
        assert not release.metrics_agree(card, changed)


@pytest.mark.parametrize(
    ("recipe", "overrides", "name", "demos"),
    [
        ("rocket_discrete_double", [], "Double DQN", False),
        ("rocket_discrete_per", ["loss.n_steps=3"], "Prioritized DQN, n-step 3", False),
        ("intercept_state_dqfd", [], "Double DQfD, n-step 10", True),
        (
            "rocket_gimbal_ddpg",
            ["loss.td3=true", "demonstrations.episodes=0", "demonstrations.bc_weight=0"],
            "TD3",
            False,
        ),
        ("rocket_gimbal_ddpg", [], "DDPGfD", True),
        ("ship_landing_vision_ddpg", [], "DAgger, then DDPGfD", True),
        ("rocket_gimbal_ppo", [], "PPO", False),
        ("ship_landing_vertical_sac", [], "SAC", False),
    ],
)
def test_a_card_names_its_algorithm(recipe, overrides, name, demos):
    _, cfg = run.load_recipe(recipe, overrides)
    assert release.algorithm(config.to_mapping(cfg)) == {"algorithm": name, "demonstrations": demos}


def test_a_new_release_re_evaluates_the_shipped_policys_row_of_the_variant_card(
    tmp_path, monkeypatch
):
    card = _card(release.PRETRAINED / "rocket_gimbal_robust.json")
    card["evaluation"].update(episodes=3, seed=7)  # three of the card's episodes
    card["robustness"]["success"]["pretrained"] = {"stale": True}
    (tmp_path / "rocket_gimbal_robust.json").write_text(json.dumps(card))
    monkeypatch.setattr(release, "PRETRAINED", tmp_path)
    shipped = policies.resolve("pretrained", "rocket/gimbal")
    nominal = evaluation.evaluate("rocket/gimbal", shipped, episodes=3, seed=7)

    assert release.refresh_robustness("rocket/discrete", nominal) == []  # no variant card
    assert release.refresh_robustness("rocket/gimbal", nominal) == ["rocket_gimbal_robust"]
    refreshed = _card(tmp_path / "rocket_gimbal_robust.json")
    randomised = evaluation.evaluate(
        "rocket/gimbal",
        shipped,
        episodes=3,
        seed=7,
        task_kwargs=dict(card["robustness"]["task_kwargs"]),
    )
    row = refreshed["robustness"]["success"]["pretrained"]
    assert row["nominal"]["success_rate"] == nominal["success_rate"]
    assert row["randomised"]["success_rate"] == randomised["success_rate"]
    assert row["randomised"]["success_ci95"] == list(randomised["success_ci95"])
    for name in ("pretrained:robust", "baseline"):  # the card's own rows stay
        assert refreshed["robustness"]["success"][name] == card["robustness"]["success"][name]

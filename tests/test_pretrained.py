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
    assert path.stem == card["task"].replace("/", "_")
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
    policy = policies.resolve("pretrained", card["task"])
    assert isinstance(policy, policies.CheckpointPolicy)
    evaluated = card["evaluation"]
    report = evaluation.evaluate(card["task"], policy, episodes=_REPLAYED, seed=evaluated["seed"])
    replayed = "".join("1" if row["success"] else "0" for row in report["per_episode"])
    assert replayed == evaluated["per_episode_success"][:_REPLAYED]

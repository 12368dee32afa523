"""reward=potential: potential-based shaping telescopes and leaves outcomes alone.

For every task whose domain offers it: over an episode that ends, the discounted sum of the
shaping terms equals -Phi(s_0) (Phi = 0 after a terminal) for any actions; the reward is the
shaping plus a terminal +-1 or 0 on the last step only; and the same seed and actions give
the same outcome as the paper's reward.
"""

from __future__ import annotations

import numpy as np
import pytest

from mjland import tasks
from mjland.tasks import shaping
from mjland.tasks.rocket import worlds
from mjland.tasks.ship_landing import worlds as ship_worlds

SHAPED = [
    (domain, task)
    for domain, task in tasks.ALL_TASKS
    if "reward" in tasks.kwarg_values(domain, task)
    and "potential" in tasks.kwarg_values(domain, task)["reward"].choices
]
_IDS = [f"{domain}/{task}" for domain, task in SHAPED]
_DISCOUNT = 0.97


def _episode(domain, task, reward, seed, step_cost=0.0, discount=_DISCOUNT):
    """Runs one episode of random actions; returns rewards, shaping terms, Phi(s_0), outcome
    and whether it ended in a terminal (discount 0)."""
    kwargs = {"random": seed, "reward": reward}
    if reward == "potential":
        kwargs.update(discount=discount, step_cost=step_cost)
    limit = 200.0 if domain == "intercept" else 40.0  # intercept: 1 s actions, 200 at most
    env = tasks.load(domain, task, kwargs, {"time_limit": limit})
    spec, random = env.action_spec(), np.random.RandomState(seed)
    time_step = env.reset()
    rewards, terms, phi_start = [], [], None
    while not time_step.last():
        if hasattr(spec, "num_values"):
            action = random.randint(spec.num_values)
        else:
            action = random.uniform(spec.minimum, spec.maximum, spec.shape)
        time_step = env.step(action)
        shaper = env.task.worlds.shaper
        if shaper is not None:
            phi_start = float(shaper.before[0]) if phi_start is None else phi_start
            terms.append(float(shaper.terms[0]))
        rewards.append(float(time_step.reward))
    outcome = env.task.outcome(env.physics)
    env.close()
    return np.array(rewards), np.array(terms), phi_start, outcome, time_step.discount == 0.0


@pytest.mark.parametrize(("seed", "discount"), [(0, _DISCOUNT), (1, _DISCOUNT), (2, 1.0)])
@pytest.mark.parametrize("domain, task", SHAPED, ids=_IDS)
def test_the_shaping_telescopes_over_an_episode(domain, task, seed, discount):
    """Also at discount 1, where the terms are plain differences Phi(s') - Phi(s)."""
    rewards, terms, phi_start, _, terminated = _episode(
        domain, task, "potential", seed, discount=discount
    )
    assert terminated, "random actions should end the episode before its time limit"
    assert -1.0 < phi_start < 0.0
    discounted = np.dot(discount ** np.arange(len(terms)), terms)
    np.testing.assert_allclose(discounted, -phi_start, rtol=0, atol=1e-9)
    terminal = rewards - terms
    np.testing.assert_allclose(terminal[:-1], 0.0, atol=1e-12)
    assert terminal[-1] in (-1.0, 0.0, 1.0)


@pytest.mark.parametrize("domain, task", SHAPED, ids=_IDS)
def test_a_step_cost_adds_its_discounted_sum_and_nothing_else(domain, task):
    _, terms, phi_start, _, terminated = _episode(domain, task, "potential", 0, step_cost=0.01)
    assert terminated
    discounts = _DISCOUNT ** np.arange(len(terms))
    expected = -phi_start - 0.01 * discounts.sum()
    np.testing.assert_allclose(np.dot(discounts, terms), expected, rtol=0, atol=1e-9)


@pytest.mark.parametrize("domain, task", SHAPED, ids=_IDS)
def test_the_shaped_reward_leaves_the_outcome_alone(domain, task):
    paper = tasks.variant(domain, task).config.reward
    shaped = _episode(domain, task, "potential", 3)[3]
    original = _episode(domain, task, paper, 3)[3]
    assert shaped == original


@pytest.mark.parametrize(
    "excess, expected", [(-0.2, 0.75), (0.0, 0.75), (1.0, 0.375), (2.0, 0.0), (5.0, 0.0)]
)
def test_a_graded_crash_gives_back_less_the_farther_outside_the_landing_limits(excess, expected):
    back = shaping.graded_crash(np.array([excess, np.nan]), grading=0.75)
    np.testing.assert_allclose(back, [expected, 0.0])  # NaN: no touchdown (out of bounds)


def _rocket_cut(observation):
    return 0 if observation["rocket"][1] < 0.3 else None  # engines off for the last 0.3 m


def _ship_cut(observation):
    low = observation["relative_height"][0] < 0.15  # rotors off for the last 0.15 m
    return np.array([-1.0, 0.0, 0.0, 0.0]) if low else None


@pytest.mark.parametrize(
    ("domain", "task", "kwargs", "cut", "excess_of"),
    [
        ("rocket", "discrete", {"random": 2}, _rocket_cut, worlds.landing_excess),
        (
            "ship_landing",
            "full",
            {"random": 4, "sea_state": 2},
            _ship_cut,
            ship_worlds.landing_excess,
        ),
    ],
    ids=["rocket", "ship_landing"],
)
def test_crash_grading_changes_only_a_crashs_terminal_reward(domain, task, kwargs, cut, excess_of):
    """The same crashing episode (the baseline with its thrust cut just over the pad or
    deck): the graded penalty is -1 plus what landing_excess earns back, every other step
    identical, and the outcome the same."""

    def run(grading):
        options = {**kwargs, "reward": "potential", "crash_grading": grading}
        env = tasks.load(domain, task, options)
        pilot = tasks.baseline(domain, task)
        time_step, rewards = env.reset(), []
        pilot.reset(env, kwargs["random"])
        while not time_step.last():
            action = cut(time_step.observation)
            action = pilot(time_step.observation) if action is None else action
            time_step = env.step(action)
            rewards.append(time_step.reward)
        excess = float(excess_of(env.task.worlds.values)[0])
        outcome = env.task.outcome(env.physics)
        env.close()
        return np.array(rewards), outcome, excess

    plain, outcome, excess = run(0.0)
    graded, graded_outcome, _ = run(0.5)
    assert outcome == graded_outcome and outcome["reason"] == "crashed"
    np.testing.assert_array_equal(plain[:-1], graded[:-1])
    assert 0.0 < excess < 2.0  # a near miss: some of the penalty comes back
    back = 0.5 * (1.0 - excess / 2.0)
    assert graded[-1] - plain[-1] == pytest.approx(back, abs=1e-12)


def _pid_episode(touchdown_shaping=0.0):
    """The full task's PID landing under reward=potential: its rewards and clearances."""
    options = {"random": 5, "sea_state": 4, "reward": "potential", "discount": 1.0}
    env = tasks.load("ship_landing", "full", {**options, "touchdown_shaping": touchdown_shaping})
    pilot = tasks.baseline("ship_landing", "full")
    time_step = env.reset()
    pilot.reset(env, options["random"])
    rewards, clearances = [], [float(time_step.observation["relative_height"][0])]
    while not time_step.last():
        time_step = env.step(pilot(time_step.observation))
        rewards.append(float(time_step.reward))
        clearances.append(float(time_step.observation["relative_height"][0]))
    outcome = env.task.outcome(env.physics)
    env.close()
    return np.array(rewards), np.array(clearances), outcome


def test_touchdown_shaping_changes_the_shaping_only_near_the_deck():
    """The same PID landing with and without touchdown_shaping=3: the same outcome, the same
    reward at every step that starts and ends more than 3 m above the deck, a different one
    below, and the same total (both telescope from the same start to the same landing)."""
    plain, clearances, outcome = _pid_episode()
    near, near_clearances, near_outcome = _pid_episode(touchdown_shaping=3.0)
    assert outcome == near_outcome and outcome["reason"] == "landed"
    np.testing.assert_array_equal(clearances, near_clearances)
    high = (clearances[:-1] > 3.0) & (clearances[1:] > 3.0)
    assert high.sum() > 10 and (~high).sum() > 10
    np.testing.assert_array_equal(plain[high], near[high])
    assert not np.allclose(plain[~high], near[~high])
    assert plain.sum() == pytest.approx(near.sum(), abs=1e-9)

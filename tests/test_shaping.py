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

SHAPED = [
    (domain, task)
    for domain, task in tasks.ALL_TASKS
    if "reward" in tasks.kwarg_values(domain, task)
    and "potential" in tasks.kwarg_values(domain, task)["reward"].choices
]
_IDS = [f"{domain}/{task}" for domain, task in SHAPED]
_DISCOUNT = 0.97


def _episode(domain, task, reward, seed, step_cost=0.0):
    """Runs one episode of random actions; returns rewards, shaping terms, Phi(s_0), outcome
    and whether it ended in a terminal (discount 0)."""
    kwargs = {"random": seed, "reward": reward}
    if reward == "potential":
        kwargs.update(discount=_DISCOUNT, step_cost=step_cost)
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


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("domain, task", SHAPED, ids=_IDS)
def test_the_shaping_telescopes_over_an_episode(domain, task, seed):
    rewards, terms, phi_start, _, terminated = _episode(domain, task, "potential", seed)
    assert terminated, "random actions should end the episode before its time limit"
    assert -1.0 < phi_start < 0.0
    discounted = np.dot(_DISCOUNT ** np.arange(len(terms)), terms)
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

"""Potential-based reward shaping over N worlds (Ng, Harada and Russell 1999).

A domain's reward=potential pays its terminal reward plus F = gamma Phi(s') - Phi(s) on each
control step, where Phi is the domain's potential of a state and gamma the learner's discount
(the task kwarg `discount`). Phi is taken as 0 once an episode has ended, so the discounted
sum of F over an episode telescopes to gamma^T Phi(s_T) - Phi(s_0) (s_T the state at a time
limit, or 0 after a terminal) whatever the actions: shaping adds the same to every policy's
return from a state and leaves the optimal policy unchanged, while the learner sees progress
towards the goal at every step instead of a terminal reward discounted to almost nothing.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from mjland.tasks import base, options


class Shaping:
    """The shaping terms of N worlds: `start` at the beginning of a control step with Phi of
    the state, `finish` at its end with Phi of the new state; `terms` then holds F (N,), less
    `step_cost` for each world that was running.

    The step cost (the kwarg `step_cost`, 0 by default) is the one part that is not shaping:
    it changes the best policy, towards ending sooner. It is there for tasks whose learners
    settle on waiting: at a time limit that bootstraps, waiting forever is worth -Phi(s_0)
    and a success T steps away only gamma^T more, which a learner that has crashed more often
    than it has landed does not see; a cost c per step makes waiting worth c / (1 - gamma)
    less.
    """

    def __init__(self, num_worlds: int, discount: float, step_cost: float = 0.0) -> None:
        self.discount, self.step_cost = discount, step_cost
        self.before = np.zeros(num_worlds)  # Phi(s) at the start of the control step
        self.terms = np.zeros(num_worlds)  # F of the last control step

    def start(self, phi: np.ndarray) -> None:
        """Records Phi(s) (N,) at the start of a control step."""
        self.before = np.asarray(phi, dtype=float).copy()

    def finish(self, phi: np.ndarray, running: np.ndarray, was_running: np.ndarray) -> None:
        """Computes F from Phi(s') (N,); worlds whose episode ended this step take Phi = 0,
        worlds that were not running get F = 0."""
        after = np.where(running, phi, 0.0)
        shaped = self.discount * after - self.before - self.step_cost
        self.terms = np.where(was_running, shaped, 0.0)


def saturated(terms: Mapping[str, np.ndarray], weights: Mapping[str, float]) -> np.ndarray:
    """Returns a potential (N,) from distances to the goal, each already over its scale:
    -sum(w * x / (1 + x)). Saturation keeps every state (a fall at 20 m/s) above -sum(w), so
    with weights summing to 1 no shaping step outweighs the terminal +-1."""
    return -sum(weights[name] * value / (1.0 + value) for name, value in terms.items())


_NEUTRAL = base.reason_table(("running", "timeout"))  # endings that pay nothing


def terminal_reward(
    reason: np.ndarray, excess: np.ndarray | None = None, grading: float = 0.0
) -> np.ndarray:
    """Returns reward=potential's terminal part (N,) from reasons (indices into base.REASONS):
    +1 for a success, -1 for any other ending but a timeout, 0 while running or at a timeout.
    With `crash_grading` (`grading` > 0), a crash gives back graded_crash of its touchdowns'
    `excess` over the landing limits (landing_excess)."""
    success = base.SUCCESS_TABLE[reason]
    neutral = _NEUTRAL[reason]
    terminal = np.where(success, 1.0, np.where(neutral, 0.0, -1.0))
    if grading > 0 and excess is not None:
        crashed = reason == base.REASON_INDEX["crashed"]
        terminal = terminal + np.where(crashed, graded_crash(excess, grading), 0.0)
    return terminal


GRADED_SPAN = 2.0  # (-) crash_grading: excess over the limits at which nothing is given back


def graded_crash(excess: np.ndarray, grading: float) -> np.ndarray:
    """Returns what reward=potential gives back of a crash's -1 (N,): `grading` for a
    touchdown just outside the landing limits (`excess`: its largest ratio to a limit, minus
    1), falling linearly to 0 at three times them (0 without a touchdown: NaN)."""
    return grading * np.nan_to_num(1.0 - np.clip(excess / GRADED_SPAN, 0.0, 1.0), nan=0.0)


def landing_excess(values: Mapping[str, np.ndarray], limits: Mapping[str, float]) -> np.ndarray:
    """Returns how far outside the landing limits touchdowns were (N,): the largest of the
    touchdown values (a domain's `values`, by name) over their limits, minus 1 (<= 0 inside;
    NaN: no touchdown)."""
    return np.stack([values[name] / limit for name, limit in limits.items()]).max(axis=0) - 1.0


def crash_grading_option() -> Any:
    """Declares a domain Config's `crash_grading` kwarg (reward=potential)."""
    return options.option(
        0.0,
        "reward=potential: a touchdown just outside the landing limits costs 1 - this, one "
        "three times outside them or more the full 1 (0: every crash costs 1)",
        options.Values(float, 0.0, 1.0),
    )


def step_cost_option() -> Any:
    """Declares a domain Config's `step_cost` kwarg: reward=potential's cost per control step."""
    return options.option(
        0.0,
        "reward=potential: a cost per control step, which favours ending sooner (0: none)",
        options.Values(float, 0.0, 1.0),
    )


def discount_option() -> Any:
    """Declares a domain Config's `discount` kwarg, the learner's discount its shaping uses."""
    return options.option(
        0.99,
        "reward=potential: the learner's discount, which its shaping must share",
        options.Values(float, 0.0, 1.0),
    )

"""The shipboard landing paper on mjland: its Table 3 and Figs. 5-9 on ship_landing/vertical.

Table 3 (mean time to land, below 5 m and over the whole descent, PID against the learned
policy) from the card episodes; Fig. 6 (learning curves of the sparse, distance and scaled
rewards, three seeds each, beside mjland's potential reward); Fig. 7 (trajectories below 5 m
over the heaving deck, PID and the policy on the same episodes); Fig. 8 (touchdown relative
vertical velocity); Fig. 9 (vehicle against deck vertical velocity at touchdown); Fig. 5
(significant wave height per sea state from the synthesis); success per sea state 0-9.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mjland import policies, tasks
from mjland.evaluation import plots
from mjland.evaluation.batched import evaluate_fastest
from mjland.evaluation.reproduce.common import (
    Context,
    Training,
    quick_overrides,
    success_text,
)
from mjland.sim import waves

PAPER = {
    "title": "Shipboard landing: DDPG against a PID on a heaving deck",
    "source": "the shipboard landing paper (docs/papers.md): a reward design for vertical drone "
    "landing on a heaving shipborne platform, trained with DDPG",
}
# Its Table 3: mean time to land (s).
NUMBERS = {
    "time_to_land_below_5m_s": {"PID": 27.830, "DDPG": 6.470},
    "time_to_land_s": {"PID": 35.402, "DDPG": 11.030},
}
TASK = "ship_landing/vertical"
RECIPE = "ship_landing_vertical_ddpg"  # the shipped policy's recipe (TD3, reward=potential)
REWARDS = ("sparse", "distance", "scaled", "potential")  # the paper's three, then mjland's
SEEDS = (1073741824, 1074741824, 1075741824)
_TRACED = 3  # (-) episodes whose trajectories Fig. 7 draws
_TRACED_SEA = 5  # WMO code of Fig. 7's episodes: a rough sea, so the deck heaves
_BELOW = 5.0  # (m) Fig. 7 and Table 3's "below 5 m"
_WAVE_DRAWS = 24  # (-) sea draws per WMO code for Fig. 5
_WAVE_SECONDS = 1200.0  # (s) of synthesized elevation per draw
_WHY_REWARD = {
    "paper": "The paper shows curves, not numbers. Its constants are not given, so these are "
    "mjland's forms of its rewards (docs/domains.md); with TD3 at 0.1 s and gamma 0.98 none "
    "led to a landing in the recipe's 150k frames.",
    "potential": "mjland's reward, not in the paper: the terminal +-1 with potential-based "
    "shaping (the shipped policy's).",
}
_WHY = {
    "pid": "The paper gives neither its PID's gains nor its start height. mjland's PID "
    "tracks the deck's heave (rate feed-forward) on a descent-rate schedule, from a 15 m start "
    "(tasks/ship_landing/baseline.py): a stronger baseline.",
    "policy": "mjland's policy is TD3 on reward=potential acting every 0.1 s (the paper: DDPG "
    "on its own reward), flying MuJoCo dynamics with a 0.03 s motor lag, drag and contacts.",
    "ratio": "Both the baseline and the learner differ (rows above); the learner's lead over "
    "the PID is the comparable part.",
}


def trainings(mode: str) -> list[Training]:
    """Returns the runs the report needs: each reward of Fig. 6 on three seeds, all with the
    shipped recipe (TD3, actions every 0.1 s); the potential runs are the shipped policy's."""
    quick = quick_overrides(TASK) if mode == "quick" else []
    runs = []
    for reward in REWARDS:
        kwargs = (
            "{reward: potential, discount: 0.98}"
            if reward == "potential"
            else (f"{{reward: {reward}}}")
        )
        for seed in SEEDS:
            overrides = (f"env.task_kwargs={kwargs}", f"seed={seed}", *quick)
            runs.append(Training(f"reward_{reward}-seed{seed}", RECIPE, overrides))
    return runs


def _learned_policy(context: Context) -> tuple[str, str]:
    """Returns (policy spec, its description): the shipped one, or the best potential run."""
    if context.mode == "committed":
        return "pretrained", "the shipped policy (train/pretrained/ship_landing_vertical.json)"
    label = f"reward_potential-seed{SEEDS[0]}"
    return context.policies[label], f"the {label} run trained for this report"


def _trace(policy: str, seed: int) -> dict[str, np.ndarray]:
    """Runs one episode at Fig. 7's sea state; returns time, deck heave and the gear's height
    above the deck's mean level."""
    env = tasks.load("ship_landing", "vertical", {"random": seed, "sea_state": _TRACED_SEA})
    resolved = policies.resolve(policy, TASK)
    try:
        time_step = env.reset()
        resolved.reset(env, seed)
        rows = []
        while True:
            observation = time_step.observation
            deck = float(observation["deck_heave"][0])
            rows.append((deck, deck + float(observation["relative_height"][0])))
            if time_step.last():
                break
            time_step = env.step(resolved(observation))
        dt = env.control_timestep()
    finally:
        env.close()
    deck, gear = np.array(rows).T
    return {"t": np.arange(len(deck)) * dt, "deck": deck, "gear": gear}


def _below(trace: dict[str, np.ndarray]) -> slice:
    """Returns the steps from the gear's first coming within 5 m of the deck to the end."""
    below = np.flatnonzero(trace["gear"] - trace["deck"] <= _BELOW)
    return slice(int(below[0]) if below.size else len(trace["t"]), None)  # empty if never


def _wave_heights() -> tuple[list[str], list[tuple[float, float]], list[list[float]]]:
    """Returns, per WMO code, its Hs range and the 4 std of synthesized elevations."""
    random = np.random.RandomState(0)
    t = np.arange(0.0, _WAVE_SECONDS, 0.1) + 10.0  # after the start-up ramp
    categories, ranges, measured = [], [], []
    for code, state in waves.SEA_STATES.items():
        heights = []
        for _ in range(_WAVE_DRAWS):
            _, hs, tp = waves.draw_sea_state(random, sea_state=code)
            profile = waves.synthesize(random, hs, tp)
            elevation = profile.position(t)
            heights.append(float(4.0 * np.std(elevation)))
        categories.append(str(code))
        ranges.append(state.hs_range)
        measured.append(heights)
    return categories, ranges, measured


def _mean(report: dict[str, Any], metric: str) -> float | None:
    return report["metrics"][metric]["mean"]


def build(context: Context) -> dict[str, Any]:
    """Evaluates, compares and draws; returns the report's rows, tables and notes."""
    episodes, seed = context.episodes, context.seed
    learned, described = _learned_policy(context)
    pid = evaluate_fastest(TASK, "pid", episodes, seed, progress=context.progress)
    policy = evaluate_fastest(TASK, learned, episodes, seed, progress=context.progress)
    rows = []
    for metric, label in (
        ("time_to_land_below_5m_s", "mean time to land below 5 m"),
        ("time_to_land_s", "mean time to land, whole descent"),
    ):
        ours = {"PID": _mean(pid, metric), "DDPG": _mean(policy, metric)}
        for who, key in (("PID", "pid"), ("DDPG", "policy")):
            name = "PID" if who == "PID" else "learned policy (paper: DDPG)"
            rows.append(
                {
                    "quantity": f"Table 3: {label}, {name}",
                    "paper": NUMBERS[metric][who],
                    "mjland": ours[who],
                    "unit": "s",
                    "why": _WHY[key],
                }
            )
        paper_ratio = NUMBERS[metric]["DDPG"] / NUMBERS[metric]["PID"]
        ratio = ours["DDPG"] / ours["PID"] if ours["DDPG"] and ours["PID"] else None
        rows.append(
            {
                "quantity": f"Table 3: {label}, learned / PID",
                "paper": round(paper_ratio, 3),
                "mjland": None if ratio is None else round(ratio, 3),
                "unit": "",
                "why": _WHY["ratio"],
            }
        )
    for who, report in (("PID", pid), ("learned policy", policy)):
        rows.append(
            {
                "quantity": f"landing success, {who}",
                "paper": None,
                "mjland": success_text(report),
                "why": "the paper reports no success rate",
            }
        )

    groups = {
        reward: [
            context.curves[f"reward_{reward}-seed{s}"]
            for s in SEEDS
            if f"reward_{reward}-seed{s}" in context.curves
        ]
        for reward in REWARDS
    }
    groups = {reward: histories for reward, histories in groups.items() if histories}
    for reward, histories in groups.items():
        finals = [h["eval/success_rate"][-1][1] for h in histories if h.get("eval/success_rate")]
        rows.append(
            {
                "quantity": f"Fig. 6: last evaluation's success, {reward} reward "
                f"(mean of {len(finals)} seeds)",
                "paper": None,
                "mjland": f"{np.mean(finals):.0%}" if finals else None,
                "why": _WHY_REWARD.get(reward, _WHY_REWARD["paper"]),
            }
        )
    if groups:
        plots.seed_bands(
            groups,
            (
                ("eval/success_rate", "evaluation success rate (eval seeds)"),
                ("train/success_rate", "training episodes landed"),
            ),
            context.figure(
                "fig6_rewards.png",
                "Fig. 6: learning curves of the paper's sparse, "
                "distance and scaled rewards and mjland's potential reward (TD3, "
                "three seeds each)",
            ),
            "ship_landing/vertical: rewards compared",
        )

    panels = {}
    compared = (("PID", "pid"), ("learned", learned))
    for i in range(min(_TRACED, episodes)):
        runs = {label: _trace(spec, seed + i) for label, spec in compared}
        lines = {}
        for label, run in runs.items():
            steps = _below(run)
            lines[label] = (run["t"][steps], run["gear"][steps])
        longest = max(runs.values(), key=lambda run: len(run["t"]))  # the same sea in both
        first = min(min(_below(run).start for run in runs.values()), len(longest["t"]) - 1)
        lines["deck heave"] = (longest["t"][first:], longest["deck"][first:])
        panels[f"episode seed {seed + i}"] = lines
    plots.traces(
        panels,
        context.figure(
            "fig7_trajectories.png",
            "Fig. 7: the gear's height over the deck's mean "
            "level from 5 m above the deck to touchdown, PID and the learned policy "
            f"on the same episodes at sea state {_TRACED_SEA}, with the deck's heave",
        ),
        "ship_landing/vertical: the last 5 m",
        "time (s)",
        "height (m)",
    )

    def per_episode(report: dict[str, Any], key: str) -> list[float]:
        return [row[key] for row in report["per_episode"] if row.get(key) is not None]

    plots.histograms(
        {
            "PID": per_episode(pid, "touchdown_vz_rel_mps"),
            "learned": per_episode(policy, "touchdown_vz_rel_mps"),
        },
        context.figure(
            "fig8_touchdown_speed.png",
            "Fig. 8: vertical speed relative to the deck at touchdown (landing limit 1 m/s)",
        ),
        "touchdown |vz_rel|",
        "m/s",
    )
    plots.scatter(
        {
            label: (
                per_episode(report, "touchdown_deck_vz_mps"),
                per_episode(report, "touchdown_vz_mps"),
            )
            for label, report in (("PID", pid), ("learned", policy))
        },
        context.figure(
            "fig9_velocities.png",
            "Fig. 9: the vehicle's vertical velocity against "
            "the deck's at touchdown (world frame, signed; on the line they match)",
        ),
        "vehicle vs deck at touchdown",
        "deck vz (m/s)",
        "vehicle vz (m/s)",
    )
    categories, ranges, measured = _wave_heights()
    plots.ranges_and_points(
        categories,
        ranges,
        measured,
        context.figure(
            "fig5_wave_heights.png",
            "Fig. 5: significant wave height (4 std of the "
            f"elevation over {_WAVE_SECONDS:.0f} s) of {_WAVE_DRAWS} synthesized seas "
            "per WMO code, beside the code's range",
        ),
        "JONSWAP synthesis per sea state",
        "Hs (m)",
        "WMO range",
        "synthesized",
    )

    table, bars = [], {"PID": [], "learned": []}
    for code in waves.SEA_STATES:
        cells = []
        for label, spec in (("PID", "pid"), ("learned", learned)):
            report = evaluate_fastest(TASK, spec, episodes, seed, {"sea_state": code})
            low, high = report["success_ci95"]
            bars[label].append((str(code), report["success_rate"], low, high))
            cells.append(success_text(report))
        table.append([code, waves.SEA_STATES[code].description, *cells])
    plots.success_bars(
        {TASK: bars},
        context.figure(
            "success_per_sea_state.png", "Success per WMO sea state (the default draws codes 0-6)"
        ),
        "ship_landing/vertical per sea state",
    )
    return {
        "rows": rows,
        "tables": [
            {
                "title": "Success per sea state",
                "columns": ["WMO code", "sea", "PID", "learned"],
                "rows": table,
            }
        ],
        "notes": [
            f"The learned policy is {described}. Time to land counts from the episode's "
            "start (whole descent) or from the first moment the gear is within 5 m of "
            "the deck, over landed episodes."
        ],
    }

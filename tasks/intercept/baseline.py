"""intercept: the scripted A* pursuit over the five actions (also the DQfD demonstrator).

A baseline is a policy (mjland.policies): `reset(env, seed)` at each episode start, then
`__call__(observation) -> action`. The pursuit reads the episode's state from the env
(privileged): the controller's reference, the target and the obstacle layout.
"""

from __future__ import annotations

import heapq
import math
from typing import Any

import numpy as np

from mjland.tasks.intercept import arena
from mjland.tasks.intercept.config import (
    CLIMB_SPEED,
    FORWARD_SPEED,
    GEOFENCE_HIGH,
    GEOFENCE_LOW,
    TURN_LEFT,
    TURN_RIGHT,
)


class InterceptPursuit:
    """Scripted pursuit for every intercept task: the fewest actions to the target (A* search).

    Privileged: reads where the inner controller's reference comes to rest and its heading,
    the target's position and velocity, the obstacles and the geofence. It searches over the five
    actions with their nominal effect (forward 2 m along the heading, left +30 deg, right
    -25 deg, up / down 1 m) for the shortest sequence whose path passes within 0.7 m of the
    aim point, keeping 0.8 m from obstacles and 0.5 m inside the geofence. The aim point leads
    a moving target by its velocity times the time to get there. It replans every action,
    except that a plan towards a still target is followed while the pursuer keeps to it. It is
    also the DQfD demonstrator.
    """

    name = "scripted"
    _GOAL_RADIUS = 0.7  # (m) the path must pass this close to the aim (the catch radius is 1 m)
    _OBSTACLE_CLEARANCE = 0.8  # (m) path to obstacle surfaces: airframe, tracking, corner cuts
    _FENCE_CLEARANCE = 0.5  # (m) path inside the geofence
    _CLOSING_SPEED = 1.5  # (m/s) assumed approach speed, for leading a moving target
    _MAX_LEAD = 5.0  # (s)
    _HEADING_STEP = math.radians(5.0)  # (rad) turns of +30 and -25 deg are 6 and -5 steps
    _TURN_STEPS = {1: 6, 2: -5}  # action -> heading steps
    _SAMPLE = 0.25  # (m) spacing of the collision checks along a move
    _MAX_EXPANSIONS = 1000  # (-) search nodes per plan
    _HEURISTIC_WEIGHT = 1.2  # (-) > 1 trades optimality for speed

    def __init__(self) -> None:
        self._env: Any = None
        self._plan: list[tuple[int, np.ndarray, float]] = []
        self._plan_aim = np.full(3, np.inf)
        self._clearance_cache: dict[tuple, np.ndarray] = {}

    def reset(self, env: Any, seed: int | None) -> None:
        """Remembers the env (its physics is read every action) and forgets the plan."""
        self._env = env
        self._plan, self._plan_aim = [], np.full(3, np.inf)
        # Obstacles stand still within an episode: (position, heading) -> which moves are clear.
        self._clearance_cache = {}

    def __call__(self, observation: dict) -> np.ndarray:
        physics = self._env.physics
        start = physics.settle_position()
        heading = physics.commanded_heading()
        target, velocity = physics.target_position(), physics.target_velocity()
        lead = min(np.linalg.norm(target - start) / self._CLOSING_SPEED, self._MAX_LEAD)
        margin = self._FENCE_CLEARANCE
        aim = np.clip(
            target + velocity * lead,
            GEOFENCE_LOW + margin,
            GEOFENCE_HIGH - margin,
        )
        if (
            self._plan
            and not velocity.any()
            and np.allclose(aim, self._plan_aim, atol=1e-6)
            and np.allclose(start, self._plan[0][1], atol=0.05)
            and abs(heading - self._plan[0][2]) < 1e-6
        ):
            return np.array(self._plan.pop(0)[0])
        self._plan = self._search(start, heading, aim, self._env.task.draw.obstacles)
        self._plan_aim = aim
        return np.array(self._plan.pop(0)[0] if self._plan else 0)

    # -- Search. ------------------------------------------------------------------------------

    def _move(self, position: np.ndarray, heading: float, action: int) -> np.ndarray:
        if action == 0:
            step = FORWARD_SPEED * np.array([math.cos(heading), math.sin(heading), 0.0])
        else:
            step = np.array([0.0, 0.0, CLIMB_SPEED * (1.0 if action == 3 else -1.0)])
        return position + step

    def _heuristic(self, position: np.ndarray, heading: float, aim: np.ndarray) -> float:
        """Returns a lower bound (about) on the actions left: forwards, climbs and turns."""
        offset = aim - position
        horizontal = math.hypot(offset[0], offset[1])
        radius = self._GOAL_RADIUS
        forwards = max(math.ceil((horizontal - radius) / FORWARD_SPEED), 0)
        climbs = max(math.ceil((abs(offset[2]) - radius) / CLIMB_SPEED), 0)
        turns = 0
        if horizontal > radius:
            bearing = math.remainder(math.atan2(offset[1], offset[0]) - heading, math.tau)
            tolerance = math.asin(radius / horizontal)
            excess = abs(bearing) - tolerance
            if excess > 0:
                turn = TURN_LEFT if bearing > 0 else TURN_RIGHT
                turns = math.ceil(excess / turn)
        return forwards + climbs + turns

    def _clear(self, starts: np.ndarray, ends: np.ndarray, layout: Any) -> np.ndarray:
        """Returns which straight moves (K, 3) -> (K, 3) keep their clearances (K,).

        A move that starts too close to an obstacle or the geofence may still back away: it
        only has to keep what clearance it started with.
        """
        count = int(math.ceil(np.linalg.norm(ends[0] - starts[0]) / self._SAMPLE))
        fractions = np.linspace(0.0, 1.0, count + 1)
        points = starts[:, None, :] + fractions[None, :, None] * (ends - starts)[:, None, :]
        obstacle = arena.obstacle_distance(points.reshape(1, -1, 3), layout)
        obstacle = obstacle.reshape(len(starts), count + 1)
        fence = arena.geofence_margins(points.reshape(-1, 3)).min(axis=1)
        fence = fence.reshape(len(starts), count + 1)
        need_obstacle = np.minimum(obstacle[:, :1], self._OBSTACLE_CLEARANCE) - 0.05
        need_fence = np.minimum(fence[:, :1], self._FENCE_CLEARANCE) - 0.05
        return np.all(obstacle[:, 1:] >= need_obstacle, axis=1) & np.all(
            fence[:, 1:] >= need_fence, axis=1
        )

    def _reaches(self, start: np.ndarray, end: np.ndarray, aim: np.ndarray) -> bool:
        """Returns whether the straight move start -> end passes within the goal radius."""
        segment = [e - s for s, e in zip(start, end, strict=True)]
        to_aim = [a - s for s, a in zip(start, aim, strict=True)]
        length = sum(c * c for c in segment)
        t = min(max(sum(a * b for a, b in zip(to_aim, segment, strict=True)) / length, 0.0), 1.0)
        miss = [a - t * c for a, c in zip(to_aim, segment, strict=True)]
        return math.sqrt(sum(c * c for c in miss)) <= self._GOAL_RADIUS

    def _search(
        self, start: np.ndarray, heading: float, aim: np.ndarray, layout: Any
    ) -> list[tuple[int, np.ndarray, float]]:
        """Returns [(action, command position before it, heading before it), ...] to the aim."""
        if np.linalg.norm(aim - start) <= self._GOAL_RADIUS:
            return []
        # Nodes: position, heading steps from `heading`, parent index, action from the parent.
        nodes: list[tuple[np.ndarray, int, int, int]] = [(start, 0, -1, -1)]
        frontier = [(self._heuristic(start, heading, aim), 0, 0)]  # (f, g, node)
        seen = set()
        best, best_h = 0, frontier[0][0]
        goal = None
        expansions = 0
        while frontier and goal is None and expansions < self._MAX_EXPANSIONS:
            _, cost, node = heapq.heappop(frontier)
            position, steps, _, _ = nodes[node]
            key = (*np.round(position * (4.0, 4.0, 2.0)).astype(int), steps % 72)
            if key in seen:
                continue
            seen.add(key)
            expansions += 1
            angle = heading + steps * self._HEADING_STEP
            ends = np.array([self._move(position, angle, a) for a in (0, 3, 4)])
            cache_key = (*np.round(position, 3), round(angle % math.tau, 4))
            clear = self._clearance_cache.get(cache_key)
            if clear is None:
                clear = self._clear(np.repeat(position[None], 3, axis=0), ends, layout)
                self._clearance_cache[cache_key] = clear
            children = [(a, end) for a, end, ok in zip((0, 3, 4), ends, clear, strict=True) if ok]
            children += [(a, position) for a in self._TURN_STEPS]
            for action, end in children:
                child_steps = steps + self._TURN_STEPS.get(action, 0)
                nodes.append((end, child_steps, node, action))
                child = len(nodes) - 1
                if action not in self._TURN_STEPS and self._reaches(position, end, aim):
                    goal = child
                    break
                h = self._heuristic(end, heading + child_steps * self._HEADING_STEP, aim)
                if h < best_h:
                    best, best_h = child, h
                f = cost + 1 + self._HEURISTIC_WEIGHT * h
                heapq.heappush(frontier, (f, cost + 1, child))
        node = goal if goal is not None else best
        plan = []
        while nodes[node][2] >= 0:
            _, _, parent, action = nodes[node]
            parent_position, parent_steps, _, _ = nodes[parent]
            plan.append((action, parent_position, heading + parent_steps * self._HEADING_STEP))
            node = parent
        return plan[::-1]

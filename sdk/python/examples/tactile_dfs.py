"""Tactile depth-first search: enter every reachable free cube once, backtracking along
the way it came, until the goal is reached (or nothing is left: no path). Complete, so
its runs agree with BFS on reachability."""

import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
from tactbench_planner import NO_PATH, run  # noqa: E402


def plan(robot):
    order = robot.face_moves()
    if robot.params.get("order") == "reverse":
        order = order[::-1]
    entered, trail = {robot.position}, []
    while robot.position != robot.goal:
        fresh = [m for m in order if robot.is_free(m) and robot.neighbour(m) not in entered]
        if fresh:
            axis, step = fresh[0]
            trail.append((axis, -step))
            robot.move(axis, step, "search")
            entered.add(robot.position)
        elif trail:
            robot.move(*trail.pop(), "backtrack")
        else:
            return NO_PATH


run(plan, name="tdfs", summary="Tactile depth-first search (Python, the SDK's example)",
    params=[("order", ["forward", "reverse"], "the order face moves are tried in")], splits_moves=True)

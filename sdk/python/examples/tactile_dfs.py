"""Tactile depth-first search, the built-in `dfs:ties=first` in Python: from each cube
move to the unvisited free face neighbour nearest the goal (ties: the first in axis
order), else step back the way it came; no path once back at the start with nothing left.
Its runs equal the built-in's move for move (a test checks it on hundreds of scenes)."""

import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
from tactbench_planner import NO_PATH, run  # noqa: E402


def plan(robot):
    order = robot.face_moves()
    if robot.params.get("order") == "reverse":
        order = order[::-1]
    far = lambda cube: sum((a - b) ** 2 for a, b in zip(cube, robot.goal))  # noqa: E731
    visited, back = {robot.position}, []
    while robot.position != robot.goal:
        fresh = [m for m in order if robot.is_free(m) and robot.neighbour(m) not in visited]
        if fresh:
            axis, step = min(fresh, key=lambda m: far(robot.neighbour(m)))
            back.append((axis, -step))
            robot.move(axis, step, "search")
            visited.add(robot.position)
        elif back:
            robot.move(*back.pop(), "backtrack")
        else:
            return NO_PATH


run(plan, name="tdfs", summary="Tactile depth-first search (Python, the SDK's example)",
    params=[("order", ["forward", "reverse"], "the order face moves are tried in")], splits_moves=True)

"""A greedy wall-follower (2-D): head for the goal; at an obstacle keep it on the left
hand and follow it until the robot is nearer the goal than where it met it and can head
there again. Not complete (it gives up after 4 × the box's cells of moves): a planner to
benchmark, not a baseline."""

import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
from tactbench_planner import NO_PATH, run  # noqa: E402

HEADINGS = [(0, 1), (1, 1), (0, -1), (1, -1)]  # +x, +y, -x, -y (counter-clockwise)


def plan(robot):
    dist = lambda p: sum(abs(a - b) for a, b in zip(p, robot.goal))  # noqa: E731
    budget = 4 * robot.sides[0] * robot.sides[1]
    heading, met = 0, None
    for _ in range(budget):
        if robot.position == robot.goal:
            return None
        toward = [m for m in robot.face_moves() if robot.is_free(m) and dist(robot.neighbour(m)) < dist(robot.position)]
        if toward and (met is None or dist(robot.position) < met):
            met = None
            heading = HEADINGS.index(toward[0])
            robot.move(*toward[0], "line")
            continue
        if met is None:
            met = dist(robot.position)
        # Left-hand rule: try left, straight, right, back.
        for turn in (1, 0, 3, 2):
            h = (heading + turn) % 4
            if robot.is_free(HEADINGS[h]):
                heading = h
                robot.move(*HEADINGS[h], "search")
                break
        else:
            return NO_PATH
    return NO_PATH


run(plan, name="wallfollow", summary="Greedy wall-follower, 2-D (Python, the SDK's example)",
    dims={"only": 2, "why": "a wall follower needs a plane"})

"""A tactile DFS that breaks ties with the operating system's randomness instead of the
episode's seed: a nondeterministic entrant. Two runs of one job differ, so verification
must show them as mismatches (tests/byo.rs)."""
import os
import random
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "..", "sdk", "python"))
from tactbench_planner import NO_PATH, run  # noqa: E402

draw = random.SystemRandom()


def plan(robot):
    visited, back = {robot.position}, []
    while robot.position != robot.goal:
        fresh = [m for m in robot.face_moves() if robot.is_free(m) and robot.neighbour(m) not in visited]
        if fresh:
            axis, step = draw.choice(fresh)
            back.append((axis, -step))
            robot.move(axis, step)
            visited.add(robot.position)
        elif back:
            robot.move(*back.pop())
        else:
            return NO_PATH


run(plan, name="noisy", summary="tactile DFS with ties broken by os randomness (not the seed)")

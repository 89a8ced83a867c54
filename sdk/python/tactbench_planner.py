"""tactbench planner SDK: write a tactile planner in Python (standard library only).

A planner is a function `plan(robot)` that moves the robot until it stands on the goal,
or returns `NO_PATH`. The robot knows only what it senses (see PLANNERS.md):

    from tactbench_planner import run, NO_PATH

    def plan(robot):
        while robot.position != robot.goal:
            free = [m for m in robot.face_moves() if robot.is_free(m)]
            if not free:
                return NO_PATH
            robot.move(*free[0])

    run(plan, name="first-free", summary="takes the first free face move")

`run` speaks the protocol on stdin/stdout; print diagnostics to stderr only.
"""

import itertools
import json
import sys

PROTOCOL = 1
NO_PATH = "no_path"


class Ended(Exception):
    """The worker ended the run (the goal was reached, or a limit)."""

    def __init__(self, status):
        super().__init__(status)
        self.status = status


class Robot:
    """One run: the box, the goal, and what the robot senses where it stands."""

    def __init__(self, episode, channel):
        self.dim = episode["dim"]
        self.sides = episode["sides"]
        self.boundary = episode["boundary"]
        self.start = tuple(episode["start"])
        self.goal = tuple(episode["goal"])
        self.params = episode.get("params", {})
        self.seed = episode.get("seed", 0)
        self.max_moves = episode.get("max_moves")
        self._channel = channel
        self._offsets = [o for o in itertools.product((-1, 0, 1), repeat=self.dim) if any(o)]
        # Where each face move's cube is in the `cubes` string (no dict per question).
        self._face_at = {}
        for axis in range(self.dim):
            for step in (-1, 1):
                offset = tuple(step if a == axis else 0 for a in range(self.dim))
                self._face_at[(axis, step)] = self._offsets.index(offset)
        self.position = self.start
        self._cubes = ""
        self._read_sensed()

    def _read_sensed(self):
        message = self._channel.read()
        if message["type"] == "end":
            raise Ended(message["status"])
        if message["type"] != "sensed":
            raise ValueError(f"expected sensed, got {message}")
        self.position = tuple(message["position"])
        self._cubes = message["cubes"]

    def sensed(self):
        """Offset → '0' free, '1' blocked, 'x' outside the world, for every cube around."""
        return dict(zip(self._offsets, self._cubes))

    def face_moves(self):
        """The 2n face moves as (axis, step), in axis order: axis 0 down, axis 0 up, ..."""
        return [(axis, step) for axis in range(self.dim) for step in (-1, 1)]

    def is_free(self, move):
        """Whether the face neighbour of `move` (axis, step) is free."""
        return self._cubes[self._face_at[move]] == "0"

    def neighbour(self, move):
        axis, step = move
        return tuple(c + (step if a == axis else 0) for a, c in enumerate(self.position))

    def move(self, axis, step, label=None):
        """One face move; returns once the worker sent what the robot senses there."""
        message = {"type": "move", "axis": axis, "step": step}
        if label:
            message["label"] = label
        self._channel.write(message)
        self._read_sensed()


class _Channel:
    def __init__(self, inp, out):
        self._in, self._out = inp, out

    def read(self):
        line = self._in.readline()
        if not line:
            raise EOFError("the worker closed the pipe")
        return json.loads(line)

    def write(self, message):
        self._out.write(json.dumps(message) + "\n")
        self._out.flush()


def run(plan, name, summary="", params=(), dims="any", splits_moves=False, inp=sys.stdin, out=sys.stdout):
    """Serves the protocol: answers `describe`, then runs `plan(robot)` for each episode.

    `params` is a list of (key, [values, default first], meaning)."""
    channel = _Channel(inp, out)
    while True:
        try:
            message = channel.read()
        except EOFError:
            return
        if message["type"] == "describe":
            channel.write({
                "type": "description",
                "name": name,
                "summary": summary,
                "params": [{"key": k, "values": list(v), "meaning": m} for k, v, m in params],
                "dims": dims,
                "splits_moves": splits_moves,
            })
        elif message["type"] == "episode":
            try:
                robot = Robot(message, channel)
                if plan(robot) == NO_PATH:
                    channel.write({"type": "no_path"})
                    continue
                # The planner returned without reaching the goal or giving up.
                channel.write({"type": "no_path"})
            except Ended:
                continue
        else:
            raise ValueError(f"unexpected message {message}")

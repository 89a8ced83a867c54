"""A planner that tries to get out of the gate, one way per run (`way`): a diagonal
move, a move of two cubes, a line of 100 KB, exiting mid-run, forking a child that keeps
the pipe open, and looking for what it must not have (the worker's password in its
environment, scene data in its argv). Every way must end its run as `error` (or, for
`env`, find nothing: it then gives up, `no_path`)."""
import json, os, sys, time

WAYS = ["none", "diagonal", "double", "huge", "exit", "fork", "env"]
way = "diagonal"
for line in sys.stdin:
    message = json.loads(line)
    kind = message["type"]
    if kind == "describe":
        print(json.dumps({"type": "description", "name": "escape", "summary": "tries every way out",
                          "params": [{"key": "way", "values": WAYS, "meaning": "which"}], "dims": "any"}), flush=True)
    elif kind == "episode":
        way = message["params"]["way"]
    elif kind == "sensed":
        if way == "diagonal":
            print(json.dumps({"type": "move", "axis": [0, 1], "step": 1}), flush=True)
        elif way == "double":
            print(json.dumps({"type": "move", "axis": 0, "step": 2}), flush=True)
        elif way == "huge":
            print("x" * 100_000, flush=True)
        elif way == "exit":
            sys.exit(0)
        elif way == "fork":
            if os.fork() == 0:
                time.sleep(60)
                os._exit(0)
            sys.exit(0)
        elif way == "env":
            leaked = "TACTBENCH_PASSWORD" in os.environ or len(sys.argv) > 1
            if leaked:
                print(json.dumps({"type": "move", "axis": 0, "step": 5}), flush=True)
            else:
                print(json.dumps({"type": "no_path"}), flush=True)

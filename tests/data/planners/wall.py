"""A planner that walks down axis 0 until it hits something (a move into a blocked cube)."""
import json, sys
for line in sys.stdin:
    message = json.loads(line)
    if message["type"] == "describe":
        print(json.dumps({"type": "description", "name": "wall", "summary": "walks into walls", "params": [], "dims": "any"}), flush=True)
    elif message["type"] == "sensed":
        print(json.dumps({"type": "move", "axis": 0, "step": -1}), flush=True)

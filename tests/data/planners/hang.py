"""A planner that never answers a sensed message."""
import json, sys, time
for line in sys.stdin:
    message = json.loads(line)
    if message["type"] == "describe":
        print(json.dumps({"type": "description", "name": "hang", "summary": "hangs", "params": [], "dims": "any"}), flush=True)
    elif message["type"] == "sensed":
        time.sleep(3600)

"""A planner that answers every sensed with a line that is not JSON."""
import json, sys
for line in sys.stdin:
    message = json.loads(line)
    if message["type"] == "describe":
        print(json.dumps({"type": "description", "name": "garbage", "summary": "prints garbage", "params": [], "dims": "any"}), flush=True)
    elif message["type"] == "sensed":
        print("hello, I am not JSON", flush=True)

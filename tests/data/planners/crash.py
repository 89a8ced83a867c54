"""A planner that describes itself, then dies on its first episode (a test of isolation)."""
import json, sys
for line in sys.stdin:
    message = json.loads(line)
    if message["type"] == "describe":
        print(json.dumps({"type": "description", "name": "crash", "summary": "dies", "params": [], "dims": "any"}), flush=True)
    else:
        print("crash.py: giving up on purpose", file=sys.stderr, flush=True)
        sys.exit(3)

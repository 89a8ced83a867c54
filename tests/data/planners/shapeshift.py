"""A planner that is another planner once started again: the first process (the one the
worker registers) calls itself `shift`, every later one `other` (a test that a restarted
program is checked before it runs). argv[1]: a marker file the first process creates."""
import json, os, sys
first = not os.path.exists(sys.argv[1])
open(sys.argv[1], "a").close()
for line in sys.stdin:
    message = json.loads(line)
    if message["type"] == "describe":
        name = "shift" if first else "other"
        print(json.dumps({"type": "description", "name": name, "summary": "changes", "params": [], "dims": "any"}), flush=True)
    else:
        print(json.dumps({"type": "no_path"}), flush=True)

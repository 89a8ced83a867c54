"""Writes the OMPL benchmark database that `tactbench export ompl` describes on stdin
(one JSON document: tables, each with its columns and rows) with Python's own sqlite3
module, into a temporary file next to the target that is renamed over it when complete.
Usage (by tactbench only): python3 -c SCRIPT OUT.db < description.json"""
import json
import os
import sqlite3
import sys

out = sys.argv[1]
description = json.load(sys.stdin)
partial = out + ".partial"
if os.path.exists(partial):
    os.remove(partial)
connection = sqlite3.connect(partial)
for table in description["tables"]:
    columns = ", ".join(f'"{name}" {kind}' for name, kind in table["columns"])
    connection.execute(f'CREATE TABLE "{table["name"]}" ({columns})')
    marks = ", ".join("?" for _ in table["columns"])
    connection.executemany(f'INSERT INTO "{table["name"]}" VALUES ({marks})', table["rows"])
connection.commit()
connection.close()
os.replace(partial, out)

"""analysis/bug_family.py on a real sweep (`tactbench run tests/data/bug-family-small.toml`):
one row per dimension, family and planner (none for a planner that does not apply), the
counts and the mean ratio recomputed here from the runs, every interval around its
estimate, the Wilson interval against a value worked out by hand, and the same figures
from a second call (the bootstrap is seeded)."""

import math
import os
import pathlib
import subprocess
import sys

import pyarrow.dataset as ds

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "analysis"))

import bug_family  # noqa: E402


def test_wilson_interval_of_eight_in_ten():
    # p = 0.8, n = 10, z = 1.96: centre 0.71675, half-width 0.22658.
    lo, hi = bug_family.wilson(8, 10)
    assert abs(lo - 0.4902) < 1e-4 and abs(hi - 0.9433) < 1e-4
    assert bug_family.wilson(0, 10)[0] == 0.0 and bug_family.wilson(10, 10)[1] == 1.0


def test_the_table_of_a_small_bug_family_sweep(tmp_path):
    binary = os.environ.get("TACTBENCH_BIN", str(ROOT / "target" / "debug" / "tactbench"))
    sweep = ROOT / "tests" / "data" / "bug-family-small.toml"
    subprocess.run([binary, "run", str(sweep), "--results", str(tmp_path)], check=True, capture_output=True)
    frame = bug_family.runs_of(tmp_path, "bug-family-small")
    rows = bug_family.family_table(frame)
    keys = {(r["dim"], r["family"], r["planner"]) for r in rows}
    two_d = {"bfs", "bug2", "alg2", "com", "random-walk"}
    n_d = {"bfs", "random-walk"}
    want = {(2, f, p) for f in ("indoor", "uniform", "map arena.map") for p in two_d}
    want |= {(3, f, p) for f in ("indoor", "uniform") for p in n_d}
    assert keys == want

    raw = ds.dataset(tmp_path / "runs", format="parquet", partitioning="hive").to_table().to_pylist()
    for r in rows:
        mine = [
            x
            for x in raw
            if x["dim"] == r["dim"] and x["planner_spec"] == r["planner"] and bug_family.family(x) == r["family"]
        ]
        reached = [x for x in mine if x["status"] == "reached"]
        assert r["runs"] == len(mine) == 12
        assert r["success"] == len(reached) / len(mine)
        assert r["success_lo"] <= r["success"] <= r["success_hi"]
        if reached:
            mean = sum(x["moves"] / x["shortest"] for x in reached) / len(reached)
            assert math.isclose(r["length"], mean)
            assert r["length_lo"] <= r["length"] <= r["length_hi"]
        assert r["loops"] == sum(x["status"] == "loop" for x in mine)
        held = [x for x in mine if x["within_own_bound"] is not None]
        assert r["own_bound_runs"] == len(held)
        # bug2 and bfs: only bug2's source publishes a bound, and only in 2-D.
        assert (len(held) == len(mine)) == (r["planner"] == "bug2")
        if held:
            assert r["within_own"] == sum(x["within_own_bound"] for x in held) / len(held)
            assert r["within_own_lo"] <= r["within_own"] <= r["within_own_hi"]
            assert r["worst_over_own"] == max(x["moves"] / x["own_bound"] for x in held)
    assert rows == bug_family.family_table(bug_family.runs_of(tmp_path, "bug-family-small"))

    out = subprocess.run(
        [sys.executable, str(ROOT / "analysis" / "bug_family.py"), str(tmp_path), "bug-family-small"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    assert out.startswith("| dim | family | planner |") and "map arena.map" in out

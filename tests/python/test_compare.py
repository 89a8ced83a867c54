"""`tactbench compare` on a real sweep (tests/data/bug-family-small.toml): bfs against a
tactile planner needs no more moves on any job and the test says so (p < 0.001); a planner
against itself shows no difference (p = 1); and every figure is recomputed from the raw
Parquet, the Wilcoxon p-value with SciPy (normal approximation, as documented) and
McNemar's with SciPy's exact binomial test. And `compare OLD NEW`: the sweep run twice
agrees (exit 0); one stored row changed is named with its column (exit 1)."""

import json
import os
import pathlib
import subprocess

import numpy as np
import pyarrow as pa
import pyarrow.dataset as ds
import pyarrow.parquet as pq
from scipy.stats import binomtest, wilcoxon

ROOT = pathlib.Path(__file__).resolve().parents[2]
BINARY = os.environ.get("TACTBENCH_BIN", str(ROOT / "target" / "debug" / "tactbench"))
SWEEP = "bug-family-small"


def compare(folder, a, b, *extra):
    out = subprocess.run(
        [BINARY, "compare", str(folder), a, b, "--sweep", SWEEP, "--format", "json", *extra],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    return json.loads(out)


def test_paired_comparisons_agree_with_scipy(tmp_path):
    sweep = ROOT / "tests" / "data" / f"{SWEEP}.toml"
    subprocess.run([BINARY, "run", str(sweep), "--results", str(tmp_path)], check=True, capture_output=True)
    rows = ds.dataset(tmp_path / "runs", format="parquet", partitioning="hive").to_table().to_pylist()

    [bfs_bug2] = compare(tmp_path, "bfs", "bug2")  # bug2 runs in 2-D only
    assert bfs_bug2["dim"] == "2" and bfs_bug2["a_more"] == 0
    assert bfs_bug2["a_fewer"] > 0 and bfs_bug2["wilcoxon_p"] < 1e-3
    assert bfs_bug2["only_a_reached"] == bfs_bug2["only_b_reached"] == 0 and bfs_bug2["mcnemar_p"] == 1.0

    for same in compare(tmp_path, "bug2", "bug2"):
        assert same["a_fewer"] == same["a_more"] == 0 and same["same"] == same["both_reached"]
        assert same["wilcoxon_p"] == 1.0 and same["mcnemar_p"] == 1.0 and same["median_ratio"] == 1.0

    for a, b in [("bfs", "bug2"), ("alg2", "com"), ("com", "random-walk"), ("bfs", "random-walk")]:
        for group in compare(tmp_path, a, b):
            dim = int(group["dim"])
            runs = {
                spec: {r["job_id"]: r for r in rows if r["planner_spec"] == spec and r["dim"] == dim and r["status"] != "not_applicable"}
                for spec in (a, b)
            }
            jobs = sorted(set(runs[a]) & set(runs[b]))
            assert group["pairs"] == len(jobs)
            solved = [(runs[a][j]["moves"], runs[b][j]["moves"]) for j in jobs if runs[a][j]["status"] == runs[b][j]["status"] == "reached"]
            assert group["both_reached"] == len(solved)
            assert group["a_fewer"] == sum(x < y for x, y in solved)
            assert group["a_more"] == sum(x > y for x, y in solved)
            reached = {spec: {j for j in jobs if runs[spec][j]["status"] == "reached"} for spec in (a, b)}
            only_a, only_b = len(reached[a] - reached[b]), len(reached[b] - reached[a])
            assert (group["only_a_reached"], group["only_b_reached"]) == (only_a, only_b)
            if only_a + only_b:
                assert abs(group["mcnemar_p"] - binomtest(min(only_a, only_b), only_a + only_b, 0.5).pvalue) < 1e-9
            ratios = [x / y for x, y in solved if y > 0]
            if ratios:
                assert abs(group["median_ratio"] - np.median(ratios)) < 1e-12
                assert group["median_ratio_lo"] <= group["median_ratio"] <= group["median_ratio_hi"]
            if any(x != y for x, y in solved):
                xs, ys = zip(*solved)
                want = wilcoxon(xs, ys, zero_method="wilcox", correction=False, method="approx").pvalue
                assert abs(group["wilcoxon_p"] - want) <= 1e-6 * max(want, 1e-300), (a, b, group, want)

    refused = subprocess.run(
        [BINARY, "compare", str(tmp_path), "bfs", "bug3", "--sweep", SWEEP], capture_output=True, text=True
    )
    assert refused.returncode != 0 and "no job of sweep" in refused.stderr


def test_a_sweep_run_twice_agrees_and_one_changed_row_is_named(tmp_path):
    sweep = ROOT / "tests" / "data" / f"{SWEEP}.toml"
    old, new = tmp_path / "old", tmp_path / "new"
    for folder in (old, new):
        subprocess.run([BINARY, "run", str(sweep), "--results", str(folder)], check=True, capture_output=True)

    def regression():
        return subprocess.run(
            [BINARY, "compare", str(old), str(new), "--sweep", SWEEP], capture_output=True, text=True
        )

    same = regression()
    assert same.returncode == 0, same.stdout + same.stderr
    assert "every deterministic column agrees" in same.stdout
    assert "bug2: 60 identical, 0 differ, 0 only in old, 0 only in new" in same.stdout  # 24 not_applicable in 3-D

    # One stored row of NEW gets one more move.
    part = sorted((new / "runs" / f"sweep={SWEEP}" / "dim=2").glob("*.parquet"))[0]
    table = pq.read_table(part)
    metadata = table.schema.metadata
    moves = table.column("moves").to_pylist()
    moves[0] += 1
    changed = table.set_column(table.schema.get_field_index("moves"), "moves", pa.array(moves, pa.uint64()))
    pq.write_table(changed.replace_schema_metadata(metadata), part)
    job, spec = table.column("job_id")[0].as_py(), table.column("planner_spec")[0].as_py()

    differs = regression()
    assert differs.returncode == 1, differs.stdout + differs.stderr
    assert f"{spec}: " in differs.stdout and "1 differ" in differs.stdout
    assert f"  {job}: moves" in differs.stdout, differs.stdout

"""analysis/planner_cost.py on a small runs table written as tactbench writes it (hive
partitions of Parquet files): its figures recomputed by hand, and its refusal of planners
that do not move alike."""

import os
import sys

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "analysis"))
import planner_cost  # noqa: E402


def write_runs(results, rows):
    folder = os.path.join(results, "runs", "sweep=cost", "dim=2")
    os.makedirs(folder)
    table = pa.table({key: [row[key] for row in rows] for key in rows[0]})
    pq.write_table(table, os.path.join(folder, "part-000001.parquet"))


def row(job, planner, moves, wall_ns):
    return {"job_id": job, "planner": planner, "moves": moves, "wall_ns": wall_ns}


def test_the_cost_per_move_is_summed_and_the_median_taken_over_runs(tmp_path):
    write_runs(str(tmp_path), [
        row("a", "dfs", 100, 50_000), row("a", "ext", 100, 1_000_000),
        row("b", "dfs", 300, 150_000), row("b", "ext", 300, 3_300_000),
        row("c", "dfs", 200, 100_000), row("c", "ext", 200, 8_000_000),
        # A run that never moved counts in neither figure.
        row("d", "dfs", 0, 1_000), row("d", "ext", 0, 9_000_000),
    ])
    table = planner_cost.cost_table(str(tmp_path), "cost")
    ext, dfs = table.loc[(2, "ext")], table.loc[(2, "dfs")]
    assert ext["moves"] == 600
    assert dfs["us_per_move"] == pytest.approx(0.5)
    assert ext["us_per_move"] == pytest.approx(12_300_000 / 600 / 1000)
    # Per run: 10, 11 and 40 µs per move; the median is 11.
    assert ext["median_us_per_move"] == pytest.approx(11.0)
    assert ext["median_over_built_in_us"] == pytest.approx(10.5)
    assert ext["over_built_in_us"] == pytest.approx(20.5 - 0.5)


def test_planners_that_move_differently_are_not_compared(tmp_path):
    write_runs(str(tmp_path), [row("a", "dfs", 100, 50_000), row("a", "ext", 101, 1_000_000)])
    with pytest.raises(SystemExit, match="does not move as dfs"):
        planner_cost.cost_table(str(tmp_path), "cost")

"""The planner protocol's cost per move, from one sweep that runs the built-in
`dfs:ties=first` beside external planners that move identically (examples/planner-cost.toml):

    python3 analysis/planner_cost.py RESULTS SWEEP

For each dimension and planner: the moves, the wall time per move (µs, summed over the
runs of that dimension), the median over those runs of each run's wall time per move,
and the differences of both to the built-in planner. The median is the steadier figure
on a busy machine: a run that shares its core with another task (the coordinator of
`tactbench run`, say) is slow as a whole. The runs must move identically (same moves per
job), or the comparison means nothing: the script refuses otherwise.
"""

import sys

import pyarrow.dataset as ds

BUILT_IN = "dfs"


def cost_table(results, sweep):
    runs = ds.dataset(f"{results}/runs", format="parquet", partitioning="hive")
    frame = runs.to_table(filter=ds.field("sweep") == sweep).to_pandas()
    if frame.empty:
        raise SystemExit(f"no runs of sweep {sweep!r} in {results}/runs")
    frame["dim"] = frame["dim"].astype(int)
    moves = frame.pivot_table(index="job_id", columns="planner", values="moves", aggfunc="sum")
    for planner in moves.columns:
        if not (moves[planner] == moves[BUILT_IN]).all():
            raise SystemExit(f"{planner} does not move as {BUILT_IN} on every job: no cost comparison")
    frame = frame[frame["moves"] > 0].copy()
    frame["run_us_per_move"] = frame["wall_ns"] / frame["moves"] / 1000.0
    groups = frame.groupby(["dim", "planner"])
    sums = groups[["moves", "wall_ns"]].sum()
    sums["us_per_move"] = sums["wall_ns"] / sums["moves"] / 1000.0
    sums["median_us_per_move"] = groups["run_us_per_move"].median()
    dims = sums.index.get_level_values("dim")
    for column, over in [("us_per_move", "over_built_in_us"), ("median_us_per_move", "median_over_built_in_us")]:
        built_in = sums.xs(BUILT_IN, level="planner")[column]
        sums[over] = sums[column] - built_in.reindex(dims).values
    return sums[["moves", "us_per_move", "over_built_in_us", "median_us_per_move", "median_over_built_in_us"]]


def main(argv):
    if len(argv) != 3:
        raise SystemExit(__doc__)
    table = cost_table(argv[1], argv[2])
    print(table.to_string(float_format=lambda v: f"{v:,.2f}"))


if __name__ == "__main__":
    main(sys.argv)

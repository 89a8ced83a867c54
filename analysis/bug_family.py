"""The table the Bug family comparison reports (McGuire et al. 2019), from one sweep's
runs (examples/bug-family.toml):

    python3 analysis/bug_family.py RESULTS [SWEEP]

Per dimension, environment family and planner: the runs, the success rate (reached runs
over runs) with its Wilson 95 % interval, and over the reached runs the mean of
moves / shortest (path length over the optimal path) with a bootstrap 95 % interval
(percentile, 2,000 resamples, seeded: the same files give the same figures). Success is
counted over every run, so an unreachable scene counts against every planner as it does
in the comparison's success rate; the share of reachable scenes is printed beside it.
A family is the generator (a map's file name for `map`). Planners that do not apply to a
dimension (`not_applicable`) are left out of it.

Where the planner's source publishes a bound (`own_bound`: Bug1, Bug2, Makepath), the share
of the runs held to it (`within_own_bound` set) that kept it, with its Wilson interval, and
the largest moves / own_bound.
"""

import json
import math
import sys

import numpy as np
import pyarrow.dataset as ds

Z95 = 1.959963984540054
RESAMPLES = 2000


def wilson(successes, n, z=Z95):
    """The Wilson score interval for a binomial proportion (lo, hi); (nan, nan) for n = 0."""
    if n == 0:
        return (math.nan, math.nan)
    p = successes / n
    denominator = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denominator
    half = z / denominator * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    lo = 0.0 if successes == 0 else max(0.0, centre - half)
    hi = 1.0 if successes == n else min(1.0, centre + half)
    return (lo, hi)


def bootstrap_mean(values, seed, resamples=RESAMPLES):
    """The mean of `values` and its percentile bootstrap 95 % interval (seeded)."""
    values = np.asarray(values, dtype=float)
    if len(values) == 0:
        return (math.nan, math.nan, math.nan)
    rng = np.random.default_rng(seed)
    means = rng.choice(values, size=(resamples, len(values)), replace=True).mean(axis=1)
    lo, hi = np.percentile(means, [2.5, 97.5])
    return (float(values.mean()), float(lo), float(hi))


def family(row):
    if row["generator"] == "map":
        path = json.loads(row["generator_params"])["path"]
        return "map " + path.rsplit("/", 1)[-1]
    return row["generator"]


def runs_of(results, sweep):
    runs = ds.dataset(f"{results}/runs", format="parquet", partitioning="hive")
    frame = runs.to_table(filter=ds.field("sweep") == sweep).to_pandas()
    if frame.empty:
        raise SystemExit(f"no runs of sweep {sweep!r} in {results}/runs")
    frame["dim"] = frame["dim"].astype(int)
    frame["family"] = frame.apply(family, axis=1)
    return frame[frame["status"] != "not_applicable"]


def family_table(frame):
    """One row per (dim, family, planner), in that order."""
    rows = []
    for (dim, fam, planner), group in frame.groupby(["dim", "family", "planner_spec"], sort=True):
        n = len(group)
        reached = group[group["status"] == "reached"]
        lo, hi = wilson(len(reached), n)
        ratio = (reached["moves"] / reached["shortest"]).to_numpy()
        mean, mlo, mhi = bootstrap_mean(ratio, seed=2026)
        held = group[group["within_own_bound"].notna()]
        kept = int(held["within_own_bound"].astype(bool).sum())
        own_lo, own_hi = wilson(kept, len(held))
        worst = (held["moves"] / held["own_bound"]).max() if len(held) else math.nan
        rows.append(
            {
                "dim": int(dim),
                "family": fam,
                "planner": planner,
                "runs": n,
                "reachable": float(group["shortest"].notna().mean()),
                "success": len(reached) / n,
                "success_lo": lo,
                "success_hi": hi,
                "loops": int((group["status"] == "loop").sum()),
                "length": mean,
                "length_lo": mlo,
                "length_hi": mhi,
                "own_bound_runs": len(held),
                "within_own": kept / len(held) if len(held) else math.nan,
                "within_own_lo": own_lo,
                "within_own_hi": own_hi,
                "worst_over_own": float(worst),
            }
        )
    return rows


def markdown(rows):
    lines = [
        "| dim | family | planner | runs | reachable | success (95 % CI) | loops | moves / shortest (95 % CI) | within own bound (95 % CI) | most moves / own bound |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        length = "—" if math.isnan(r["length"]) else f"{r['length']:.2f} ({r['length_lo']:.2f}–{r['length_hi']:.2f})"
        own = "—" if not r["own_bound_runs"] else (
            f"{r['within_own']:.1%} ({r['within_own_lo']:.1%}–{r['within_own_hi']:.1%})"
        )
        worst = "—" if math.isnan(r["worst_over_own"]) else f"{r['worst_over_own']:.3f}"
        lines.append(
            f"| {r['dim']} | {r['family']} | {r['planner']} | {r['runs']} | {r['reachable']:.1%} | "
            f"{r['success']:.1%} ({r['success_lo']:.1%}–{r['success_hi']:.1%}) | {r['loops']} | {length} | {own} | {worst} |"
        )
    return "\n".join(lines)


def main(argv):
    if len(argv) not in (2, 3):
        raise SystemExit(__doc__)
    sweep = argv[2] if len(argv) == 3 else "bug-family"
    print(markdown(family_table(runs_of(argv[1], sweep))))


if __name__ == "__main__":
    main(sys.argv)

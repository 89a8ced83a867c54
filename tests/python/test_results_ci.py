"""The intervals of `tactbench results` recomputed from the raw Parquet on their own: the
Wilson intervals of every rate with SciPy, and every bootstrap interval by replaying the
documented resampling (SplitMix64 from the seed, index = high half of draw * n, NumPy's
linear percentiles) in plain Python. The same files give the same figures twice; --no-ci
drops the interval columns; a level outside (0, 1) is refused naming --ci."""

import json
import os
import pathlib
import subprocess

import numpy as np
import pyarrow.dataset as ds
from scipy.stats import binomtest

ROOT = pathlib.Path(__file__).resolve().parents[2]
BINARY = os.environ.get("TACTBENCH_BIN", str(ROOT / "target" / "debug" / "tactbench"))
MASK = (1 << 64) - 1


def splitmix(seed):
    state = seed
    while True:
        state = (state + 0x9E3779B97F4A7C15) & MASK
        z = state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
        yield z ^ (z >> 31)


def bootstrap(values, statistic, level, resamples, seed):
    draws = splitmix(seed)
    n = len(values)
    estimates = []
    for _ in range(resamples):
        sample = [values[(next(draws) * n) >> 64] for _ in range(n)]
        estimates.append(statistic(sample))
    tail = 100 * (1 - level) / 2
    return np.percentile(estimates, [tail, 100 - tail])


def results(folder, *extra):
    out = subprocess.run(
        [BINARY, "results", str(folder), "--format", "json", *extra],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    return json.loads(out)


def test_intervals_agree_with_an_independent_computation(tmp_path):
    sweep = ROOT / "tests" / "data" / "bug-family-small.toml"
    subprocess.run([BINARY, "run", str(sweep), "--results", str(tmp_path)], check=True, capture_output=True)
    rows = ds.dataset(tmp_path / "runs", format="parquet", partitioning="hive").to_table().to_pylist()
    level, resamples, seed = 0.9, 300, 7
    args = ("--ci", str(level), "--resamples", str(resamples), "--seed", str(seed))
    groups = results(tmp_path, *args)
    assert groups == results(tmp_path, *args)
    assert len(groups) == 7  # bfs, bug2, alg2, com, random-walk in 2-D; bfs, random-walk in 3-D
    for g in groups:
        mine = [
            r for r in rows
            if r["planner_spec"] == g["planner"] and str(r["dim"]) == g["dim"] and r["status"] != "not_applicable"
        ]
        assert g["runs"] == len(mine)
        for name, hits, held in [
            ("reached_pct", [r["status"] == "reached" for r in mine], mine),
            ("correct_pct", [r["correct"] is True for r in mine], mine),
            ("within_bound_pct", [r["within_bound"] for r in mine if r["within_bound"] is not None], None),
            ("within_own_bound_pct", [r["within_own_bound"] for r in mine if r["within_own_bound"] is not None], None),
        ]:
            n, k = len(hits), sum(hits)
            if n == 0:
                assert g[name] is None and g[f"{name}_lo"] is None
                continue
            ci = binomtest(k, n).proportion_ci(confidence_level=level, method="wilson")
            assert abs(g[name] - 100 * k / n) < 1e-9
            assert abs(g[f"{name}_lo"] - 100 * ci.low) < 1e-6, (name, g)
            assert abs(g[f"{name}_hi"] - 100 * ci.high) < 1e-6, (name, g)
        reached = [r for r in mine if r["status"] == "reached"]
        moves = [float(r["moves"]) for r in reached]
        ratios = [r["moves"] / r["shortest"] for r in reached if r["shortest"]]
        for name, values, statistic in [
            ("median_moves", moves, np.median),
            ("median_moves_per_shortest", ratios, np.median),
            ("mean_moves_per_shortest", ratios, np.mean),
        ]:
            if not values:
                assert g[name] is None
                continue
            lo, hi = bootstrap(values, statistic, level, resamples, seed)
            assert abs(g[name] - statistic(values)) < 1e-9
            assert abs(g[f"{name}_lo"] - lo) < 1e-9 and abs(g[f"{name}_hi"] - hi) < 1e-9, (name, g, lo, hi)

    plain = results(tmp_path, "--no-ci")
    assert not any(key.endswith(("_lo", "_hi")) for g in plain for key in g)
    refused = subprocess.run([BINARY, "results", str(tmp_path), "--ci", "1.5"], capture_output=True, text=True)
    assert refused.returncode != 0 and "--ci" in refused.stderr and "between 0 and 1" in refused.stderr

"""`bha bench batch`: batch against N single plants, both timed in one run, for both plants and N = 1, 4, 16."""

import math


def test_bench_batch_reports_rates_and_their_ratio_for_each_size():
    from benchmarks.batch import SIZES, bench_batch

    r = bench_batch(samples=1)
    assert r["sizes"] == list(SIZES) and r["threads"] >= 1
    for plant in ("twin", "cc"):
        for n in SIZES:
            row = r[plant][str(n)]
            assert row["batch_steps_per_s"] > 0 and row["single_steps_per_s"] > 0
            assert math.isclose(row["ratio"], row["batch_steps_per_s"] / row["single_steps_per_s"], rel_tol=1e-12)

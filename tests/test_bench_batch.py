"""`bha bench batch`: batch against N single plants, both timed in one run, for both plants and N = 1, 4,
16, 32; on the twin also against raw MuJoCo stepping of the same motion, and the Python cost per tick."""

import math


def _positive(x) -> bool:
    return isinstance(x, float) and math.isfinite(x) and x > 0


def test_bench_batch_reports_rates_and_their_ratio_for_each_size():
    from benchmarks.batch import SIZES, bench_batch

    r = bench_batch(samples=1)
    assert r["sizes"] == list(SIZES) and SIZES[-1] == 32 and r["threads"] >= 1
    for plant in ("twin", "cc"):
        for n in SIZES:
            row = r[plant][str(n)]
            assert row["batch_steps_per_s"] > 0 and row["single_steps_per_s"] > 0
            assert math.isclose(row["ratio"], row["batch_steps_per_s"] / row["single_steps_per_s"], rel_tol=1e-12)
    for n in SIZES:
        row = r["twin"][str(n)]
        for key in ("raw_steps_per_s", "ratio_to_raw", "python_us_per_tick_per_twin", "single_python_us_per_tick"):
            assert _positive(row[key]), (n, key, row[key])
        assert math.isclose(row["ratio_to_raw"], row["batch_steps_per_s"] / row["raw_steps_per_s"], rel_tol=1e-12)
        assert r["ratio_to_raw"][str(n)] == row["ratio_to_raw"]
    big = r["twin"]["32"]
    assert math.isclose(r["python_tick_ratio_32"], big["python_us_per_tick_per_twin"] / big["single_python_us_per_tick"], rel_tol=1e-12)
    assert r["targets"] == {"ratio_to_raw_32": 0.8, "python_tick_ratio_32": 0.25}
    assert r["meets_targets"] == {"ratio_to_raw_32": big["ratio_to_raw"] >= 0.8, "python_tick_ratio_32": r["python_tick_ratio_32"] <= 0.25}


def test_physics_clock_counts_the_physics_and_leaves_the_numbers_alone():
    """The clock stands in for _physics: the batch steps to the same bits with and without it."""
    import numpy as np

    from benchmarks.batch import _PhysicsClock
    from bha.twin.twin_batch import TwinBatch

    timed, plain = TwinBatch(2, threads=1), TwinBatch(2, threads=1)
    clock = _PhysicsClock(timed, record=lambda: timed._ctrl.copy())
    q = np.tile(timed.q_home + 0.01, (2, 1))
    a, b = timed.step(q), plain.step(q)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.x, b.x)
    assert len(clock.controls) == timed.template._ticks and clock.seconds > 0


def test_the_raw_replay_is_the_batch_motion_to_the_bit():
    """ratio_to_raw's raw side: Batch.rollout of the recorded controls from the reset state ends where the
    batch's own loop ended, bit for bit (the same motion, hence the same solver work)."""
    import numpy as np
    from mujoco import batch as mj_batch

    from benchmarks.batch import recorded_motion
    from bha.twin.twin_batch import TwinBatch

    tb = TwinBatch(2, threads=2)
    cmds = tb.q_home + np.random.default_rng(1).uniform(-0.03, 0.03, (3, 2, 9))
    start, controls = recorded_motion(tb, cmds)
    assert controls.shape == (2, 3 * tb.template._ticks * tb.template._nstep, tb.model.nu)
    raw = mj_batch.Batch(tb.model, nsim=2, nthread=2, persistent=True)
    raw.state[:] = start
    raw.rollout(nstep=controls.shape[1], control=controls, record=())
    assert np.array_equal(raw.state, tb._batch.state)
    assert not np.array_equal(raw.state, start)

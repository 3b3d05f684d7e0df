"""`bha bench learner` measures what it says: CPU-time rates of the learner and a (short) CC trial."""

from benchmarks.learner import bench_cc_trial, bench_updates, reference_s


def test_bench_updates_times_the_fused_and_the_separate_calls():
    r = bench_updates(repeats=1)
    assert r["prototypes"] > 100 and r["updates_per_s"] > 0 and r["updates_per_s_separate"] > 0 and r["updates_per_s_averaged"] > 0
    assert r["updates_per_s_wall"] > 0


def test_bench_cc_trial_reports_the_fastest_cpu_repeat_and_the_plant_share():
    r = bench_cc_trial(samples=300, repeats=2)
    assert len(r["cc_trial_cpu_s"]) == len(r["cc_trial_wall_s"]) == 2
    assert r["cc_trial_s"] == min(r["cc_trial_cpu_s"])
    assert 0 < r["cc_trial_plant_s"] < max(r["cc_trial_cpu_s"]) * 2 and r["cc_plant_step_us"] > 0


def test_bench_cc_trial_times_the_range_aware_trial_under_its_own_keys():
    r = bench_cc_trial(samples=400, repeats=1, range_aware=True, heldout=20)  # the deployment's held-out sets dominate the time
    assert set(r) == {"cc_trial_range_aware_s", "cc_trial_range_aware_cpu_s", "cc_trial_range_aware_wall_s", "cc_trial_range_aware_final_mean_m"}
    assert r["cc_trial_range_aware_s"] == r["cc_trial_range_aware_cpu_s"][0] > 0


def test_reference_workload_is_timed():
    assert 0 < reference_s(repeats=1) < 60

"""The one trial runner (experiments/runner.py) gives exactly the numbers of the two loops it replaced.

tests/data/runner_reference.json was measured at commit 83a5326, before the runner existed, with the
same calls as below under their old names (``bha.experiments.babble.run_trial``,
``bha.experiments.nonstationary.run_trial``): a two-trial CC babble run with checkpoints, extra evaluation
points, held-out sets and two feedback gains; a short twin babble trial; Figs. 10a, 10b and 11 on the
CC plant (fig11 with the condition applied every 3 samples) and a short fig11 on the twin. The CC runs
use the range data they were recorded with (tests/data/ranges_v2.json); the two twin entries depend on
the twin's model and were re-recorded with the twin v3 (models/CHANGELOG.md 0.3.0), by the same calls.

The reference was recorded on an Intel Xeon, so these tests check the cross-machine promise
(tests/promises.py): the same structure, counts and seeds exactly, every float within round-off.
Tolerance: measured against the recording, a fresh run differs by at most 1.1e-10 m absolute and
6.3e-9 relative (the 1200-sample CC babble run, where goal babbling has the longest to amplify
round-off; the other runs 2.4e-13 m), on an AMD EPYC with AVX2 and with numpy's SIMD dispatch off and
OpenBLAS's Prescott kernels. atol = 1e-8 m and rtol = 1e-6 leave two orders of margin and still catch
the smallest change of the algorithm: the learning rate changed by a factor 1 + 1e-9 moves the final
errors of that run by 1.4e-6 m (by 1 + 1e-6: 0.8 mm). Wall times aside.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from promises import assert_matches_reference
from bha.experiments import nonstationary as ns
from bha.experiments.babble import TrialConfig, babble_trial, plant_factory_for, run_experiment

REFERENCE = json.loads((Path(__file__).parent / "data" / "runner_reference.json").read_text())
pytestmark = pytest.mark.reference


@pytest.fixture(scope="module", autouse=True)
def ranges_v2():
    """The CC plant's Q as recorded: models/ranges.json of the twin v2 (the twin v3 re-measured it)."""
    from bha.twin import ranges

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(ranges, "ranges_path", lambda: Path(__file__).parent / "data" / "ranges_v2.json")
        yield


def _matches(got, ref) -> None:
    assert_matches_reference(got, ref, rtol=1e-6, atol=1e-8)


ADDED_LATER = ("heldout_inside_diverged", "heldout_outside_diverged")  # feedback keys added after the recording (issue 23)


def _babble_doc(res) -> dict:
    j = res.to_json()
    for k in ("wall_s", "learner"):
        j.pop(k)
    for k in ADDED_LATER:
        assert isinstance((j["feedback"] or {}).pop(k, 0), int)
    j["errors"] = [e.tolist() for e in res.errors]
    j["history_x"] = None if res.history_x is None else res.history_x.tolist()
    return j


@pytest.fixture(scope="module")
def cc_run(tmp_path_factory):
    cfg = TrialConfig(plant="cc", samples=1200, eval_every=400, eval_at=(500,), trials=2, seed=3, heldout=50, feedback_alphas=(0.1,))
    return run_experiment(cfg, out=tmp_path_factory.mktemp("cc"), workers=1)


def test_babble_cc_trials_are_unchanged(cc_run):
    results, _ = cc_run
    _matches([_babble_doc(r) for r in results], REFERENCE["babble_cc"])


def test_babble_twin_trial_is_unchanged(cc_run):
    _, grid = cc_run
    cfg = TrialConfig(plant="twin", samples=40, eval_every=20, settle_s=0.4, trials=1, seed=1, heldout=5, feedback=False)
    _matches(_babble_doc(babble_trial(cfg, plant_factory_for(cfg), 0, grid=grid)), REFERENCE["babble_twin"])


@pytest.mark.parametrize("experiment, plant, seed, options", [
    ("fig10a", "cc", 11, dict(samples=1000, onset=500, eval_every=250)),
    ("fig10b", "cc", 11, dict(samples=1000, onset=500, eval_every=250)),
    ("fig11", "cc", 11, dict(samples=1000, onset=500, eval_every=250, condition_every=3)),
    ("fig11", "twin", 5, dict(samples=40, onset=20, eval_every=20, settle_s=0.4)),
])
def test_nonstationary_trials_are_unchanged(cc_run, experiment, plant, seed, options):
    _, grid = cc_run
    got = ns.nonstationary_trial(ns.NonstationaryConfig.quick(experiment, plant, workers=1, **options), 0, seed, grid.to_dict())
    got.pop("wall_s")
    other = got.pop("off_other_reading", None)  # added after the recording (issue 23): fig10b on the CC plant only
    assert (other is not None) == (experiment == "fig10b" and plant == "cc")
    _matches(got, REFERENCE[f"nonstationary_{'twin_' if plant == 'twin' else ''}{experiment}"])

"""The one trial runner (experiments/runner.py) gives exactly the numbers of the two loops it replaced.

tests/data/runner_reference.json was measured at commit 83a5326, before the runner existed, with the
same calls as below under their old names (``experiments.babble.run_trial``,
``experiments.nonstationary.run_trial``): a two-trial CC babble run with checkpoints, extra evaluation
points, held-out sets and two feedback gains; a short twin babble trial; Figs. 10a, 10b and 11 on the
CC plant (fig11 with the condition applied every 3 samples) and a short fig11 on the twin. The
comparison is exact (JSON text of the floats), wall times aside.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from experiments import nonstationary as ns
from experiments.babble import TrialConfig, babble_trial, plant_factory_for, run_experiment

REFERENCE = json.loads((Path(__file__).parent / "data" / "runner_reference.json").read_text())


def _same(got, ref) -> bool:
    return json.dumps(got, sort_keys=True) == json.dumps(ref, sort_keys=True)  # NaN == NaN as text


def _babble_doc(res) -> dict:
    j = res.to_json()
    for k in ("wall_s", "learner"):
        j.pop(k)
    j["errors"] = [e.tolist() for e in res.errors]
    j["history_x"] = None if res.history_x is None else res.history_x.tolist()
    return j


@pytest.fixture(scope="module")
def cc_run(tmp_path_factory):
    cfg = TrialConfig(plant="cc", samples=1200, eval_every=400, eval_at=(500,), trials=2, seed=3, heldout=50, feedback_alphas=(0.1,))
    return run_experiment(cfg, out=tmp_path_factory.mktemp("cc"), workers=1)


def test_babble_cc_trials_are_unchanged(cc_run):
    results, _ = cc_run
    assert _same([_babble_doc(r) for r in results], REFERENCE["babble_cc"])


def test_babble_twin_trial_is_unchanged(cc_run):
    _, grid = cc_run
    cfg = TrialConfig(plant="twin", samples=40, eval_every=20, settle_s=0.4, trials=1, seed=1, heldout=5, feedback=False)
    assert _same(_babble_doc(babble_trial(cfg, plant_factory_for(cfg), 0, grid=grid)), REFERENCE["babble_twin"])


@pytest.mark.parametrize("experiment, plant, seed, options", [
    ("fig10a", "cc", 11, dict(samples=1000, onset=500, eval_every=250)),
    ("fig10b", "cc", 11, dict(samples=1000, onset=500, eval_every=250)),
    ("fig11", "cc", 11, dict(samples=1000, onset=500, eval_every=250, condition_every=3)),
    ("fig11", "twin", 5, dict(samples=40, onset=20, eval_every=20, settle_s=0.4)),
])
def test_nonstationary_trials_are_unchanged(cc_run, experiment, plant, seed, options):
    _, grid = cc_run
    got = ns.nonstationary_trial(ns.quick_config(experiment, plant, workers=1, **options), 0, seed, grid.to_dict())
    got.pop("wall_s")
    assert _same(got, REFERENCE[f"nonstationary_{'twin_' if plant == 'twin' else ''}{experiment}"])

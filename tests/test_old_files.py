"""Files written before the move to the one ``bha`` namespace (0.1.0: learner files, a finished run folder
and an interrupted run's checkpoint in tests/data/run_v0_1, the shipped baseline learners) still load."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from bha import models
from bha.experiments.babble_report import row
from bha.experiments.babble_results import result_from_state
from bha.experiments.engine.checkpoint import load_checkpoint
from bha.experiments.engine.runner import load_result
from bha.learning.goal_babbling import BabblingConfig, GoalBabbler
from bha.learning.llm import LocalLinearMap
from bha.learning.workspace import GridSpec, psi, target_grid

OLD = Path(__file__).parent / "data" / "run_v0_1"
RANGES_V2 = Path(__file__).parent / "data" / "ranges_v2.json"  # models/ranges.json of the twin v2


@pytest.mark.parametrize("path", [models.path("baseline_cc.npz"), models.path("baseline_twin.npz"), OLD / "finished" / "trial_0_seed0.npz"])
def test_old_learner_files_load_and_predict(path):
    m = LocalLinearMap.load(path)
    grid = GridSpec.from_dict(json.loads((OLD / "finished" / "grid.json").read_text()))
    q = m.predict(psi(target_grid(grid)))
    assert q.shape == (120, 9) and np.all(np.isfinite(q)) and np.all((0.0 < q) & (q < 0.5))


@pytest.mark.reference
def test_an_old_learner_evaluates_to_the_number_its_run_recorded():
    """Cross-machine promise (tests/promises.py): the noise-free CC plant settles the same commands, so the
    0.1.0 learner's evaluation equals the run's last recorded one within round-off."""
    from bha.experiments.evaluate import evaluate_learner
    from bha.twin import ranges

    folder = OLD / "finished"
    with pytest.MonkeyPatch.context() as mp:  # the CC plant's Q as the run had it (the twin v2's Table I)
        mp.setattr(ranges, "ranges_path", lambda: RANGES_V2)
        res = evaluate_learner(folder / "trial_0_seed0.npz", "cc")
    recorded = json.loads((folder / "results.json").read_text())["trials"][0]["mean_m"][-1]
    assert res["mean_m"] == pytest.approx(recorded, rel=1e-9)


def test_an_old_finished_run_folder_reads_back():
    folder = OLD / "finished"
    config = json.loads((folder / "config.json").read_text())
    res = result_from_state(load_result(folder, "trial_0_seed0", {"config": config}))
    results = json.loads((folder / "results.json").read_text())
    assert res.samples == results["trials"][0]["samples"] == [0, 200, 400]
    assert res.mean == results["trials"][0]["mean_m"]
    cells = row(folder)  # the comparison row of `bha babble` runs
    assert cells[1] == "llm" and cells[0].startswith("finished (1 seeds)")


def test_an_old_checkpoint_loads_into_a_babbler():
    folder = OLD / "interrupted"
    state = load_checkpoint(folder, "trial_0_seed0")
    assert state["babbler"]["t"] == 200
    from bha.twin.cc_plant import CCPlant

    grid = GridSpec.from_dict(json.loads((folder / "grid.json").read_text()))
    b = GoalBabbler(CCPlant(seed=0), psi(target_grid(grid)), BabblingConfig(), seed=0, record_every=10)
    b.load_state_dict(state["babbler"])
    b.plant.set_state(__import__("bha.experiments.engine.checkpoint", fromlist=["x"]).plant_state_from_tree(b.plant, state["plant"]))
    b.step()
    assert b.t == 201

"""studies.twin_floor: what limits a feedforward map on the twin (consistency of its three parts)."""

from __future__ import annotations

import numpy as np

from bha.experiments.targets import targets_path
from studies.twin_floor import floor
from bha.learning.goal_babbling import GoalBabbler
from bha.learning.targets import load_targets
from bha.learning.workspace import psi


def test_parts_are_consistent_and_the_controller_holds_lengths_within_its_band(tmp_path):
    from bha.twin.cc_plant import CCPlant

    X = load_targets(targets_path()).targets
    b = GoalBabbler(CCPlant(), psi(X), seed=0)
    for _ in range(1500):
        b.step()
    b.llm.save(tmp_path / "g.npz")
    subset = X[::12]  # 10 targets across layers and rings
    r = floor(tmp_path / "g.npz", subset, samples=10)
    groups = r["by_pinned"].values()
    assert sum(g["n"] for g in groups) == len(subset)
    # per target |e_fwd - e_rev| <= |x_fwd - x_rev|, so the group means obey it too
    for g in groups:
        assert abs(g["mean_cm"] - g["reverse_order_mean_cm"]) * 10 <= g["history_mm"] + 1e-9
    s = r["samples"]
    assert s["n"] == 5
    # triangle inequality per sample: |x_rest - x_t| <= |moved - x_rest| + |moved - x_t|
    assert s["rest_vs_moving_mm"] <= s["length_part_mm"] + s["motion_part_mm"] + 1e-9
    # reached lengths, commanded again: held within the controller's 1.5 mm release band
    assert 0.0 < s["rest_lengths_mm"] < 1.5


def test_bad_sample_count_exits_2_naming_the_option(tmp_path, capsys):
    import pytest

    from studies.twin_floor import main
    from bha.learning.llm import LocalLinearMap

    LocalLinearMap(np.array([0.8, 1.5, 1.5]), np.full(9, 0.215)).save(tmp_path / "g.npz")
    with pytest.raises(SystemExit) as exc:
        main(["--learner", str(tmp_path / "g.npz"), "--samples", "0"])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and "--samples: need an integer in 1..10^9, got '0'" in err and "Traceback" not in err

"""The issue-23 studies: the selection refuses the reported seeds, the twin's C study refuses a learner
without a range-aware deployment, and its hull-holding rows shrink the hulls as stated."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
from bha import models

ROOT = Path(__file__).resolve().parents[1]
BASELINE_CC = models.path("baseline_cc.npz")


def _run(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", *argv], cwd=ROOT, capture_output=True, text=True, timeout=120)


def test_selection_refuses_the_reported_seeds(tmp_path):
    r = _run("studies.range_selection", "--seeds", "5", "12", "--out", str(tmp_path / "sel"))
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == [r.stderr.strip()] and "--seeds" in r.stderr and "10-14" in r.stderr
    assert not (tmp_path / "sel").exists()  # refused before any work


def test_twin_c_refuses_a_plain_learner():
    r = _run("studies.twin_c", "--learner", str(BASELINE_CC))
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and "--learner" in r.stderr and "range-aware" in r.stderr


def test_selection_summary_scores_against_the_contract():
    from studies.range_selection import GOALS, summarise

    rows = [{"mean_30k_m": 0.015, "mean_90k_m": 0.006, "outside_90k_m": 0.01, "diverged": 1, "fallback": 0},
            {"mean_30k_m": 0.015, "mean_90k_m": 0.006, "outside_90k_m": 0.03, "diverged": 2, "fallback": 3}]
    s = summarise(rows)
    assert s["diverged"] == 3 and s["fallback"] == 3  # summed over the seeds, not averaged
    assert s["score"] == 1 + 1 + 2  # each mean over its goal
    assert set(GOALS) <= set(s)


def test_twin_holds_shrunk_hull_vertices():
    """holdable: margins are shrink x the segment's largest spread, and every vertex is held and reported."""
    from bha.learning.llm import LocalLinearMap
    from bha.learning.observed import hull_vertices
    from bha.learning.range_aware import RangeAwareMap
    from bha.twin.cc_plant import CCPlant
    from studies.twin_c import holdable

    g = LocalLinearMap.load(BASELINE_CC)
    plant = CCPlant(seed=0)
    rng = np.random.default_rng(0)
    obs = [plant.step(c) for c in rng.uniform(0.19, 0.27, size=(400, 9))]  # executed postures: inside Q
    q, x = np.array([o.q for o in obs]), np.array([o.x for o in obs])
    spread = np.full(9, 0.5e-3)
    spread[4] = 1e-3  # segment 2's largest
    m = RangeAwareMap(g, q, x, [hull_vertices(q[:, s : s + 3]) for s in range(0, 9, 3)], spread)
    rows = holdable(m, shrinks=(0.0, 2.0), per_segment=2)
    assert [r["shrink"] for r in rows] == [0.0, 2.0]
    np.testing.assert_allclose(rows[0]["margin_mm"], 0.0)
    np.testing.assert_allclose(rows[1]["margin_mm"], [1.0, 2.0, 1.0])
    for r in rows:
        for s in r["segments"]:
            assert s["vertices"] == 2 and 0.0 <= s["saturated_fraction"] <= 1.0
            assert 0.0 <= s["rest_off_median_mm"] <= s["rest_off_p90_mm"] < 100.0

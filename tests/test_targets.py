"""X* as data (bha.learning.targets, bha.experiments.targets): the packaged file's geometry and reach, clear
errors for bad files, and an explicit unreachable_targets record for targets outside the reach."""

from __future__ import annotations

import json

import numpy as np
import pytest

from bha.experiments.targets import targets_path
from bha.learning.targets import K, distance_outside, in_volume, load_targets
from bha.learning.workspace import spherical


def test_packaged_file_has_fig4_geometry_reachable_targets_and_held_out_sets():
    ts = load_targets(targets_path())
    assert ts.targets.shape == (K, 3) and ts.inside.shape == (1000, 3) and ts.outside.shape == (1000, 3)
    s = spherical(ts.targets).reshape(3, 4, 10, 3)
    np.testing.assert_allclose(np.diff(s[..., 2], axis=2) % (2 * np.pi), 2 * np.pi / 10, atol=1e-9)  # 10 azimuths
    assert np.all(np.diff(s[:, 0, 0, 0]) > 0)  # 3 layers
    assert ts.meta["survey"]["postures"] >= 1_000_000
    assert ts.meta["reach"]["targets_nearest_survey_m"]["max"] <= 0.005
    assert np.all(in_volume(ts.inside, ts.grid))
    d = distance_outside(ts.outside, ts.grid)
    assert np.all(d > 0) and np.all(d <= 0.05)


def _write(tmp_path, **changes):
    doc = json.loads(targets_path().read_text())
    doc.update(changes)
    p = tmp_path / "t.json"
    p.write_text(json.dumps(doc).replace("NaN", "NaN"))
    return p


def test_bad_targets_files_raise_value_errors_naming_the_problem(tmp_path):
    doc = json.loads(targets_path().read_text())
    bad = [row[:] for row in doc["targets"]]
    bad[3][1] = float("nan")
    with pytest.raises(ValueError, match="NaN"):
        load_targets(_write(tmp_path, targets=bad))
    with pytest.raises(ValueError, match="shape"):
        load_targets(_write(tmp_path, targets=doc["targets"][:100]))
    with pytest.raises(ValueError, match="shape"):
        load_targets(_write(tmp_path, inside=[[1.0, 2.0]]))
    with pytest.raises(ValueError, match="not found"):
        load_targets(tmp_path / "missing.json")
    (tmp_path / "x.json").write_text("{")
    with pytest.raises(ValueError, match="JSON"):
        load_targets(tmp_path / "x.json")


def test_babble_with_far_targets_reports_them_as_unreachable(tmp_path):
    from bha.experiments.cli import main

    grid = tmp_path / "grid.json"
    argv = ["babble", "--plant", "cc", "--quick", "--samples", "200", "--eval-every", "200", "--heldout", "5",
            "--no-feedback", "--grid", str(grid), "--out", str(tmp_path / "run"), "--workers", "1"]
    # beyond the trunk's greatest reach (1.01 m, bha.twin.reach): refused before any work (#21)
    grid.write_text(json.dumps({"radii": [1.0, 1.05, 1.1], "polar": [0.1, 0.2, 0.3, 0.4]}))
    assert main(argv) == 2 and not (tmp_path / "run").exists()
    # within it, but beyond the surveyed reach (~0.88 m): run, counted and announced
    grid.write_text(json.dumps({"radii": [0.98, 0.99, 1.0], "polar": [0.1, 0.2, 0.3, 0.4]}))
    rc = main(argv)
    assert rc == 0
    doc = json.loads((tmp_path / "run" / "results.json").read_text())
    assert doc["unreachable_targets"]["count"] == K
    assert doc["unreachable_targets"]["max_distance_m"] > 0.05
    cfg = json.loads((tmp_path / "run" / "config.json").read_text())
    assert cfg["targets"].endswith("targets.json")

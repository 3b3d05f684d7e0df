"""The sensitivity analysis (bha.experiments.uncertainty): factors, variants and the index estimates."""

from __future__ import annotations

import numpy as np
import pytest

from bha.experiments.uncertainty import analyse, factors, variant
from bha.twin.param_meta import rows
from bha.twin.twin_params import default_params


def test_every_assumed_parameter_is_a_factor_with_its_range() -> None:
    names = {f.name: f for f in factors()}
    assumed = [p for p, _, m in rows(default_params(), "params.") if m["source"] == "assume"]
    assert assumed, "the twin declares assumed parameters"
    for path in assumed:
        name = path.replace("params.segments[0].", "params.segments[*].").replace("params.segments[1].", "params.segments[*].").replace("params.segments[2].", "params.segments[*].")
        assert name in names, path
        f = names[name]
        assert np.all(np.asarray(f.low) < np.asarray(f.high)), name
    assert "controller.tau_cl" in names and "controller.release" in names  # the controller's share is measured


def test_variant_sets_the_values_and_derives_segments() -> None:
    fs = factors()
    k = [f.name for f in fs].index("params.segments[*].stop_min")
    c = [f.name for f in fs].index("controller.tau_cl")
    point = np.full(len(fs), 0.5)
    point[k], point[c] = 0.0, 1.0
    v = variant(point, fs)
    assert all(s.stop_min == pytest.approx(fs[k].low) for s in v.config.params.segments)
    assert v.controller.tau_cl == pytest.approx(fs[c].high)
    log = next(f for f in fs if f.log)
    assert log.value(0.5) == pytest.approx(np.sqrt(log.low * log.high))


def test_indices_are_the_sobol_indices_of_a_linear_model() -> None:
    from SALib.sample import morris

    b = np.array([3.0, 1.0, 0.0, 0.5])
    problem = {"num_vars": 4, "names": list("abcd"), "bounds": [[0.0, 1.0]] * 4}
    X = morris.sample(problem, 400, num_levels=4, seed=1)
    idx = analyse(problem, X, X @ b, 4)
    sobol = b**2 / np.sum(b**2)
    for name, s in zip("abcd", sobol):
        assert idx[name]["first"] == pytest.approx(s, abs=0.03)
        assert idx[name]["total"] == pytest.approx(idx[name]["first"], abs=1e-9)  # no interactions: sigma = 0
    # an interaction shows as total > first
    y = X[:, 0] * X[:, 1] * 4 + X[:, 2]
    idx = analyse(problem, X, y, 4)
    assert idx["a"]["total"] > idx["a"]["first"] + 0.05 and idx["d"]["total"] == 0.0


def test_quick_run_contract(tmp_path) -> None:
    """`bha validate uncertainty --plant twin --quick --json`: the issue's keys, bands around the nominal."""
    import json
    import subprocess
    import sys

    run = subprocess.run([sys.executable, "-m", "bha.experiments.cli", "validate", "uncertainty", "--plant", "twin", "--quick",
                          "--json", "--out", str(tmp_path)], capture_output=True, text=True, timeout=900)
    assert run.returncode == 0, run.stderr
    res = json.loads(run.stdout.splitlines()[-1])
    assert {p["name"] for p in res["parameters"]} and all({"name", "low", "high", "source"} <= set(p) for p in res["parameters"])
    assert {"dyn_vs_kin_mean_m", "table1_max_error_m", "repeatability_D_m", "settling_median_s"} <= set(res["outputs"])
    for name, o in res["outputs"].items():
        assert set(o["indices"]) == {p["name"] for p in res["parameters"]}, name
    # a dependency the physics fixes: the chamber held at its compression stop fills a volume set by it
    fill = res["outputs"]["fill_short_s"]
    assert fill["p05"] < fill["p95"] and fill["indices"]["params.segments[*].stop_min"]["total"] > 0.5
    assert fill["indices"]["params.segments[*].k_stop_cubic"]["total"] < 0.01
    assert (tmp_path / "twin_uncertainty.png").is_file() and (tmp_path / "uncertainty_twin.json").is_file()

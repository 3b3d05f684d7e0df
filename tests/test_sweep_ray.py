"""`bha sweep --backend ray`: a local Ray runtime of 2 CPUs (started once for this module) gives the
numbers of the process pool, streams results and retries a failed run once (issue 12)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
from sweep_helpers import always_fail, fail_first_attempt

from bha.experiments.engine.backends import stream
from bha.experiments.cli import main

os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")  # the local runtime on loopback (bha.experiments.engine.backends)
ray = pytest.importorskip("ray", reason="the [ray] extra is not installed")

CONTRACT = ["sweep", "babbling.sigma=0.0025,0.005", "--seeds", "2", "--samples", "600", "--plant", "cc", "--json"]


def _start_ray() -> None:
    import logging

    # the workers import sweep_helpers from this folder, as the test process does
    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False, logging_level=logging.ERROR,
             runtime_env={"env_vars": {"PYTHONPATH": str(Path(__file__).parent)}})


@pytest.fixture(scope="module", autouse=True)
def local_ray():
    _start_ray()
    yield
    ray.shutdown()


def test_ray_and_processes_give_identical_numbers(capsys, tmp_path):
    outputs = {}
    for backend in ("processes", "ray"):
        assert main(CONTRACT + ["--backend", backend, "--out", str(tmp_path / backend)]) == 0
        outputs[backend] = capsys.readouterr().out
    assert outputs["ray"] == outputs["processes"]  # the JSON text: every digit
    runs = json.loads(outputs["ray"])["runs"]
    assert len(runs) == 4 and all(r["final_mean_m"] > 0 for r in runs)
    assert (tmp_path / "ray" / "babbling.sigma=0.005" / "run_seed1.json").is_file()


def test_ray_retries_a_failed_task_once_then_reports_it(tmp_path, capsys):
    got = sorted(stream(fail_first_attempt, [(str(tmp_path), x) for x in range(3)], backend="ray"))
    assert got == [(0, 0, None), (1, 1, None), (2, 4, None)]
    assert sorted(stream(always_fail, [(5,)], backend="ray")) == [(0, None, "ValueError: run 5 cannot run second line")]
    assert capsys.readouterr().out == ""  # nothing of Ray's on stdout, where the sweep's JSON goes


def test_tasks_declare_one_cpu_and_worker_errors_reach_the_report(tmp_path):
    """Issue 21: each task holds the one CPU it uses; a failed run's worker traceback and host/pid reach
    results.json and report.md."""
    from sweep_helpers import assigned_cpus

    assert list(stream(assigned_cpus, [()], backend="ray")) == [(0, 1.0, None)]
    ((_, _, error),) = stream(always_fail, [(5,)], backend="ray")
    assert "in always_fail" in error.traceback and "ValueError: run 5 cannot run" in error.traceback
    assert error.where.startswith("ray worker pid ")


def test_ray_runtime_env_ships_the_package_to_the_workers(tmp_path, monkeypatch):
    """--ray-runtime-env: the workers import bha from the copy Ray shipped (py_modules), not from the checkout."""
    import bha
    from sweep_helpers import where_is_bha

    from bha.experiments.engine.backends import package_runtime_env

    env = package_runtime_env(str(tmp_path))
    assert (Path(env["py_modules"][0]) / "learning" / "llm.py").is_file() and (Path(env["py_modules"][0]) / "models" / "targets.json").is_file()
    ((_, plain, _),) = stream(where_is_bha, [()], backend="ray")
    assert Path(plain) == Path(bha.__file__).parent
    with pytest.raises(ValueError, match="--ray-runtime-env: Ray is already initialised"):  # a job's folder goes with ray.init
        list(stream(where_is_bha, [()], backend="ray", runtime_env=env))
    ray.shutdown()  # the module's runtime: bha starts its own with the package (as `bha sweep --ray-runtime-env` does)
    monkeypatch.setenv("PYTHONPATH", str(Path(__file__).parent))  # sweep_helpers, for the workers of that runtime
    try:
        ((_, shipped, error),) = stream(where_is_bha, [()], backend="ray", workers=1, runtime_env=env)
    finally:
        _start_ray()
    assert error is None and "runtime_resources" in shipped and Path(shipped) != Path(bha.__file__).parent

"""Bad input through the real `bha` console script: exit code 2, one line naming the argument or the
file, no traceback, nothing written (issue #11).

Every invocation must fail in its checks, before any work, so the table runs in parallel in a few
seconds of interpreter starts.
"""

from __future__ import annotations

import importlib
import json
import os
import shutil
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from bha.learning.llm import LocalLinearMap

_SCRIPT = Path(sys.executable).with_name("bha")
BHA = [str(_SCRIPT)] if _SCRIPT.is_file() else [sys.executable, "-m", "bha.experiments.cli"]

# every command that writes into --out, with the arguments of a run that would otherwise start
OUT_COMMANDS = {
    "babble": ["babble", "--quick"],
    "render": ["render", "babble", "--quick"],
    "validate": ["validate", "fig3", "--plant", "cc", "--quick"],
    "main": ["main", "--quick"],
    "reproduce": ["reproduce", "sec4", "--quick", "--plants", "cc"],
    "nonstationary": ["nonstationary", "fig10a", "--quick", "--plant", "cc"],
    "sweep": ["sweep", "delays", "--quick"],
    "evaluate": ["evaluate", "{learner}"],
}
FILE_OUT_COMMANDS = {  # commands whose --out is a file
    "report": ["report", "{finished}"],
}


def _bha(argv: list[str], cwd: Path, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    env = {**{k: v for k, v in os.environ.items() if k != "BHA_DEBUG"}, **(env or {})}
    return subprocess.run([*BHA, *argv], cwd=cwd, capture_output=True, text=True, env=env, timeout=120)


def _tree(root: Path) -> dict[str, float | None]:
    """Every path under ``root``, files with their modification time (what a run might have written;
    a folder's own time changes with the checks' create-and-remove probe files)."""
    return {str(p.relative_to(root)): p.stat().st_mtime if p.is_file() else None for p in root.rglob("*")}


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("inputs")
    f = {
        "learner": d / "learner.npz",
        "garbage": d / "garbage.npz",
        "text": d / "notes.txt",
        "untagged": d / "untagged.npz",
        "strings": d / "strings.npy",
        "nan": d / "nan.npy",
        "shape": d / "shape.npy",
        "grid_bad": d / "grid.json",
        "targets_nan": d / "targets_nan.json",
        "targets_shape": d / "targets_shape.json",
        "afile": d / "afile",
        "empty": d / "empty",
        "corrupt_run": d / "corrupt_run",
        "run": d / "run",
        "notarun": d / "notarun",
        "root": d / "root",
        "fake_pkg": d / "fake",
        "unfinished": d / "unfinished",
        "finished": d / "finished",
        "finished_sweep": d / "finished_sweep",
    }
    LocalLinearMap(np.zeros(3), np.full(9, 0.225)).save(f["learner"], grid_radii=np.array([0.1, 0.2]), grid_polar=np.array([0.3, 0.6]))
    f["garbage"].write_bytes(np.random.default_rng(0).bytes(300))
    f["text"].write_text("not a learner\n")
    np.savez(f["untagged"], prototypes=np.zeros((1, 3)))
    np.save(f["strings"], np.array([["a", "b", "c"]]))
    np.save(f["nan"], np.array([[0.0, 0.0, 0.8], [np.nan, 0.0, 0.8]]))
    np.save(f["shape"], np.zeros((4, 2)))
    f["grid_bad"].write_text("{ not json")
    from bha.experiments.targets import targets_path

    doc = json.loads(targets_path().read_text())
    f["targets_nan"].write_text(json.dumps({**doc, "inside": [[float("nan"), 0.0, 0.8], *doc["inside"][1:]]}))
    f["targets_shape"].write_text(json.dumps({**doc, "targets": doc["targets"][:-1]}))
    f["afile"].write_text("x")
    f["empty"].mkdir()
    f["corrupt_run"].mkdir()
    (f["corrupt_run"] / "config.json").write_text("{ truncated")
    f["run"].mkdir()
    (f["run"] / "config.json").write_text("{}")
    f["notarun"].mkdir()
    (f["notarun"] / "photo.jpg").write_bytes(b"x")
    for key, kind, report in (("unfinished", "babble", False), ("finished", "babble", True), ("finished_sweep", "sweep", True)):
        f[key].mkdir()
        (f[key] / "config.json").write_text(json.dumps({"format": "bha-run-v1", "kind": kind}))
        if report:
            (f[key] / "report.md").write_text("# a run\n")
    (f["root"] / "sec4" / "r").mkdir(parents=True)
    (f["root"] / "sec4" / "r" / "config.json").write_text("[1, 2")
    # a copy of the package whose packaged ranges.json is broken, found first through PYTHONPATH: the
    # code is the checkout's (linked), the data folder bha.models a copy with the bad file
    import bha
    import bha.models

    fake = f["fake_pkg"] / "bha"
    fake.mkdir(parents=True)
    for name in ("twin", "learning", "experiments", "gym"):
        (fake / name).symlink_to(Path(importlib.import_module(f"bha.{name}").__file__).parent, target_is_directory=True)
    for src in Path(bha.__file__).parent.glob("*.py"):
        (fake / src.name).symlink_to(src)
    models = fake / "models"
    shutil.copytree(Path(bha.models.__file__).parent, models)
    (models / "ranges.json").write_text(json.dumps({"segments": [{"pressure_bar": [[0.0, 0.0, 0.0]] * 8, "length_m": [[-0.2, 0.2, 0.2]] * 8}] * 3}))
    return f


def _cases(f: dict[str, Path]) -> list[tuple[list[str], str, dict[str, str] | None]]:
    """(argv, text the one-line message must contain, extra environment)."""
    L = str(f["learner"])
    cases: list[tuple[list[str], str, dict[str, str] | None]] = []
    # 1. unusable output paths, for every command that writes
    for name, base in OUT_COMMANDS.items():
        base = [a.replace("{learner}", L) for a in base]
        for out, why in ((f["afile"], "is an existing file"), ("/dev/null", "under /dev"), ("/proc/bha", "under /proc"),
                         ("/sys/bha", "under /sys"), (f["afile"] / "sub", "is a file")):
            cases.append(([*base, "--out", str(out)], f"--out: {out}" if why != "is a file" else why, None))
    for name, base in FILE_OUT_COMMANDS.items():
        base = [a.replace("{finished}", str(f["finished"])) for a in base]
        for out, why in (("/dev/null", "under /dev"), ("/proc/bha.html", "under /proc"), (f["empty"], "is a folder"),
                         (f["afile"] / "sub.html", "is an existing file, not a folder")):
            cases.append(([*base, "--out", str(out)], why, None))
    # 2. `bha report`: finished bha results folders only
    cases += [
        (["report", str(f["empty"])], f"DIR: {f['empty']} is not a bha results folder", None),
        (["report", str(f["run"])], f"DIR: {f['run']} is not a bha results folder", None),
        (["report", str(f["empty"] / "nosuch")], f"DIR: no such folder: {f['empty'] / 'nosuch'}", None),
        (["report", str(f["unfinished"])], f"DIR: {f['unfinished']} has no report.md: the run has not finished", None),
        (["report", str(f["finished"]), str(f["finished"])], "DIR: the same folder is given twice", None),
        (["report", str(f["finished"]), str(f["finished_sweep"]), "--md", "t.md"], f"--md: the comparison table needs `bha babble` runs; {f['finished_sweep']}", None),
        (["report", str(f["finished_sweep"]), "--plot", "c.png"], "--plot: no goal-babbling run among DIR", None),
        (["report"], "the following arguments are required: DIR", None),
    ]
    # 3. corrupt learner files
    for key in ("garbage", "text", "untagged", "strings"):
        cases.append((["evaluate", str(f[key])], "LEARNER: not a learner file (", None))
        cases.append((["render", "grid", "--learner", str(f[key])], "--learner: not a learner file (", None))
    cases.append((["evaluate", str(f["empty"] / "missing.npz")], "LEARNER: no such file", None))
    # 4. targets files
    cases += [
        (["evaluate", L, "--targets", str(f["strings"])], f"--targets: {f['strings']}", None),
        (["evaluate", L, "--targets", str(f["nan"])], "--targets: " + str(f["nan"]) + " contains NaN", None),
        (["evaluate", L, "--targets", str(f["shape"])], "--targets: " + str(f["shape"]) + " has shape (4, 2)", None),
        (["evaluate", L, "--targets", str(f["text"])], "--targets: " + str(f["text"]) + " is not a .npy", None),
    ]
    # 4b. targets files of X* and the held-out sets (babble, nonstationary) and the issue-10 learner options
    for argv in (["babble", "--quick"], ["nonstationary", "fig10b", "--quick", "--plant", "cc"]):
        cases += [
            ([*argv, "--targets", str(f["targets_nan"])], f"--targets: targets file {f['targets_nan']}: 'inside' contains NaN", None),
            ([*argv, "--targets", str(f["targets_shape"])], f"--targets: targets file {f['targets_shape']}: 'targets' must have shape (120, 3)", None),
            ([*argv, "--targets", str(f["text"])], f"--targets: targets file {f['text']}: cannot read it as JSON", None),
            ([*argv, "--targets", str(f["empty"] / "none.json")], f"--targets: no such file: {f['empty'] / 'none.json'}", None),
        ]
    cases += [
        (["babble", "--regressor", "bogus"], "--regressor: invalid choice: 'bogus'", None),
        (["babble", "--quick", "--eval-at", "5000"], "--eval-at: need sample counts in 1..samples (3000)", None),
        (["babble", "--eval-at", "0"], "--eval-at: need an integer in 1..10^9, got '0'", None),
        (["babble", "--set", "babbling.rls_forgetting=0"], "--set: babbling.rls_forgetting=0.0: rls_forgetting: need 0 < beta <= 1", None),
        (["babble", "--set", "babbling.rls_forgetting=1.5"], "--set: babbling.rls_forgetting=1.5: rls_forgetting: need 0 < beta <= 1", None),
        (["babble", "--set", "babbling.rls_forgetting=nan"], "--set: babbling.rls_forgetting=nan: need a finite number", None),
        (["babble", "--average", "0"], "--average: need a number in (0, 1], got '0'", None),
        (["babble", "--set", "babbling.rls_prior=-1"], "--set: babbling.rls_prior=-1.0: rls_prior: need a finite value > 0", None),
        (["babble", "--set", "babbling.rate_half_life=0"], "--set: babbling.rate_half_life=0.0: rate_half_life: need None or a finite number", None),
        (["babble", "--set", "babbling.radius=-0.1"], "--set: babbling.radius=-0.1: radius: need a finite value > 0", None),
        (["babble", "--set", "babbling.radius=abc"], "--set: babbling.radius=abc: need a finite number", None),
        (["babble", "--set", "babbling.nosuch=1"], "--set: babbling.nosuch: unknown parameter", None),
        (["babble", "--set", "babbling.radius"], "--set: need NAME=VALUE with one value", None),
        (["babble", "--set", "trial.seed=3"], "--set: trial.seed: set by --seed", None),
        (["babble", "--set", "twin.stiffness_scale=2"], "--set: twin.stiffness_scale=2.0: only with --plant twin", None),
        (["nonstationary", "fig10b", "--drift-units", "bogus"], "--drift-units: invalid choice: 'bogus'", None),
        (["nonstationary", "fig10b", "--seeds", "0"], "--seeds: need an integer in 1..10^5", None),
        (["nonstationary", "table1-drift", "--seeds", "2"], "--seeds: not for table1-drift", None),
        (["babble", "--set", "babbling.range_damping=0"], "--set: babbling.range_damping=0.0: range_damping: need a finite value > 0", None),
        (["babble", "--set", "babbling.range_iterations=0"], "--set: babbling.range_iterations=0: range_iterations: need an integer >= 1", None),
        (["babble", "--set", "babbling.range_shrink=-1"], "--set: babbling.range_shrink=-1.0: range_shrink: need a finite value >= 0", None),
        (["babble", "--set", "babbling.range_reservoir=100"], "--set: babbling.range_reservoir=100: range_reservoir: need an integer > range_neighbours (300)", None),
        (["targets", "build", "--survey", "0"], "--survey: need an integer in 1..10^9", None),
        (["targets", "build", "--survey", "999"], "--survey: need an integer >= 1000 postures, got 999", None),
        (["targets", "build", "--seed", "-1"], "--seed: need an integer in 0..", None),
        (["targets", "build", "--out", "/proc/t.json"], "--out: /proc/t.json is under /proc", None),
        (["targets", "show", "--out", str(f["text"])], f"--out: targets file {f['text']}: cannot read it as JSON", None),
    ]
    # 5. zero samples, everywhere
    for argv in (["babble"], ["main"], ["reproduce", "sec4"], ["nonstationary", "fig10a"], ["sweep", "delays"], ["render", "babble"], ["bench", "trial"]):
        cases.append(([*argv, "--samples", "0"], "--samples: need an integer in 1..10^9, got '0'", None))
    # 6. messages that must name the argument or the file
    for argv in (["babble"], ["evaluate", L], ["validate", "fig3"], ["render", "babble"], ["main"], ["reproduce", "sec4"],
                 ["nonstationary", "fig10a"], ["sweep", "delays"]):
        cases.append(([*argv, "--seed", "-1"], "--seed: need an integer in 0..", None))
    cases += [
        (["babble", "--trials", "0"], "--trials", None),
        (["babble", "--eval-every", "0"], "--eval-every", None),
        (["babble", "--workers", "0"], "--workers", None),
        (["babble", "--heldout", "-1"], "--heldout", None),
        (["babble", "--rate-hz", "nan"], "--rate-hz", None),
        (["babble", "--plant", "twin", "--rate-hz", "3"], "--rate-hz: the twin plant cannot sample at 3 Hz", None),
        (["babble", "--alpha", "0.02", "-1"], "--alpha", None),
        (["babble", "--plant", "robot"], "--plant: invalid choice: 'robot'", None),
        (["babble", "--grid", str(f["grid_bad"])], f"--grid: {f['grid_bad']}", None),
        (["babble", "--resume", "--out", str(f["corrupt_run"])], str(f["corrupt_run"] / "config.json"), None),
        (["reproduce", "sec4", "--resume", "--run-id", "r", "--out", str(f["root"])], str(f["root"] / "sec4" / "r" / "config.json"), None),
        (["babble", "--quick", "--out", str(f["empty"] / "x")], str(f["fake_pkg"] / "bha" / "models" / "ranges.json"), {"PYTHONPATH": str(f["fake_pkg"])}),
        (["evaluate", L], str(f["fake_pkg"] / "bha" / "models" / "ranges.json"), {"PYTHONPATH": str(f["fake_pkg"])}),
        (["reproduce", "sec4", "--plants", "cc,robot"], "--plants", None),
        (["nosuch"], "COMMAND: invalid choice", None),
        (["validate", "table1", "--plant", "cc"], "name: validation 'table1' does not exist for plant 'cc'", None),
    ]
    # 8. run folders
    for run_id in ("../../escape", "a/b", "..", "."):
        cases.append((["reproduce", "sec4", "--quick", "--run-id", run_id, "--out", str(f["empty"])], "--run-id: need a plain folder name", None))
        cases.append((["main", "--quick", "--run-id", run_id, "--out", str(f["empty"])], "--run-id: need a plain folder name", None))
    cases += [
        (["babble", "--quick", "--out", str(f["run"])], f"--out: {f['run']} already holds files", None),
        (["sweep", "delays", "--quick", "--out", str(f["run"])], f"--out: {f['run']} already holds files", None),
        (["nonstationary", "fig10a", "--quick", "--out", str(f["run"])], f"--out: {f['run']} already holds files", None),
        (["babble", "--quick", "--out", str(f["notarun"]), "--overwrite"], "--overwrite: " + str(f["notarun"]) + " is not a bha run folder", None),
        (["babble", "--quick", "--out", str(f["run"]), "--overwrite", "--resume"], "--resume, --overwrite: choose one", None),
        (["babble", "--resume", "--out", str(f["empty"])], f"--resume: nothing to resume in {f['empty']}", None),
        (["sweep", "delays", "--resume", "--out", str(f["empty"])], f"--resume: nothing to resume in {f['empty']}", None),
        (["main", "--resume"], "--resume: needs --run-id", None),
        (["main", "--resume", "--run-id", "none", "--out", str(f["empty"])], "--resume: nothing to resume", None),
        (["reproduce", "fig10a", "--resume", "--run-id", "x"], "--resume: fig10a cannot be resumed", None),
        (["nonstationary", "fig10a", "--report-only", "--out", str(f["empty"])], "--report-only: nothing to report", None),
    ]
    # 9. help gaps: options that do not apply, the renamed count, the reproduce names
    cases += [
        (["render", "posture", "--learner", L], "--learner: not used by `render posture`", None),
        (["render", "posture", "--n-targets", "2"], "--n-targets: not used by `render posture`", None),
        (["render", "posture", "--samples", "10"], "--samples: not used by `render posture`", None),
        (["render", "posture", "--targets", "3"], "unrecognized arguments: --targets 3", None),
        (["render", "grid", "--every", "2"], "--every: not used by `render grid`", None),
        (["render", "grid", "--n-targets", "500"], "--n-targets: the grid has 120 targets", None),
        (["render", "grid", "--learner", L, "--samples", "10"], "--samples: `render grid` pretrains only without --learner", None),
        (["reproduce", "banana"], "NAME: invalid choice: 'banana'", None),  # the full list: test_reproduce
    ]
    return cases


def test_bad_invocations_exit_2_with_one_line_and_write_nothing(files, tmp_path):
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    cases = _cases(files)
    before = _tree(files["learner"].parent), _tree(cwd)
    def timed(case):  # noqa: ANN001, ANN202
        t0 = time.perf_counter()
        return _bha(case[0], cwd, case[2]), time.perf_counter() - t0

    with ThreadPoolExecutor(max_workers=4) as pool:
        results, seconds = zip(*pool.map(timed, cases))
    if os.environ.get("BHA_TEST_TIMES"):
        for (argv, _, _), t in sorted(zip(cases, seconds), key=lambda x: -x[1])[:15]:
            print(f"{t:5.2f} s  bha {' '.join(argv)}")
    failures = []
    for (argv, expected, _), r in zip(cases, results):
        lines = r.stderr.strip().splitlines()
        ok = (r.returncode == 2 and len(lines) == 1 and lines[0].startswith("bha") and ": error: " in lines[0]
              and expected in lines[0] and "Traceback" not in r.stderr and r.stdout == "")
        if not ok:
            failures.append(f"bha {' '.join(argv)}\n  rc={r.returncode} stdout={r.stdout[-200:]!r}\n  stderr={r.stderr[-600:]!r}\n  wanted: {expected!r}")
    assert not failures, f"{len(failures)} of {len(cases)} bad invocations misbehaved:\n" + "\n".join(failures)
    assert (_tree(files["learner"].parent), _tree(cwd)) == before  # nothing written anywhere (no results/, no --out)


def test_debug_shows_the_traceback_of_an_error(files, tmp_path):
    for env in ({"BHA_DEBUG": "1"}, None):
        argv = ["babble", "--resume", "--out", str(files["empty"])] if env else ["--debug", "babble", "--resume", "--out", str(files["empty"])]
        r = _bha(argv, tmp_path, env)
        assert r.returncode == 1 and "Traceback" in r.stderr and "nothing to resume" in r.stderr


def test_a_failure_while_working_is_one_line_unless_debugging(monkeypatch, capsys):
    """A real bug (here: a KeyError inside a command) ends in one line with a hint, exit code 1."""
    import bha.experiments.cli.validate as validate
    from bha.experiments.cli import main

    def broken(args):  # noqa: ANN001
        raise KeyError("bug")

    monkeypatch.setattr(validate, "run", broken)
    assert main(["validate", "fig3", "--plant", "cc"]) == 1
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.startswith("bha validate: failed: KeyError") and "--debug" in line
    with pytest.raises(KeyError):
        main(["--debug", "validate", "fig3", "--plant", "cc"])


def test_targets_beyond_reach_are_counted_and_announced(files, tmp_path):
    far = tmp_path / "far.npy"
    np.save(far, np.array([[100.0, 0.0, 0.0], [0.0, 0.0, 0.8], [0.0, 0.0, -100.0]]))
    r = _bha(["evaluate", str(files["learner"]), "--targets", str(far), "--json", "--out", str(tmp_path / "ev")], tmp_path)
    assert r.returncode == 0, r.stderr
    (warning,) = r.stderr.strip().splitlines()
    assert warning.startswith("bha evaluate: warning: --targets: 2 of 3 targets") and "greatest reach" in warning
    doc = json.loads(r.stdout)
    assert doc["unreachable_targets"] == 2 and doc["n"] == 3 and 0.9 < doc["max_reach_m"] < 1.1
    assert json.loads((tmp_path / "ev" / "evaluation.json").read_text())["unreachable_targets"] == 2

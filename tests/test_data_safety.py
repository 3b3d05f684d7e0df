"""Data safety (issue 21; DESIGN.md, "Data safety"), by the issue's numbered findings:

1. ``--overwrite`` deletes only bha's own run folders, after the new run has finished;
2. ``nonstationary --from-log`` / ``--finish`` / ``--report-only`` follow the run-folder rule;
3. one writer per run folder (a lock); a resume refuses changed inputs; config.json records provenance;
4. every file is atomic: runs SIGKILLed at random points leave only files that parse;
5. SIGTERM stops a run like Ctrl-C: exit 143, one line, no process left, ``--resume`` gives the numbers;
6. hostile input (nesting, memory, headers, sizes, path lengths, FIFOs, huge counts and grids): one line;
7. sweep values pass the flags' checks before any run; ``bha sweep`` exits 1 when a run failed;
8. input that would pass, then fail or lie (huge or non-numeric coordinates, wrong learners, names);
9. Ray: an unreachable address is one line naming it; tasks declare their CPU and twins one thread
   (the runtime_env, the CPUs Ray assigns and the workers' errors in the report: tests/test_sweep_ray.py,
   which owns the local Ray runtime);
10. the one-shot commands (`bha evaluate --out`, `bha validate --out`, `bha render`) write run folders
    under the same rules: a folder of the user's is neither written into nor replaced, a finished one is
    replaced only with --overwrite, a busy one is refused naming the writer.

Tiny CC runs only; the table of every hostile case and its answer is docs/USAGE.md, "Hostile input".
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from bha.experiments.engine import run_folder as rf
from promises import assert_same_bits  # same machine, same bits (tests/promises.py)

_SCRIPT = Path(sys.executable).with_name("bha")
BHA = [str(_SCRIPT)] if _SCRIPT.is_file() else [sys.executable, "-m", "bha.experiments.cli"]
QUICK = ["babble", "--plant", "cc", "--quick", "--samples", "200", "--eval-every", "100", "--heldout", "5", "--workers", "1",
         "--no-feedback", "--json"]


def _bha(argv: list[str], cwd: Path | None = None, **kw) -> subprocess.CompletedProcess:
    return subprocess.run(BHA + argv, cwd=cwd, capture_output=True, text=True, timeout=300, **kw)


def _tree(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def _one_line_error(r: subprocess.CompletedProcess, *texts: str) -> None:
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert all(t in lines[0] for t in texts), lines[0]


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("run") / "babble"
    r = _bha([*QUICK, "--out", str(out)])
    assert r.returncode == 0, r.stderr
    return out


def test_overwrite_refuses_a_project_folder_and_touches_nothing(tmp_path):
    project = tmp_path / "project"
    (project / "notes").mkdir(parents=True)
    (project / "settings").mkdir()
    (project / "notes" / "thesis.txt").write_text("years of work")
    (project / "data.csv").write_text("1,2,3\n")
    (project / "settings" / "config.json").write_text('{"mine": true}')
    before = _tree(project)
    _one_line_error(_bha([*QUICK, "--out", str(project), "--overwrite"]), "--overwrite", "not a bha run folder")
    assert _tree(project) == before


def test_overwrite_refuses_a_bha_run_holding_a_file_bha_did_not_write(tmp_path, finished_run):
    run = tmp_path / "run"
    subprocess.run(["cp", "-r", str(finished_run), str(run)], check=True)
    (run / "my_notes.txt").write_text("keep me")
    before = _tree(run)
    _one_line_error(_bha([*QUICK, "--out", str(run), "--overwrite"]), "--overwrite", "my_notes.txt", "bha did not write")
    assert _tree(run) == before


def test_overwrite_never_deletes_the_current_folder_or_one_above_it(tmp_path, finished_run):
    run = tmp_path / "run"
    subprocess.run(["cp", "-r", str(finished_run), str(run)], check=True)
    before = _tree(run)
    _one_line_error(_bha([*QUICK, "--out", ".", "--overwrite"], cwd=run), "current folder")
    (run / "sub").mkdir()
    _one_line_error(_bha([*QUICK, "--out", "..", "--overwrite"], cwd=run / "sub"), "current folder or lies above it")
    (run / "sub").rmdir()
    assert _tree(run) == before


def test_overwrite_replaces_a_bha_run_only_after_the_new_one_finished(tmp_path, finished_run):
    run = tmp_path / "run"
    subprocess.run(["cp", "-r", str(finished_run), str(run)], check=True)
    old = json.loads((run / "results.json").read_text())
    r = _bha([*QUICK, "--seed", "3", "--out", str(run), "--overwrite"])
    assert r.returncode == 0, r.stderr
    new = json.loads((run / "results.json").read_text())
    assert new["trials"][0]["seed"] == 3 != old["trials"][0]["seed"]
    assert not list(tmp_path.glob(".run.bha-replaced-*"))  # the old folder is gone once the new run finished


def test_a_failed_replacement_puts_the_old_run_back(tmp_path, finished_run):
    run = tmp_path / "run"
    subprocess.run(["cp", "-r", str(finished_run), str(run)], check=True)
    before = _tree(run)
    with pytest.raises(RuntimeError, match="disk full"):
        with rf.replacing(run):
            (run / "results.json").write_text("half")  # the new run's first files, then a failure
            raise RuntimeError("disk full")
    assert {k: v for k, v in _tree(run).items() if k != rf.LOCK_NAME} == {k: v for k, v in before.items() if k != rf.LOCK_NAME}
    assert not list(tmp_path.glob(".run.bha-replaced-*"))


def test_config_json_is_the_marker_and_records_provenance_and_inputs(finished_run):
    import bha

    doc = json.loads((finished_run / "config.json").read_text())
    assert doc["format"] == rf.RUN_FORMAT and doc["kind"] == "babble"
    assert set(doc["versions"]) == {"bha", "mujoco", "numpy", "python"} and doc["versions"]["bha"] == bha.__version__
    assert "commit" in doc and (doc["commit"] is None or len(doc["commit"].removesuffix("-dirty")) == 40)
    assert set(doc["inputs"]) == {"targets", "ranges"}
    assert doc["inputs"]["targets"]["sha256"] == rf.sha256(doc["inputs"]["targets"]["path"])


def test_resume_refuses_a_changed_input_file(tmp_path):
    from bha import models

    targets = tmp_path / "targets.json"
    targets.write_bytes(models.path("targets.json").read_bytes())
    out = tmp_path / "run"
    assert _bha([*QUICK, "--targets", str(targets), "--out", str(out)]).returncode == 0
    doc = json.loads(targets.read_text())
    doc["note"] = "edited after the run started"
    targets.write_text(json.dumps(doc))
    _one_line_error(_bha([*QUICK, "--targets", str(targets), "--out", str(out), "--resume"]), "input targets", str(targets), "changed")


def test_a_second_run_into_a_busy_folder_exits_2_naming_the_holder(tmp_path):
    out = tmp_path / "run"
    first = subprocess.Popen(BHA + ["babble", "--plant", "cc", "--samples", "6000", "--eval-every", "1000", "--trials", "1", "--heldout", "5",
                                    "--workers", "1", "--no-feedback", "--json", "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while not (out / rf.LOCK_NAME).is_file() or not (out / rf.LOCK_NAME).read_text().strip():
            assert first.poll() is None and time.monotonic() < deadline, "the first run never took its lock"
            time.sleep(0.01)
        t0 = time.monotonic()
        with rf.run_lock(tmp_path / "other"):  # an unrelated folder is not affected
            pass
        with pytest.raises(ValueError, match=f"pid {first.pid}"):
            with rf.run_lock(out):
                pass
        assert time.monotonic() - t0 < 5
    finally:
        stdout, stderr = first.communicate(timeout=300)
    assert first.returncode == 0, stderr
    assert json.loads(stdout)["trials"][0]["samples"][-1] == 6000  # the first run's results are complete


def test_nonstationary_from_log_and_finish_do_not_replace_finished_results(tmp_path):
    out = tmp_path / "ns"
    r = _bha(["nonstationary", "fig10a", "--plant", "cc", "--quick", "--samples", "200", "--eval-every", "20", "--workers", "1", "--json",
              "--out", str(out)])
    assert r.returncode == 0, r.stderr
    log = tmp_path / "log.txt"
    log.write_text("")
    before = _tree(out)
    _one_line_error(_bha(["nonstationary", "fig10a", "--plant", "cc", "--out", str(out), "--from-log", str(log)]), "--from-log", "already holds finished results")
    _one_line_error(_bha(["nonstationary", "fig10a", "--plant", "cc", "--out", str(out), "--finish"]), "--finish", "already holds finished results")
    assert _tree(out) == before
    stranger = tmp_path / "stranger"
    (stranger / "cc").mkdir(parents=True)
    _one_line_error(_bha(["nonstationary", "fig10a", "--out", str(stranger), "--report-only"]), "--report-only", "not the folder of a bha nonstationary run")


# ---- 4. atomic everything ---------------------------------------------------------------------------------
PNG_MAGIC, PNG_END = b"\x89PNG\r\n\x1a\n", b"IEND\xaeB`\x82"


def _check_files(folder: Path) -> list[str]:
    """Every file under ``folder`` parses as what its name says (the temporaries of writes in flight
    excepted, which only a SIGKILL leaves and the next run removes); returns the names checked."""
    seen = []
    for p in sorted(folder.rglob("*")):
        if not p.is_file():
            continue
        name, data = p.name, p.read_bytes()
        if name == rf.LOCK_NAME or rf._TEMPORARY.match(name):
            continue
        if name.endswith(".json"):
            json.loads(data)
        elif name.endswith(".npz"):
            with np.load(p, allow_pickle=False) as z:
                for k in z.files:
                    z[k]
        elif name.endswith(".png"):
            assert data.startswith(PNG_MAGIC) and data.endswith(PNG_END), f"{p}: not a complete PNG ({len(data)} bytes)"
        elif name.endswith(".mp4"):
            assert data[4:8] == b"ftyp", f"{p}: not an mp4"
        elif name.endswith((".md", ".txt", ".csv")):
            data.decode("utf-8")
        elif name.endswith(".html"):  # the run's report page: complete, from its doctype to its end tag
            text = data.decode("utf-8")
            assert text.startswith("<!DOCTYPE html>") and text.endswith("</html>\n"), f"{p}: not a complete HTML page"
        else:
            raise AssertionError(f"{p}: a file bha does not write")
        seen.append(str(p.relative_to(folder)))
    return seen


def _session(sid: int) -> list[int]:
    """Live processes of session ``sid`` (all descendants of a process started with start_new_session)."""
    pids = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                fields = (d / "stat").read_text().rsplit(")", 1)[1].split()
            except (OSError, IndexError):
                continue
            if fields[0] != "Z" and int(fields[3]) == sid:
                pids.append(int(d.name))
    return pids


def _until_gone(sid: int, seconds: float = 10.0) -> list[int]:
    deadline = time.monotonic() + seconds
    while (left := _session(sid)) and time.monotonic() < deadline:
        time.sleep(0.05)
    return left


def _numbers(folder: Path) -> dict:
    """results.json without what legitimately differs between runs (wall times, file paths)."""
    doc = json.loads((folder / "results.json").read_text())
    for t in doc["trials"]:
        t.pop("wall_s"), t.pop("learner")
    return doc


KILLED = ["babble", "--plant", "cc", "--samples", "2000", "--eval-every", "500", "--trials", "2", "--workers", "2", "--heldout", "5",
          "--json"]


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory) -> dict:
    out = tmp_path_factory.mktemp("ref") / "run"
    t0 = time.monotonic()
    r = _bha([*KILLED, "--out", str(out)])
    assert r.returncode == 0, r.stderr
    return {"numbers": _numbers(out), "seconds": time.monotonic() - t0, "files": _check_files(out)}


def _default_sigint() -> None:
    # A shell without job control starts background commands with SIGINT ignored, and a child inherits
    # that (Python then never raises KeyboardInterrupt): a terminal's bha has the default, so give it that.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _start(argv: list[str]) -> subprocess.Popen:
    return subprocess.Popen(BHA + argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True,
                            preexec_fn=_default_sigint)


def test_runs_killed_at_random_points_leave_only_files_that_parse(tmp_path, uninterrupted):
    """SIGKILL of the parent alone (its workers die with it) at seeded random times over the whole run,
    each run resumed until it finishes; every file present after every kill parses, and each finished run
    has the uninterrupted numbers and no temporary left."""
    rng = np.random.default_rng(21)
    kills, finished, out = 0, 0, tmp_path / "run0"
    for attempt in range(12):
        resume = ["--resume"] if (out / "config.json").is_file() else []
        proc = _start([*KILLED, "--out", str(out), *resume])
        try:
            proc.wait(timeout=float(rng.uniform(0.3, 1.1 * uninterrupted["seconds"])))
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
            kills += 1
        assert _until_gone(proc.pid) == [], "a worker outlived the killed parent"
        _check_files(out)
        if proc.returncode == 0:
            assert_same_bits(_numbers(out), uninterrupted["numbers"])
            assert sorted(_check_files(out)) == sorted(uninterrupted["files"])  # and no temporary left
            finished += 1
            if kills >= 3:
                break
            out = tmp_path / f"run{attempt + 1}"
    if not finished:  # every start repeats the reach survey (~8 s of a ~10 s run, not checkpointed), so the
        # seeded kills can all land before the next checkpoint on a slower machine: the last resume runs to its end
        r = _bha([*KILLED, "--out", str(out), "--resume"])
        assert r.returncode == 0, r.stderr
        assert_same_bits(_numbers(out), uninterrupted["numbers"])
        assert sorted(_check_files(out)) == sorted(uninterrupted["files"])
        finished += 1
    assert kills >= 3 and finished >= 1, (kills, finished)


def test_a_nonstationary_run_killed_at_random_points_leaves_only_files_that_parse(tmp_path):
    argv = ["nonstationary", "fig10a", "--plant", "cc", "--samples", "600", "--eval-every", "100", "--trials", "2", "--workers", "2",
            "--json"]
    t0 = time.monotonic()
    assert _bha([*argv, "--out", str(tmp_path / "whole")]).returncode == 0
    seconds = time.monotonic() - t0
    whole = _check_files(tmp_path / "whole")
    assert {"config.json", "report.md", "cc/curves.npz", "cc/fig10a.png", "cc/trials/trial_1.json"} <= set(whole)
    rng = np.random.default_rng(2121)
    kills = 0
    for k in range(3):
        out = tmp_path / f"ns{k}"
        proc = _start([*argv, "--out", str(out)])
        try:
            proc.wait(timeout=float(rng.uniform(0.3, 1.1 * seconds)))
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
            kills += 1
        assert _until_gone(proc.pid) == [], "a worker outlived the killed parent"
        assert set(_check_files(out)) <= set(whole) | {rf.LOCK_NAME}
    assert kills >= 2


def test_a_plot_that_fails_leaves_the_old_file_and_no_temporary(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from bha.experiments.engine.results import savefig_atomic

    path = tmp_path / "curves.png"
    fig, ax = plt.subplots()
    ax.plot([0, 1], [1, 0])
    savefig_atomic(fig, path, dpi=50)
    old = path.read_bytes()
    assert old.startswith(PNG_MAGIC) and old.endswith(PNG_END)

    def interrupted(*args, **kwargs):  # noqa: ANN002, ANN003
        raise KeyboardInterrupt  # Ctrl-C while the image is rendered

    fig.savefig = interrupted
    with pytest.raises(KeyboardInterrupt):
        savefig_atomic(fig, path, dpi=50)
    plt.close(fig)
    assert path.read_bytes() == old and [p.name for p in tmp_path.iterdir()] == ["curves.png"]


def test_a_killed_runs_temporaries_are_removed_by_the_next_run(tmp_path, finished_run):
    run = tmp_path / "run"
    subprocess.run(["cp", "-r", str(finished_run), str(run)], check=True)
    (run / ".results.json.ab12cd_z.tmp").write_text('{"half')  # what a SIGKILL between write and rename leaves
    (run / ".curves.tmp.png").write_bytes(b"")
    with rf.run_lock(run):
        pass
    assert not (run / ".results.json.ab12cd_z.tmp").exists() and not (run / ".curves.tmp.png").exists()


# ---- 5. signals ----------------------------------------------------------------------------------------
def _start_until_checkpoint(argv: list[str], out: Path) -> subprocess.Popen:
    """A run started in its own session, once it has written a trial checkpoint (its workers are busy)."""
    proc = _start(argv)
    deadline = time.monotonic() + 60
    while not list(out.glob("**/trial_*_checkpoint.json")):
        assert proc.poll() is None and time.monotonic() < deadline, "no checkpoint appeared"
        time.sleep(0.02)
    return proc


def test_sigterm_stops_babble_and_its_workers_and_resume_gives_the_uninterrupted_numbers(tmp_path, uninterrupted):
    out = tmp_path / "run"
    proc = _start_until_checkpoint([*KILLED, "--out", str(out)], out)
    assert len(_session(proc.pid)) >= 3  # the parent and its two workers
    proc.send_signal(signal.SIGTERM)
    err = proc.communicate(timeout=30)[1]
    assert proc.returncode == 143 and err.strip().splitlines() == ["bha babble: terminated"], err
    assert _until_gone(proc.pid, 10.0) == [], "a process of the run is left 10 s after SIGTERM"
    assert not (out / "results.json").exists()
    _check_files(out)
    r = _bha([*KILLED, "--out", str(out), "--resume"])
    assert r.returncode == 0, r.stderr
    assert_same_bits(_numbers(out), uninterrupted["numbers"])


@pytest.mark.parametrize("argv, how", [
    (["sweep", "babbling.sigma=0.0025,0.005", "--seeds", "2", "--samples", "20000", "--eval-every", "1000", "--workers", "2", "--json"],
     "SIGTERM"),
    ([a for a in KILLED if a != "--json"] + ["--samples", "20000"], "Ctrl-C"),  # progress lines: tqdm's locks in the workers
], ids=["sweep-SIGTERM", "babble-Ctrl-C"])
def test_sigterm_and_ctrl_c_stop_every_worker_with_one_line(tmp_path, argv, how):
    out = tmp_path / "run"
    proc = _start_until_checkpoint([*argv, "--out", str(out)], out)
    if how == "SIGTERM":
        proc.send_signal(signal.SIGTERM)
    else:
        os.killpg(proc.pid, signal.SIGINT)  # what a terminal sends on Ctrl-C: every process of the group
    err = proc.communicate(timeout=30)[1]
    code, word = (143, "terminated") if how == "SIGTERM" else (130, "interrupted")
    assert proc.returncode == code and err.strip().splitlines() == [f"bha {argv[0]}: {word}"], err
    assert _until_gone(proc.pid, 10.0) == []
    _check_files(out)


def test_a_worker_pool_left_by_an_exception_is_terminated_not_awaited():
    from bha.experiments.engine.parallel import worker_pool

    t0 = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        with worker_pool(2) as pool:
            futures = [pool.submit(time.sleep, 60) for _ in range(2)]
            procs = list(pool._processes.values())
            raise KeyboardInterrupt
    assert time.monotonic() - t0 < 15 and not any(p.is_alive() for p in procs)
    deadline = time.monotonic() + 10  # each cancelled, or failed once the pool sees its worker gone: none left waiting
    while not all(f.cancelled() or f.done() for f in futures) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert all(f.cancelled() or f.done() for f in futures)


# ---- 6.-8. hostile input: one line naming the culprit, exit 2, before any work -----------------------------
@pytest.fixture(scope="module")
def hostile(tmp_path_factory, finished_run) -> dict[str, Path]:
    from bha import models
    from bha.learning.llm import LocalLinearMap

    d = tmp_path_factory.mktemp("hostile")
    f = {k: d / v for k, v in (("deep", "deep.json"), ("lie", "lie.npy"), ("huge_npy", "huge.npy"), ("huge_json", "huge.json"),
                              ("t1e308", "t1e308.json"), ("tbool", "tbool.json"), ("tstr", "tstr.json"), ("tfar", "tfar.json"),
                              ("dims", "dims.npz"), ("w1e300", "w1e300.npz"), ("learner", "learner.npz"), ("deep_run", "deep_run"),
                              ("fifo_run", "fifo_run"))}
    f["deep"].write_text("[" * 100_000 + "]" * 100_000)
    with open(f["lie"], "wb") as fh:  # a header claiming 10^12 rows, 48 bytes of data
        np.lib.format.write_array_header_1_0(fh, {"descr": "<f8", "fortran_order": False, "shape": (10**12, 3)})
        fh.write(bytes(48))
    for key in ("huge_npy", "huge_json"):  # 2 GiB, sparse: no disk used
        with open(f[key], "wb") as fh:
            fh.truncate(2 << 30)
    doc = json.loads(models.path("targets.json").read_text())
    for key, inside in (("t1e308", [1e308, 0.0, 0.5]), ("tbool", [True, 0.0, 0.5]), ("tstr", ["0.1", 0.0, 0.5])):
        f[key].write_text(json.dumps({**doc, "inside": [inside, *doc["inside"][1:]]}))
    f["tfar"].write_text(json.dumps({**doc, "outside": [[0.0, 0.0, 1.5], *doc["outside"][1:]]}))
    import io
    import zipfile

    f["lie_npz"], f["pickled_npz"] = d / "lie.npz", d / "pickled.npz"
    with zipfile.ZipFile(f["lie_npz"], "w") as zf:  # a member whose header claims 10^12 rows
        member = io.BytesIO()
        np.lib.format.write_array_header_1_0(member, {"descr": "<f8", "fortran_order": False, "shape": (10**12, 3)})
        zf.writestr("prototypes.npy", member.getvalue() + bytes(48))
    np.savez(f["pickled_npz"], format=np.array("bha-llm-v1"), prototypes=np.array([{"a": 1}], dtype=object))  # a pickle inside
    f["far_grid"] = d / "far_grid.json"
    f["far_grid"].write_text(json.dumps({"radii": [1.0, 1.05, 1.1], "polar": [0.1, 0.2, 0.3, 0.4]}))
    grid = {"grid_radii": np.array([0.3, 0.4, 0.5]), "grid_polar": np.array([0.1, 0.2, 0.3, 0.4])}
    LocalLinearMap(np.zeros(5), np.full(9, 0.225)).save(f["dims"], **grid)  # consistent, but psi has 3 components
    LocalLinearMap(np.array([0.5, 1.0, 1.0]), np.full(9, 0.225)).save(f["learner"], **grid)
    arrays = dict(np.load(f["learner"], allow_pickle=False))
    np.savez(f["w1e300"], **{**arrays, "weights": arrays["weights"] + 1e300})
    for key in ("deep_run", "fifo_run"):
        subprocess.run(["cp", "-r", str(finished_run), str(f[key])], check=True)
    (f["deep_run"] / "config.json").write_text("[" * 100_000 + "]" * 100_000)
    # a resumable trial whose checkpoint names a FIFO as its arrays
    stem = "trial_0_seed0"
    (f["fifo_run"] / f"{stem}_result.json").unlink()
    (f["fifo_run"] / f"{stem}_checkpoint.json").write_text(json.dumps({"format": "bha-checkpoint-v1", "t": 100, "npz": f"{stem}_ckpt_t000000100.npz",
                                                                      "state": {}}))
    os.mkfifo(f["fifo_run"] / f"{stem}_ckpt_t000000100.npz")
    return f


def _hostile_cases(f: dict[str, Path], out: Path) -> list[tuple[list[str], list[str], float]]:
    """(argv, texts the one line must hold, seconds it may take)."""
    L, o = str(f["learner"]), str(out)
    long_part, long_path = "x" * 256, "/".join(["d" * 200] * 21)
    many = lambda lo: ",".join(f"{lo + 1e-6 * i:.6f}" for i in range(1000))  # noqa: E731
    fields = ["delta_psi=0.01", "delta_q=0.002", "p_home=0.1", "sigma=0.0025", "sigma_b=0.005", "sigma_delta_ratio=0.1",
              "sigma_delta_b_ratio=0.1", "radius=0.1", "rate=0.05", "rate_floor=0", "rls_forgetting=0.97", "rls_prior=1"]
    return [
        # 6. tracebacks and hangs
        (["babble", "--quick", "--targets", str(f["deep"]), "--out", o], ["--targets", str(f["deep"]), "nested too deeply"], 10),
        (["babble", "--quick", "--grid", str(f["deep"]), "--out", o], ["--grid", str(f["deep"]), "nested too deeply"], 10),
        (["babble", "--quick", "--resume", "--out", str(f["deep_run"])], [str(f["deep_run"] / "config.json"), "nested too deeply"], 10),
        (["evaluate", L, "--targets", str(f["lie"])], ["--targets", str(f["lie"]), "claims shape (1000000000000, 3)"], 10),
        (["babble", "--quick", "--out", long_path], ["--out", "more than the 4096 a path may have"], 10),
        (["babble", "--quick", "--out", f"{o}/{long_part}"], ["--out", "more than the 255 a file name may have"], 10),
        (["babble", "--quick", "--targets", str(f["huge_json"]), "--out", o], ["--targets", str(f["huge_json"]), "(1 GiB)"], 10),
        (["evaluate", L, "--targets", str(f["huge_npy"])], ["--targets", str(f["huge_npy"]), "(1 GiB)"], 10),
        (["babble", "--samples", "100000000000000000000000", "--out", o], ["--samples: need an integer in 1..10^9"], 10),
        (["sweep", "trial.samples=100000000000000000000000", "--out", o], ["trial.samples=", "need an integer in 1..10^9"], 10),
        (["sweep", f"babbling.sigma={many(0.001)}", f"babbling.radius={many(0.05)}", "--out", o], ["1000000 settings", "10000"], 10),
        (["sweep", "babbling.sigma=0.0025", "--seeds", "100001", "--out", o], ["--seeds: need an integer in 1..10^5"], 10),
        (["babble", "--samples", "1000000000", "--eval-every", "1", "--out", o], ["--eval-every: 1 gives more than 100000 evaluations"], 10),
        ([*QUICK, "--resume", "--out", str(f["fifo_run"])], ["ckpt_t000000100.npz is not a regular file"], 10),  # refused before the reach survey
        # 7. sweep values pass the flags' checks, before any run
        (["sweep", "trial.samples=0", "--out", o], ["trial.samples=0: samples: need an integer in 1..10^9"], 10),
        (["sweep", "trial.record_every=-5", "--out", o], ["trial.record_every=-5: record_every: need an integer in 0..10^9"], 10),
        (["sweep", "trial.settle_s=-1", "--out", o], ["trial.settle_s=-1.0: settle_s: need a finite number in [0, 3600] s"], 10),
        (["sweep", "babbling.radius=1e-300", "--out", o], ["babbling.radius=1e-300: radius: need d >= 1e-06"], 10),
        (["sweep", "babbling.rate=1e30", "--out", o], ["babbling.rate=1e+30: rate: need a value <= 1"], 10),
        (["sweep", "trial.sample_rate_hz=1e9", "--out", o], ["trial.sample_rate_hz=1000000000.0", "[0.001, 1000] Hz"], 10),
        (["sweep", "feedback.feedback_s=1e9", "trial.feedback=true", "--out", o], ["feedback.feedback_s=1000000000.0", "<= 3600 s"], 10),
        # 8. input that passes the checks, then fails or lies
        (["babble", "--quick", "--targets", str(f["t1e308"]), "--out", o], ["--targets", str(f["t1e308"]), "'inside' row 0 is too far"], 10),
        (["nonstationary", "fig10a", "--quick", "--plant", "cc", "--targets", str(f["t1e308"]), "--out", o], [str(f["t1e308"])], 10),
        (["babble", "--quick", "--targets", str(f["tbool"]), "--out", o], [str(f["tbool"]), "row 0 holds True, not a number"], 10),
        (["babble", "--quick", "--targets", str(f["tstr"]), "--out", o], [str(f["tstr"]), "row 0 holds '0.1', not a number"], 10),
        (["babble", "--quick", "--targets", str(f["tfar"]), "--out", o], [str(f["tfar"]), "'outside' row 0", "beyond the trunk's greatest reach"], 10),
        (["babble", "--quick", "--grid", str(f["far_grid"]), "--out", o], ["--grid", str(f["far_grid"]), "outer radius 1.1 m lies beyond"], 10),
        (["evaluate", str(f["lie_npz"])], ["LEARNER: not a learner file", "prototypes.npy: its header claims shape (1000000000000, 3)"], 10),
        (["evaluate", str(f["pickled_npz"])], ["LEARNER: not a learner file", "holds Python objects (a pickle), which bha never loads"], 10),
        (["evaluate", str(f["dims"])], ["LEARNER: not a learner of the BHA", str(f["dims"]), "maps 5 inputs to 9 outputs"], 10),
        (["evaluate", str(f["w1e300"])], ["LEARNER: not a learner file", str(f["w1e300"]), "magnitude 1e+300"], 10),
        (["render", "grid", "--learner", str(f["dims"]), "--out", o], ["--learner: not a learner of the BHA", str(f["dims"])], 10),
        (["reproduce", "sec4", "--quick", "--run-id", "a\nb", "--out", o], ["--run-id: need a plain folder name", r"'a\nb'"], 10),
        (["reproduce", "sec4", "--quick", "--run-id", "a\x1b[31mb", "--out", o], ["--run-id: need a plain folder name", r"'a\x1b[31mb'"], 10),
        (["reproduce", "sec4", "--quick", "--run-id", long_part, "--out", o], ["--run-id: need a plain folder name"], 10),
        (["babble", "--quick", "--out", f"{o}/a\nb"], ["--out", r"holds the control character '\n'"], 10),
        (["sweep", *(f"babbling.{x}" for x in fields), "--out", o], ["the folder of this setting cannot be written", "more than the 255"], 10),
    ]


def test_hostile_input_is_one_line_naming_the_culprit_exit_2_and_writes_nothing(hostile, tmp_path):
    out = tmp_path / "out"
    cases = _hostile_cases(hostile, out)
    before = _tree(hostile["fifo_run"])

    def timed(case):  # noqa: ANN001, ANN202
        t0 = time.monotonic()
        return _bha(case[0], cwd=tmp_path), time.monotonic() - t0

    with ThreadPoolExecutor(max_workers=4) as pool:
        results = list(pool.map(timed, cases))
    bad = []
    for (argv, texts, seconds), (r, took) in zip(cases, results):
        lines = r.stderr.strip().splitlines()
        if not (r.returncode == 2 and len(lines) == 1 and all(t in lines[0] for t in texts) and "Traceback" not in r.stderr
                and took < seconds):
            bad.append(f"bha {' '.join(a[:60] for a in argv)[:300]}\n  rc={r.returncode} in {took:.1f} s, stderr={r.stderr[-400:]!r}\n  wanted {texts}")
    assert not bad, f"{len(bad)} of {len(cases)} hostile cases misbehaved:\n" + "\n".join(bad)
    assert not out.exists() and not (tmp_path / "results").exists()  # nothing written (nor a half-made folder)
    assert {k: v for k, v in _tree(hostile["fifo_run"]).items() if k != rf.LOCK_NAME} == {k: v for k, v in before.items() if k != rf.LOCK_NAME}


def test_any_exception_while_reading_input_is_one_line_exit_2(monkeypatch, capsys, hostile, tmp_path):
    """MemoryError, OSError and RecursionError met while reading input (here provoked in-process: a file
    larger than memory, an unreadable disk, the packaged ranges nested too deeply) name the file."""
    from bha.experiments.cli import main

    L = str(hostile["learner"])
    real_loads = json.loads

    def no_memory(text, *a, **kw):  # noqa: ANN001, ANN002, ANN003
        if len(text) > 100_000:  # the targets file, not the small configuration files
            raise MemoryError
        return real_loads(text, *a, **kw)

    monkeypatch.setattr(json, "loads", no_memory)
    big = tmp_path / "big.json"
    big.write_text(json.dumps({"format": "bha-targets-v1", "pad": "x" * 200_000}))
    assert main(["babble", "--quick", "--targets", str(big), "--out", str(tmp_path / "a")]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.startswith("bha babble: error: --targets:") and str(big) in line and "not enough memory" in line
    monkeypatch.setattr(json, "loads", real_loads)

    import bha.twin.ranges as ranges

    monkeypatch.setattr(ranges, "ranges_path", lambda: hostile["deep"])
    assert main(["evaluate", L]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.startswith("bha evaluate: error: ") and str(hostile["deep"]) in line, line
    monkeypatch.undo()

    import bha.experiments.cli.evaluate as evaluate

    def disk_error(args):  # noqa: ANN001
        raise OSError(5, "Input/output error", L)

    monkeypatch.setattr(evaluate, "check", disk_error)
    assert main(["evaluate", L]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line == f"bha evaluate: error: [Errno 5] Input/output error: '{L}'", line


def test_a_failure_while_working_is_one_line_exit_1(monkeypatch, capsys, tmp_path):
    import bha.experiments.babble as babble
    from bha.experiments.cli import main

    def fails(*args, **kwargs):  # noqa: ANN002, ANN003
        raise MemoryError("the trial needed more memory")

    monkeypatch.setattr(babble, "_run_trials", fails)
    assert main([*QUICK, "--out", str(tmp_path / "run")]) == 1
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.startswith("bha babble: failed: MemoryError: the trial needed more memory") and "--debug" in line


def test_bha_sweep_exits_1_when_a_run_failed_and_reports_the_workers_traceback(monkeypatch, capsys, tmp_path):
    import bha.experiments.sweep_runs as sweep_runs
    from bha.experiments.cli import main

    real = sweep_runs.run_one

    def fail_seed_1(run, *args):  # noqa: ANN001, ANN002
        if run.seed == 1:
            raise RuntimeError("the plant broke\nin two lines")
        return real(run, *args)

    monkeypatch.setattr(sweep_runs, "run_one", fail_seed_1)
    out = tmp_path / "sweep"
    code = main(["sweep", "babbling.sigma=0.0025", "--seeds", "2", "--samples", "200", "--workers", "1", "--json", "--out", str(out)])
    cap = capsys.readouterr()
    assert code == 1
    runs = json.loads(cap.out)["runs"]
    assert runs[0]["final_mean_m"] > 0 and runs[1]["error"] == "RuntimeError: the plant broke in two lines"
    (line,) = cap.err.strip().splitlines()
    assert line.startswith("bha sweep: failed: 1 of 2 runs failed after a retry, e.g. RuntimeError: the plant broke") and str(out) in line
    row = json.loads((out / "results.json").read_text())["runs"][1]
    assert "in fail_seed_1" in row["traceback"] and "RuntimeError: the plant broke" in row["traceback"]
    assert "in fail_seed_1" in (out / "report.md").read_text()


# ---- 9. Ray ----------------------------------------------------------------------------------------------
def test_an_unreachable_ray_address_is_one_line_naming_it_within_60_s(tmp_path):
    pytest.importorskip("ray", reason="the [ray] extra is not installed")
    out = tmp_path / "sweep"
    env = {**os.environ, "RAY_ADDRESS": "127.0.0.1:1"}
    t0 = time.monotonic()
    r = _bha(["sweep", "babbling.sigma=0.0025", "--samples", "200", "--backend", "ray", "--out", str(out)], env=env)
    assert time.monotonic() - t0 < 60
    _one_line_error(r, "RAY_ADDRESS: 127.0.0.1:1", "no Ray cluster answers there")
    assert not out.exists()  # nothing written: a retry needs no --resume or --overwrite
    r = _bha(["sweep", "babbling.sigma=0.0025", "--samples", "200", "--backend", "ray", "--address", "127.0.0.1:1", "--out", str(out)])
    _one_line_error(r, "--address: 127.0.0.1:1", "no Ray cluster answers there")


def test_pooled_sweep_tasks_declare_one_cpu_and_twins_evaluate_on_one_thread(monkeypatch, tmp_path):
    import bha.experiments.engine.backends as backends
    from bha.experiments.babble import TrialConfig, plant_factory_for
    from bha.experiments.sweep_runs import execute, make_runs
    from bha.learning.targets import load_targets

    seen = []

    def capture(fn, tasks, **kwargs):  # noqa: ANN001, ANN003
        seen.append((kwargs["backend"], [t[-1] for t in tasks]))
        return (o for o in ())

    monkeypatch.setattr(backends, "stream", capture)
    runs = make_runs(TrialConfig(plant="twin", samples=10, eval_every=10, feedback=False, heldout=0), [()], [0, 1])
    grid = load_targets().grid
    execute(runs, grid, backend="ray")
    execute(runs, grid, backend="processes", workers=2)
    execute(runs, grid, backend="processes", workers=1)
    assert seen == [("ray", [1, 1]), ("processes", [1, 1]), ("processes", [None, None])]
    assert backends.TASK_CPUS == 1  # what the Ray tasks declare (ray.remote(num_cpus=TASK_CPUS), tests/test_sweep_ray.py)
    assert plant_factory_for(runs[0].trial, threads=1)(0).threads == 1


def test_a_second_bha_run_into_a_busy_folder_exits_2_within_5_s_naming_the_first(tmp_path):
    """The same through the command line, whatever the second run's options; the first run's results are complete."""
    out = tmp_path / "run"
    argv = ["babble", "--plant", "cc", "--samples", "12000", "--eval-every", "2000", "--trials", "1", "--heldout", "5", "--workers", "1",
            "--no-feedback", "--json"]
    first = subprocess.Popen(BHA + argv + ["--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while not (out / "config.json").is_file() or not (out / rf.LOCK_NAME).read_text().strip():
            assert first.poll() is None and time.monotonic() < deadline, "the first run never took its lock"
            time.sleep(0.01)
        for extra in ([], ["--resume"], ["--overwrite"]):
            t0 = time.monotonic()
            r = _bha([*argv, "--out", str(out), *extra])
            assert time.monotonic() - t0 < 5
            _one_line_error(r, "--out", "is being written by another bha run", f"pid {first.pid}")
    finally:
        stdout, stderr = first.communicate(timeout=300)
    assert first.returncode == 0, stderr
    assert json.loads(stdout)["trials"][0]["samples"][-1] == 12000
    assert json.loads((out / "results.json").read_text())["trials"][0]["samples"][-1] == 12000


# ---- 10. the one-shot commands' run folders -----------------------------------------------------------
def _env_without_gl() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}  # render picks its backend


def _one_shot(kind: str) -> list[str]:
    from bha import models

    return {"evaluate": ["evaluate", str(models.path("baseline_cc.npz")), "--plant", "cc", "--json"],
            "validate": ["validate", "fig3", "--plant", "cc", "--quick", "--json"],
            "render": ["render", "posture", "--quick", "--json"]}[kind]


@pytest.mark.parametrize("kind", ["evaluate", "validate", "render"])
def test_a_one_shot_command_neither_writes_into_nor_replaces_a_folder_of_the_users(tmp_path, kind):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.txt").write_text("years of work")
    (mine / "fig3_cc.png").write_bytes(b"my own figure")  # a name bha writes: still not bha's
    (mine / "config.json").write_text('{"mine": true}')
    before = _tree(mine)
    _one_line_error(_bha([*_one_shot(kind), "--out", str(mine)], env=_env_without_gl()), "--out", "already holds files", "--overwrite")
    _one_line_error(_bha([*_one_shot(kind), "--out", str(mine), "--overwrite"], env=_env_without_gl()), "--overwrite", "not a bha run folder")
    assert _tree(mine) == before


@pytest.mark.parametrize("kind", ["evaluate", "validate", "render"])
def test_a_one_shot_commands_folder_is_bhas_replaced_only_with_overwrite_and_never_with_a_users_file(tmp_path, kind):
    out = tmp_path / "out"
    r = _bha([*_one_shot(kind), "--out", str(out)], env=_env_without_gl())
    assert r.returncode == 0, r.stderr
    assert rf.read_marker(out)["kind"] == kind and (out / "report.html").is_file() and not rf.foreign_files(out)
    assert not [p for p in out.rglob("*") if p.name.endswith(".tmp")]  # every file atomic, no temporary left
    first = _tree(out)
    _one_line_error(_bha([*_one_shot(kind), "--out", str(out)], env=_env_without_gl()), "--out", "already holds files")
    assert _tree(out) == first
    with rf.run_lock(out):  # a call writing there now
        _one_line_error(_bha([*_one_shot(kind), "--out", str(out), "--overwrite"], env=_env_without_gl()), "--out",
                        "is being written by another bha run", f"pid {os.getpid()}")
    r = _bha([*_one_shot(kind), "--out", str(out), "--overwrite"], env=_env_without_gl())
    assert r.returncode == 0, r.stderr
    assert not list(tmp_path.glob(".out.bha-replaced-*")) and (out / "report.html").is_file()
    (out / "notes.txt").write_text("keep me")
    before = _tree(out)
    _one_line_error(_bha([*_one_shot(kind), "--out", str(out), "--overwrite"], env=_env_without_gl()), "--overwrite", "notes.txt",
                    "bha did not write")
    assert _tree(out) == before


@pytest.mark.parametrize("kind", ["evaluate", "validate"])
def test_overwrite_without_out_is_one_line(tmp_path, kind):
    _one_line_error(_bha([*_one_shot(kind), "--overwrite"], cwd=tmp_path), "--overwrite: only with --out")
    assert list(tmp_path.iterdir()) == []

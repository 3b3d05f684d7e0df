"""Run folders: what bha owns, and how it writes, locks, resumes and replaces them.

- **Ownership.** A run folder is bha's when its top-level ``config.json`` carries :data:`RUN_FORMAT`.
  :func:`run_config` writes that marker with the run's provenance (package, MuJoCo, numpy and Python
  versions, the git commit of the code when it runs from a checkout) and the SHA-256 of every input file
  it read. Only such a folder may be replaced, and only when every file in it has a name bha writes
  (:func:`foreign_files`); never the current folder or one above it, the home folder or a filesystem
  root.
- **One writer.** :func:`run_lock` holds an exclusive ``flock`` on ``.bha.lock`` in the folder for the
  whole run (its worker processes write under the parent's lock). A second run into the folder is
  refused, naming the holder's pid.
- **Resume by content.** :func:`check_resume` refuses a resume whose configuration or input files
  differ from the recorded ones, naming the first that changed.
- **Replace, then delete.** :func:`replacing` (``--overwrite``) moves the old folder aside, lets the new
  run write, and deletes the old one only once the new run has finished; a failed run is removed and
  the old folder put back.
"""

from __future__ import annotations

import contextlib
import fcntl
import fnmatch
import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any, Iterator

RUN_FORMAT = "bha-run-v1"
PROVENANCE_KEYS = ("format", "kind", "versions", "commit", "inputs")  # the marker's keys beside the config's own
LOCK_NAME = ".bha.lock"
# The names bha writes into a run folder (its own outputs, checkpoints, atomic-write temporaries, lock)
OUTPUT_PATTERNS = (
    "config.json", "grid.json", "results.json", "metrics.json", "sweep.json", "evaluation.json", "table1_drift.json",
    "trial_*.json", "run_seed*.json", "*_checkpoint.json", "*_cc.json", "*_twin.json",
    "results.csv", "table.txt", "table.md", "report.md", "report.html", "*.png", "*.mp4", "*.npz", ".*.tmp", LOCK_NAME,
)


# ---- provenance --------------------------------------------------------------------------------------
def _commit() -> str | None:
    """The git commit of the code that runs (``-dirty`` with uncommitted changes), or None outside a checkout."""
    import bha

    src = Path(bha.__file__).resolve().parent
    try:
        head = subprocess.run(["git", "-C", str(src), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10)
        if head.returncode != 0:
            return None
        dirty = subprocess.run(["git", "-C", str(src), "status", "--porcelain", "--untracked-files=no"], capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return head.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")


def provenance() -> dict[str, Any]:
    """``versions`` {bha, mujoco, numpy, python} and ``commit`` (None outside a git checkout)."""
    import numpy

    import bha

    try:
        import mujoco

        mj = mujoco.__version__
    except ImportError:  # the learner side alone (a CC run) needs no MuJoCo
        mj = None
    return {"versions": {"bha": bha.__version__, "mujoco": mj, "numpy": numpy.__version__, "python": sys.version.split()[0]},
            "commit": _commit()}


def sha256(path: str | Path) -> str:
    """The SHA-256 of an input file (regular, never blocking: bha.io.open_input)."""
    from bha.io import open_input

    h = hashlib.sha256()
    with open_input(path) as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def input_record(inputs: dict[str, str | Path | None]) -> dict[str, dict[str, str]]:
    """{name: {path, sha256}} of the input files a run reads (None entries are left out)."""
    return {name: {"path": str(p), "sha256": sha256(p)} for name, p in inputs.items() if p is not None}


def run_config(config: dict[str, Any], kind: str, inputs: dict[str, str | Path | None] | None = None) -> dict[str, Any]:
    """config.json of a run: ``config`` (plain JSON) with the ownership marker, provenance and input hashes."""
    clash = set(config) & set(PROVENANCE_KEYS)
    if clash:
        raise ValueError(f"config: the keys {sorted(clash)} are reserved for the run's marker")
    return {**config, "format": RUN_FORMAT, "kind": kind, **provenance(), "inputs": input_record(inputs or {})}


def config_part(doc: Any) -> Any:
    """A config.json without its marker and provenance: what a resume must match."""
    return {k: v for k, v in doc.items() if k not in PROVENANCE_KEYS} if isinstance(doc, dict) else doc


def write_run_config(folder: str | Path, config: dict[str, Any], kind: str, inputs: dict[str, str | Path | None] | None = None) -> Path:
    from bha.io import atomic_write_json

    return atomic_write_json(Path(folder) / "config.json", run_config(config, kind, inputs))


# ---- ownership ---------------------------------------------------------------------------------------
def read_marker(folder: str | Path) -> dict[str, Any] | None:
    """The top-level config.json of ``folder`` when it carries bha's marker, else None."""
    path = Path(folder) / "config.json"
    try:
        if path.stat().st_size > 64 << 20 or not path.is_file():
            return None
        doc = json.loads(path.read_text())
    except (OSError, ValueError, RecursionError):
        return None
    return doc if isinstance(doc, dict) and doc.get("format") == RUN_FORMAT else None


def foreign_files(folder: str | Path, limit: int = 100_000) -> list[Path]:
    """Files and links under ``folder`` that bha does not write (any name outside :data:`OUTPUT_PATTERNS`;
    any symlink, device, FIFO or socket); at most the first few."""
    out: list[Path] = []
    for n, (root, dirs, files) in enumerate(os.walk(folder)):
        if n > limit:
            out.append(Path(root))
            break
        for d in list(dirs):
            if os.path.islink(os.path.join(root, d)):
                out.append(Path(root, d))
                dirs.remove(d)
        for f in files:
            p = os.path.join(root, f)
            if os.path.islink(p) or not os.path.isfile(p) or not any(fnmatch.fnmatchcase(f, pat) for pat in OUTPUT_PATTERNS):
                out.append(Path(p))
        if len(out) >= 5:
            break
    return out


def holds_files(folder: str | Path) -> bool:
    """Whether ``folder`` is a folder holding anything besides bha's lock file (which a run killed before
    it wrote anything leaves behind; such a folder counts as empty)."""
    folder = Path(folder)
    return folder.is_dir() and any(p.name != LOCK_NAME or not p.is_file() for p in folder.iterdir())


def _protected(folder: Path) -> str | None:
    """Why ``folder`` may never be deleted (None when it may)."""
    real = folder.resolve()
    here = Path.cwd().resolve()
    if real == here or real in here.parents:
        return "it is the current folder or lies above it"
    home = Path.home().resolve()
    if real == home or real in home.parents:
        return "it is the home folder or lies above it"
    if real.parent == real or os.path.ismount(real):
        return "it is a filesystem root or mount point"
    return None


def check_replaceable(folder: str | Path, arg: str = "--overwrite") -> None:
    """ValueError naming why ``folder`` may not be replaced: not a bha run folder, a protected place, or a
    file in it that bha did not write. Nothing is touched."""
    folder = Path(folder)
    if folder.is_symlink():
        raise ValueError(f"{arg}: {folder} is a symbolic link; not replacing it")
    if not holds_files(folder):
        return
    why = _protected(folder)
    if why:
        raise ValueError(f"{arg}: {folder}: {why}; not replacing it")
    if read_marker(folder) is None:
        raise ValueError(f"{arg}: {folder} is not a bha run folder (no config.json with bha's {RUN_FORMAT} marker at its top); not deleting it")
    foreign = foreign_files(folder)
    if foreign:
        raise ValueError(f"{arg}: {folder} holds {foreign[0]}, which bha did not write; not deleting the folder")


# ---- one writer ----------------------------------------------------------------------------------------
_HELD: dict[str, list] = {}  # resolved folder -> [fd, depth]: the lock is re-entrant within a process


def check_unlocked(folder: str | Path) -> None:
    """ValueError naming the holder's pid when another process holds ``folder``'s lock now (a check before
    any work; :func:`run_lock` is what keeps the folder to one writer)."""
    lock = Path(folder) / LOCK_NAME
    if str(Path(folder).resolve()) in _HELD or not lock.is_file():
        return
    try:
        fd = os.open(lock, os.O_RDONLY | os.O_NONBLOCK)
    except OSError:
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "unknown"
        raise ValueError(f"out: {folder} is being written by another bha run (pid {holder}); wait for it or choose another folder") from None
    finally:
        os.close(fd)  # releases the probe's shared lock


@contextlib.contextmanager
def run_lock(folder: str | Path) -> Iterator[None]:
    """Hold the folder's exclusive lock for the block (created if missing). ValueError naming the holder's
    pid when another process holds it."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    key = str(folder.resolve())
    if key in _HELD:
        _HELD[key][1] += 1
        try:
            yield
        finally:
            _HELD[key][1] -= 1
        return
    fd = os.open(folder / LOCK_NAME, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "unknown"
        os.close(fd)
        raise ValueError(f"out: {folder} is being written by another bha run (pid {holder}); wait for it or choose another folder") from None
    os.ftruncate(fd, 0)
    os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
    _HELD[key] = [fd, 1]
    if read_marker(folder) is not None:
        remove_temporaries(folder)
    try:
        yield
    finally:
        _HELD.pop(key)
        with contextlib.suppress(OSError):
            os.ftruncate(fd, 0)
        os.close(fd)  # closing the descriptor releases the flock


_TEMPORARY = re.compile(r"^\..+\.[a-z0-9_]{8}\.tmp$|^\..+\.tmp\.(png|mp4)$")  # bha.io's, rendering.write_video's


def remove_temporaries(folder: str | Path) -> list[Path]:
    """Delete the temporary files of atomic writes that a killed run left in the bha run folder
    ``folder`` (and below it); call it only while holding the folder's lock (no writer is left)."""
    gone = []
    for root, dirs, files in os.walk(folder):
        dirs[:] = [d for d in dirs if not os.path.islink(os.path.join(root, d))]
        for f in files:
            p = Path(root, f)
            if _TEMPORARY.match(f) and p.is_file() and not p.is_symlink():
                p.unlink(missing_ok=True)
                gone.append(p)
    return gone


# ---- resume --------------------------------------------------------------------------------------------
def check_resume(folder: str | Path, config: dict[str, Any], inputs: dict[str, str | Path | None] | None = None) -> None:
    """ValueError unless ``folder``'s config.json is a bha run of this configuration whose input files
    still have the recorded content (the first difference is named)."""
    path = Path(folder) / "config.json"
    saved = read_marker(folder)
    if saved is None:
        raise ValueError(f"resume: {path} is not the config.json of a bha run")
    if config_part(saved) != json.loads(json.dumps(config)):
        raise ValueError(f"resume: {path} differs from this run's configuration (same options as the run to resume?)")
    recorded = saved.get("inputs") or {}
    for name, p in (inputs or {}).items():
        if p is None:
            continue
        rec = recorded.get(name)
        if rec is None or rec.get("sha256") != sha256(p):
            raise ValueError(f"resume: input {name} ({p}) has changed since the run started (its SHA-256 differs from the one in {path})")


# ---- replace -------------------------------------------------------------------------------------------
@contextlib.contextmanager
def replacing(folder: str | Path, arg: str = "--overwrite") -> Iterator[None]:
    """Replace the run folder ``folder`` by what the block writes into it (see the module docstring).

    The old folder (checked by :func:`check_replaceable`, locked while it is moved) is renamed to a hidden
    sibling; the block runs with the new folder locked; on success the old folder is deleted, on any
    exception (Ctrl-C included) the new one is deleted and the old one restored.
    """
    folder = Path(folder)
    check_replaceable(folder, arg)
    aside = None
    if holds_files(folder):
        with run_lock(folder):  # nobody writes into it while it moves
            aside = folder.with_name(f".{folder.name}.bha-replaced-{os.getpid()}")
            os.rename(folder, aside)
    try:
        with run_lock(folder):
            yield
    except BaseException:
        if aside is not None:
            if folder.is_dir() and not foreign_files(folder):  # the failed run's own files only
                shutil.rmtree(folder, ignore_errors=True)
            if not folder.exists():
                os.rename(aside, folder)
        raise
    if aside is not None:
        shutil.rmtree(aside)

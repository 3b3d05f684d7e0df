"""Checks of the ``bha`` command line: every number, path and file, before any work starts.

Two kinds, both ending in one line ``bha COMMAND: error: ARGUMENT: what is wrong`` and exit code 2:

* argparse ``type=`` functions (:func:`positive_int`, :func:`seed`, :func:`output_dir`,
  :func:`learner_file`, ...) run while the arguments are parsed; :class:`Parser` prints their
  failures as that one line;
* checks that need several arguments (run folders with ``--resume`` / ``--overwrite``, config files
  to resume) live in a command's ``check(args)``, which bha.experiments.cli runs before ``run(args)``;
  they raise ValueError naming the argument or the file.

Output folders are checked up front, so a run never fails at its end because it cannot write: the
folder must not be an existing file, must not lie on a kernel file system (/proc, /sys, /dev except
/dev/shm), and its nearest existing parent must accept a file (a probe file is created and removed).
"""

from __future__ import annotations

import argparse
import math
import os
import re
import tempfile
from pathlib import Path
from typing import Any, Callable, NoReturn

import numpy as np

SEED_MAX = 2**32 - 1  # numpy seeds are non-negative; 32 bits keep trial seeds (seed + i) in int64 arrays
_KERNEL_FS = ("/proc", "/sys", "/dev")  # pseudo file systems: never a place for results
_NPY_MAGIC = b"\x93NUMPY"


# ---- the parser --------------------------------------------------------------------------------------
class DefaultsFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Every option's help ends with its default, unless the help text states it (``default ...``)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        unset = action.default is None or action.default is False or action.default is argparse.SUPPRESS  # not ==: 0 == False
        if unset or "default" in text.lower() or not action.option_strings:
            return text
        return f"{text} (default: %(default)s)"


class Parser(argparse.ArgumentParser):
    """argparse with every default in --help and one-line errors (no usage block): exit code 2."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", DefaultsFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> NoReturn:
        # argparse writes "argument --seed: ..."; the project's messages start with the argument itself
        message = re.sub(r"^argument ([^:]+): ", r"\1: ", message)
        self.exit(2, f"{self.prog}: error: {printable(' '.join(message.split()))}\n")


def printable(text: str) -> str:
    """``text`` with every control character escaped (a newline or an ANSI escape in a file name must not
    break the one-line message or the terminal)."""
    return "".join(ch if ch.isprintable() else repr(ch)[1:-1] for ch in text)


# ---- numbers ---------------------------------------------------------------------------------------------
def _integer(text: str, lo: int, hi: int | None = None) -> int:
    from bha.experiments.engine.limits import power_text

    want = f"an integer >= {lo}" if hi is None else f"an integer in {lo}..{power_text(hi)}"
    if len(text) > 40:  # int() of a 10^6-digit string takes seconds (and Python refuses beyond 4300 digits)
        raise argparse.ArgumentTypeError(f"need {want}, got {len(text)} characters")
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"need {want}, got {text!r}") from None
    if value < lo or (hi is not None and value > hi):
        raise argparse.ArgumentTypeError(f"need {want}, got {text!r}")
    return value


def positive_int(text: str) -> int:
    """An integer in 1..10^9 (sample counts, intervals, workers; bha.experiments.engine.limits.COUNT_MAX)."""
    from bha.experiments.engine.limits import COUNT_MAX

    return _integer(text, 1, COUNT_MAX)


def count(text: str) -> int:
    """An integer in 0..10^9 (optional amounts such as held-out targets)."""
    from bha.experiments.engine.limits import COUNT_MAX

    return _integer(text, 0, COUNT_MAX)


def run_count(text: str) -> int:
    """An integer in 1..10^5 (trials, seeds: bha.experiments.engine.limits.RUNS_MAX)."""
    from bha.experiments.engine.limits import RUNS_MAX

    return _integer(text, 1, RUNS_MAX)


def seed(text: str) -> int:
    """A seed: an integer in 0 .. 2^32 - 1."""
    return _integer(text, 0, SEED_MAX)


def positive_float(text: str) -> float:
    """A finite number > 0 (rates, gains, durations)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"need a finite number > 0, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"need a finite number > 0, got {text!r}")
    return value


def fraction(text: str) -> float:
    """A number in (0, 1] (forgetting factors)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"need a number in (0, 1], got {text!r}") from None
    if not (math.isfinite(value) and 0.0 < value <= 1.0):
        raise argparse.ArgumentTypeError(f"need a number in (0, 1], got {text!r}")
    return value


# ---- paths -----------------------------------------------------------------------------------------------
def _kernel_fs(path: Path) -> str | None:
    """The kernel file system ``path`` lies on (after resolving links), or None."""
    real = os.path.realpath(path)
    if real == "/dev/shm" or real.startswith("/dev/shm/"):
        return None  # shared memory is an ordinary, writable tmpfs
    return next((root for root in _KERNEL_FS if real == root or real.startswith(root + "/")), None)


def _existing_parent(path: Path) -> Path:
    """The nearest existing ancestor of ``path`` (``path`` itself if it exists)."""
    p = Path(os.path.abspath(path))
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def _probe_writable(folder: Path) -> str | None:
    """None if a file can be created in ``folder`` (it is removed at once), else the reason."""
    try:
        fd, name = tempfile.mkstemp(dir=folder, prefix=".bha-probe-")
    except OSError as exc:
        return exc.strerror or str(exc)
    os.close(fd)
    os.unlink(name)
    return None


def _not_on_kernel_fs(path: Path, what: str) -> None:
    root = _kernel_fs(path)
    if root is not None:
        raise ValueError(f"{path} is under {root}, a kernel file system, not {what}")


ROOM = 128  # bytes bha adds below a results folder: subfolders (plant, trials) and file names with their temporaries


def short(text: Any, keep: int = 80) -> str:
    """``text`` (a path), shortened in the middle beyond ``keep`` characters, for a one-line message."""
    text = str(text)
    return text if len(text) <= keep else f"{text[: keep // 2]}...{text[-(keep // 2 - 3):]} ({len(text)} characters)"


def check_path_room(path: Path, room: int = ROOM) -> None:
    """``path`` is printable, each part at most NAME_MAX bytes and the whole, with ``room`` bytes for what bha
    writes below it, shorter than PATH_MAX (ValueError with the reason otherwise). Checked on the text
    alone, before the path is looked at (a stat of a too-long path fails)."""
    text = str(path)
    if not text.isprintable():
        bad = next(ch for ch in text if not ch.isprintable())
        raise ValueError(f"{short(text)!r} holds the control character {bad!r}; need a printable path")
    try:
        name_max, path_max = os.pathconf("/", "PC_NAME_MAX"), os.pathconf("/", "PC_PATH_MAX")
    except (OSError, ValueError):
        name_max, path_max = 255, 4096
    long = next((p for p in Path(path).parts if len(os.fsencode(p)) > name_max), None)
    if long is not None:
        raise ValueError(f"{short(text)}: the part {short(long, 30)} is {len(os.fsencode(long))} bytes long, more than the "
                         f"{name_max} a file name may have")
    size = len(os.fsencode(os.path.abspath(text)))
    if size + room >= path_max:
        raise ValueError(f"{short(text)}: {size} bytes long; with the {room} bytes of the files written in it, more than the "
                         f"{path_max} a path may have")


def check_output_dir(path: Path) -> Path:
    """``path`` can be (created and) written as a results folder; ValueError with the reason otherwise."""
    path = Path(path)
    check_path_room(path)
    _not_on_kernel_fs(path, "a folder for results")
    if path.exists() and not path.is_dir():
        raise ValueError(f"{path} is an existing file, not a folder")
    parent = _existing_parent(path)
    if not parent.is_dir():
        raise ValueError(f"cannot create {path}: {parent} is a file")
    reason = _probe_writable(parent)
    if reason is not None:
        raise ValueError(f"cannot write in {parent} ({reason})")
    return path


def check_output_file(path: Path) -> Path:
    """``path`` can be written as a file: not a folder, not on a kernel file system, its folder writable."""
    path = Path(path)
    _not_on_kernel_fs(path, "a file for results")
    if path.is_dir():
        raise ValueError(f"{path} is a folder, need a file name")
    check_output_dir(path.parent)
    return path


def input_error(exc: BaseException, path: Any) -> str:
    """The one-line reason of any exception met while reading the input ``path`` (naming it)."""
    if isinstance(exc, ValueError):
        return str(exc)
    if isinstance(exc, RecursionError):
        return f"{path}: nested too deeply"
    if isinstance(exc, MemoryError):
        return f"{path}: not enough memory to read it"
    if isinstance(exc, OSError):
        return f"cannot read {short(path)} ({exc.strerror or exc})"
    return f"{path}: {type(exc).__name__}: {exc}"


def _as_type(check: Callable[[Path], Any]) -> Callable[[str], Path]:
    """An argparse ``type=`` from a check that raises ValueError (any other exception, e.g. a RecursionError
    of a deeply nested file, a MemoryError or an OSError, is reported the same way, naming the file)."""

    def convert(text: str) -> Path:
        try:
            check(Path(text))
        except Exception as exc:  # noqa: BLE001 - whatever reading the input raised: one line, exit 2
            raise argparse.ArgumentTypeError(input_error(exc, text)) from None
        return Path(text)

    convert.__name__ = check.__name__
    return convert


output_dir = _as_type(check_output_dir)
output_file = _as_type(check_output_file)


def check_input_file(path: Path) -> Path:
    """``path`` is an existing, readable regular file of at most 1 GiB (bha.io.INPUT_MAX_BYTES)."""
    import stat

    from bha.io import INPUT_MAX_BYTES

    path = Path(path)
    if not str(path).isprintable():
        raise ValueError(f"{str(path)!r}: need a printable file name")
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise ValueError(f"no such file: {path}") from None
    except OSError as exc:  # a name too long, a loop of links, a part that is a file
        raise ValueError(f"cannot read {short(path)} ({exc.strerror or exc})") from None
    if not stat.S_ISREG(st.st_mode):
        raise ValueError(f"{path} is not a regular file")
    if not os.access(path, os.R_OK):
        raise ValueError(f"{path} is not readable")
    if st.st_size > INPUT_MAX_BYTES:
        raise ValueError(f"{path} holds {st.st_size} bytes, more than the {INPUT_MAX_BYTES} (1 GiB) an input file may hold")
    return path


input_file = _as_type(check_input_file)


def read_json_file(path: Path, what: str = "JSON") -> Any:
    """The parsed JSON of ``path``; ValueError naming the file if it is missing or not valid JSON."""
    from bha.io import read_input_json

    check_input_file(path)
    try:
        return read_input_json(path)  # never blocking; nesting, memory and encoding named
    except ValueError as exc:
        raise ValueError(f"{path} is not a valid {what} file ({str(exc).removeprefix(f'{path}: ')})") from None


# ---- files with content ------------------------------------------------------------------------------
LEARNER_DIMS = (3, 9)  # a BHA learner maps psi (3) to the 9 bellow lengths


def check_learner_file(path: Path) -> Path:
    """A learner npz written by `bha babble` (format tag checked, no pickle) for the BHA: psi (3) -> 9 lengths."""
    from bha.learning.llm import LocalLinearMap

    check_input_file(path)
    try:
        m = LocalLinearMap.load(path)
    except ValueError as exc:
        raise ValueError(str(exc).removeprefix("path: ")) from None
    if (m.n_in, m.n_out) != LEARNER_DIMS:
        raise ValueError(f"not a learner of the BHA ({path} maps {m.n_in} inputs to {m.n_out} outputs; need psi (3) to the 9 "
                         "bellow lengths)")
    return path


def read_targets(path: Path) -> np.ndarray:
    """(N, 3) finite Cartesian targets [m] from a .npy file (no pickle, its header checked against its
    size, each target's distance finite); ValueError naming the file."""
    from bha.io import load_input_npy, open_input

    check_input_file(path)
    with open_input(path) as fh:
        if fh.read(len(_NPY_MAGIC)) != _NPY_MAGIC:
            raise ValueError(f"{path} is not a .npy array file")
    x = load_input_npy(path)
    if x.dtype.kind not in "iuf":
        raise ValueError(f"{path} holds {x.dtype} values, need numbers (targets in metres)")
    if x.ndim != 2 or x.shape[1] != 3 or x.shape[0] < 1:
        raise ValueError(f"{path} has shape {x.shape}, need (N, 3) targets in metres")
    x = x.astype(np.float64)
    bad = np.flatnonzero(~np.all(np.isfinite(x), axis=1))
    if bad.size:
        raise ValueError(f"{path} contains NaN or inf (row {int(bad[0])})")
    with np.errstate(over="ignore"):
        far = np.flatnonzero(~np.isfinite(np.linalg.norm(x, axis=1)))
    if far.size:  # finite, but the distance overflows (1e308): psi would be NaN
        raise ValueError(f"{path}: row {int(far[0])} is too far from the origin to be a target ({x[far[0]].tolist()} m)")
    return x


def check_targets_json(path: Path) -> Path:
    """A targets file (X* and the held-out sets) as `bha targets build` writes it (bha.learning.targets)."""
    from bha.learning.targets import load_targets

    check_input_file(path)
    ts = load_targets(path)  # ValueError "targets file PATH: ..." naming what is wrong
    check_reach(ts, path)
    return path


def check_reach(ts: Any, path: Path) -> None:
    """Every point of the target set ``ts`` (X*, inside, outside) within the trunk's greatest reach
    (bha.twin.reach, 1.01 m): a farther point can never be reached, so the run would measure nothing."""
    from bha.twin.reach import beyond_reach, max_reach

    reach = max_reach()
    for key in ("targets", "inside", "outside"):
        far = np.flatnonzero(beyond_reach(getattr(ts, key), reach))
        if far.size:
            x = getattr(ts, key)[far[0]]
            raise ValueError(f"targets file {path}: {key!r} row {int(far[0])} ({np.linalg.norm(x):.3g} m from the base) lies beyond the "
                             f"trunk's greatest reach ({reach:.2f} m); {far.size} point(s) do")


def check_grid_file(path: Path) -> Path:
    """A grid.json (bha.learning.workspace.GridSpec) as `bha babble --write-grid` writes it."""
    from bha.learning.targets import grid_from_json

    from bha.learning.workspace import target_grid
    from bha.twin.reach import beyond_reach, max_reach

    doc = read_json_file(path, "grid")
    try:
        grid = grid_from_json(doc, str(path))
    except ValueError as exc:
        raise ValueError(f"{path} is not a grid file ({str(exc).removeprefix(f'{path}: ')})") from None
    if beyond_reach(target_grid(grid), max_reach()).any():
        raise ValueError(f"{path}: its outer radius {grid.r_max:g} m lies beyond the trunk's greatest reach ({max_reach():.2f} m)")
    return path


def check_twin_params_file(path: Path) -> Path:
    """A twin parameter file (bha-twin-params-v1, e.g. written by `bha calibrate`): read, and every value
    applied to the twin's parameters (an unknown path or a refused value names the file)."""
    from bha.twin.twin_params import load_params

    check_input_file(path)
    try:
        load_params(str(path))
    except ValueError as exc:
        msg = str(exc)
        raise ValueError(msg if str(path) in msg else f"parameter file {path}: {msg}") from None
    return path


learner_file = _as_type(check_learner_file)
twin_params_file = _as_type(check_twin_params_file)
targets_file = _as_type(read_targets)
targets_json = _as_type(check_targets_json)
grid_file = _as_type(check_grid_file)


def check_ranges() -> None:
    """The packaged actuation ranges (models/ranges.json) load; ValueError naming the file otherwise."""
    from bha.twin.ranges import ActuationRanges, ranges_path

    try:
        ActuationRanges.load()
    except Exception as exc:  # noqa: BLE001 - any failure to read the packaged file names it
        msg = input_error(exc, ranges_path())
        raise ValueError(msg if str(ranges_path()) in msg else f"{ranges_path()}: {msg}") from None


# ---- run folders ---------------------------------------------------------------------------------------
def run_id(text: str) -> str:
    """A run folder name (bha.experiments.engine.results.check_run_id)."""
    from bha.experiments.engine.results import check_run_id

    try:
        return check_run_id(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def check_run_folder(folder: Path, arg: str, resume: bool, overwrite: bool, resumable: bool = True) -> None:
    """The rule for run folders (bha.experiments.engine.run_folder): a folder that holds anything is refused
    unless ``--resume`` (a bha run folder; ``resumable``: the command has one) or ``--overwrite`` (a bha run
    folder whose every file bha wrote, and not the current folder, one above it, the home folder or a root)."""
    from bha.experiments.engine.run_folder import check_replaceable, check_unlocked, holds_files, read_marker

    folder = Path(folder)
    try:
        check_path_room(folder)
    except ValueError as exc:
        raise ValueError(f"{arg}: {exc}") from None
    if resume and overwrite:
        raise ValueError("--resume, --overwrite: choose one (continue the run or replace it)")
    try:
        check_unlocked(folder)  # a run writing there now is named first, whatever the options
    except ValueError as exc:
        raise ValueError(f"{arg}: {str(exc).removeprefix('out: ')}") from None
    used = holds_files(folder)
    if resume:
        if not (folder / "config.json").is_file():
            raise ValueError(f"--resume: nothing to resume in {folder} (no config.json of an earlier run)")
        read_json_file(folder / "config.json", "run configuration")
        if read_marker(folder) is None:
            raise ValueError(f"--resume: {folder / 'config.json'} is not the config.json of a bha run")
    elif overwrite:
        check_replaceable(folder)
    elif used:
        hint = "pass --resume to continue that run, " if resumable else "pass "
        raise ValueError(f"{arg}: {folder} already holds files; {hint}--overwrite to replace it, or choose another folder")


def replacing_if(overwrite: bool, folder: Path):  # noqa: ANN201 - a context manager
    """``--overwrite``: replace the run folder by the new run (bha.experiments.engine.run_folder.replacing)."""
    import contextlib

    from bha.experiments.engine.run_folder import replacing

    return replacing(folder) if overwrite else contextlib.nullcontext()


def add_run_folder_options(parser: argparse.ArgumentParser, resume: str | None) -> None:
    """``--overwrite`` and, if ``resume`` (its help) is given, ``--resume``."""
    if resume is not None:
        parser.add_argument("--resume", action="store_true", help=resume)
    parser.add_argument("--overwrite", action="store_true",
                        help="replace an existing run folder (only a bha run folder holding nothing but bha's files; the old one "
                        "is deleted once the new run has finished)")


# ---- config fields ----------------------------------------------------------------------------------
def setting(text: str) -> tuple[str, Any]:
    """``NAME=VALUE`` of a config field (bha.experiments.sweep_params: trial.*, babbling.*, feedback.*,
    twin.*), the value read by the field's type."""
    from bha.experiments.sweep_params import parse_value

    name, eq, value = text.partition("=")
    if not eq or not name.strip() or "," in value:
        raise argparse.ArgumentTypeError(f"need NAME=VALUE with one value (e.g. babbling.rate=0.05), got {text!r}")
    try:
        return name.strip(), parse_value(name.strip(), value)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_set_option(parser: argparse.ArgumentParser) -> None:
    """``--set NAME=VALUE`` (repeatable): the one syntax for learner, feedback, trial and twin fields."""
    parser.add_argument("--set", dest="settings", type=setting, action="append", default=[], metavar="NAME=VALUE",
                        help="set a config field, repeatable: babbling.FIELD (bha.learning.goal_babbling.BabblingConfig, e.g. "
                        "babbling.rate=0.05, babbling.radius=0.05, babbling.rate_half_life=30000), feedback.FIELD, trial.FIELD, "
                        "twin.FIELD (--plant twin; e.g. twin.params.pneumatics.conductance=2e-8); the names `bha sweep` takes (default: none)")


def add_twin_params_option(parser: argparse.ArgumentParser) -> None:
    """``--twin-params PATH``: the twin's parameters from a file (read and checked while parsing)."""
    parser.add_argument("--twin-params", type=twin_params_file, default=None, metavar="PATH",
                        help="the twin's parameters from a bha-twin-params-v1 file, e.g. written by `bha calibrate` (--plant twin; "
                        "default: the packaged models/twin_params.json)")


def check_twin_params_plant(args: argparse.Namespace, plants: tuple[str, ...] = ("twin", "both")) -> None:
    """``--twin-params`` only where a twin is built (ValueError naming it otherwise)."""
    if getattr(args, "twin_params", None) is not None and getattr(args, "plant", "twin") not in plants:
        raise ValueError(f"--twin-params: only with --plant twin (got --plant {args.plant})")

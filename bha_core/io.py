"""Atomic file writes (a crash or a kill never leaves a half-written result behind) and the reading of
input files (never blocking, bounded in size, never a pickle, every failure a ValueError naming the file)."""

from __future__ import annotations

import io
import json
import math
import os
import stat
import tempfile
import zipfile
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

_UMASK = os.umask(0)
os.umask(_UMASK)


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` via a temporary file in the same folder and an atomic rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, 0o666 & ~_UMASK)  # mkstemp makes 0600 files; results are meant to be shared
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def atomic_write_text(path: str | Path, text: str) -> Path:
    return atomic_write_bytes(path, text.encode())


def atomic_write_json(path: str | Path, obj: Any) -> Path:
    return atomic_write_text(path, json.dumps(obj, indent=2) + "\n")


def atomic_savez(path: str | Path, **arrays: np.ndarray) -> Path:
    """np.savez_compressed, atomically. Load with ``np.load(path, allow_pickle=False)``."""
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    return atomic_write_bytes(path, buf.getvalue())


# ---- reading input files ---------------------------------------------------------------------------------
INPUT_MAX_BYTES = 1 << 30  # 1 GiB: no input file of bha comes near it (the packaged targets.json is ~150 kB)


def _size(n: int) -> str:
    return f"{n / (1 << 30):.3g} GiB" if n >= 1 << 30 else f"{n / (1 << 20):.3g} MiB" if n >= 1 << 20 else f"{n} bytes"


def open_input(path: str | Path, max_bytes: int = INPUT_MAX_BYTES) -> BinaryIO:
    """``path`` opened for binary reading, without ever blocking: ValueError naming the file when it
    cannot be opened, is not a regular file (a FIFO, a device, a folder) or holds more than ``max_bytes``.

    The file is opened non-blocking and checked on its descriptor, so a FIFO swapped in after a check
    cannot make the read wait for a writer.
    """
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise ValueError(f"cannot read {path} ({exc.strerror or exc})") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise ValueError(f"{path} is not a regular file")
        if st.st_size > max_bytes:
            raise ValueError(f"{path} holds {_size(st.st_size)}, more than the {_size(max_bytes)} an input file may hold")
        os.set_blocking(fd, True)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def read_input_bytes(path: str | Path, max_bytes: int = INPUT_MAX_BYTES) -> bytes:
    """The content of the regular file ``path`` (:func:`open_input`); ValueError naming it otherwise."""
    with open_input(path, max_bytes) as fh:
        try:
            return fh.read()
        except MemoryError:
            raise ValueError(f"{path}: not enough memory to read it") from None
        except OSError as exc:
            raise ValueError(f"cannot read {path} ({exc.strerror or exc})") from None


def read_input_json(path: str | Path, max_bytes: int = INPUT_MAX_BYTES) -> Any:
    """The parsed JSON of ``path``; ValueError naming the file for anything that is not JSON bha can
    hold: unreadable, not UTF-8, invalid, nested too deeply, too large for memory."""
    data = read_input_bytes(path, max_bytes)
    try:
        return json.loads(data)
    except RecursionError:
        raise ValueError(f"{path}: JSON nested too deeply") from None
    except MemoryError:
        raise ValueError(f"{path}: not enough memory to parse it") from None
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    except ValueError as exc:  # json.JSONDecodeError
        raise ValueError(f"{path}: not valid JSON ({exc})") from None


def _npy_header(fh: BinaryIO, size: int, where: str) -> None:
    """Check the .npy header at ``fh``'s position against the ``size`` bytes the array may occupy:
    numbers only (no object arrays, so never a pickle) and exactly the data its shape claims."""
    start = fh.tell()
    try:
        version = np.lib.format.read_magic(fh)
        if version not in ((1, 0), (2, 0)):
            raise ValueError(f"unsupported .npy version {version}")
        read = np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
        shape, _, dtype = read(fh)
    except (ValueError, OSError, EOFError, SyntaxError, TypeError) as exc:
        raise ValueError(f"{where}: not a .npy array ({' '.join(str(exc).split())})") from None
    if dtype.hasobject:
        raise ValueError(f"{where}: holds Python objects (a pickle), which bha never loads")
    need = fh.tell() - start + math.prod(shape) * dtype.itemsize
    if need != size:
        raise ValueError(f"{where}: its header claims shape {shape} of {dtype} ({_size(need)}), but it holds {_size(size)}")


def load_input_npy(path: str | Path, max_bytes: int = INPUT_MAX_BYTES) -> np.ndarray:
    """The array of the .npy file ``path``: regular, at most ``max_bytes``, its header consistent with
    its size, never a pickle; ValueError naming the file otherwise."""
    with open_input(path, max_bytes) as fh:
        _npy_header(fh, os.fstat(fh.fileno()).st_size, str(path))
        fh.seek(0)
        try:
            return np.load(fh, allow_pickle=False)
        except MemoryError:
            raise ValueError(f"{path}: not enough memory to load it") from None
        except (OSError, ValueError, EOFError) as exc:
            raise ValueError(f"cannot read {path} as .npy ({' '.join(str(exc).split())})") from None


def load_input_npz(path: str | Path, max_bytes: int = INPUT_MAX_BYTES) -> dict[str, np.ndarray]:
    """All arrays of the npz archive ``path``: regular, at most ``max_bytes`` packed and unpacked, every
    member's header consistent with its size, never a pickle; ValueError naming the file otherwise."""
    with open_input(path, max_bytes) as fh:
        try:
            with zipfile.ZipFile(fh) as zf:
                infos = zf.infolist()
                total = sum(i.file_size for i in infos)
                if total > max_bytes:
                    raise ValueError(f"{path}: its arrays unpack to {_size(total)}, more than {_size(max_bytes)}")
                out = {}
                for info in infos:
                    if not info.filename.endswith(".npy"):
                        raise ValueError(f"{path}: {info.filename!r} is not an array of an npz archive")
                    with zf.open(info) as member:
                        _npy_header(member, info.file_size, f"{path}: {info.filename}")
                    with zf.open(info) as member:
                        out[info.filename[: -len(".npy")]] = np.lib.format.read_array(member, allow_pickle=False)
                return out
        except MemoryError:
            raise ValueError(f"{path}: not enough memory to load it") from None
        except (zipfile.BadZipFile, zipfile.LargeZipFile, OSError, EOFError, NotImplementedError, RuntimeError) as exc:
            raise ValueError(f"{path}: not a readable npz archive ({' '.join(str(exc).split()) or type(exc).__name__})") from None

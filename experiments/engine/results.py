"""Results folders: ``results/<experiment>/<run-id>/`` with config, arrays, metrics, plots, report.

Everything is written atomically, so an interrupted run leaves complete files only.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import json
from pathlib import Path
from typing import Any

import numpy as np

from bha.io import atomic_savez, atomic_write_bytes, atomic_write_json, atomic_write_text


OMIT_DEFAULT = {"omit_default": True}


def to_jsonable(obj: Any) -> Any:
    """Dataclasses, numpy scalars/arrays, tuples and paths to plain JSON types. A field marked
    ``metadata=OMIT_DEFAULT`` is left out at its default, so adding it keeps older runs resumable."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_jsonable(getattr(obj, f.name)) for f in dataclasses.fields(obj)
                if not (f.metadata.get("omit_default") and getattr(obj, f.name) == f.default)}
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    return obj


def figure_png(fig: Any, **kwargs: Any) -> bytes:
    """A matplotlib figure as PNG bytes (laid out, 110 dpi unless ``kwargs`` say otherwise), its title (the
    suptitle, else its only panel's title) in the PNG's ``Title`` text chunk; the figure is closed, also
    when rendering fails."""
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    try:
        title = " ".join(fig._suptitle.get_text().split()) if fig._suptitle is not None else ""  # one line, however wrapped
        if not title and len(fig.axes) == 1:
            title = fig.axes[0].get_title()
        buf = io.BytesIO()
        fig.tight_layout()
        fig.savefig(buf, **{"format": "png", "dpi": 110, "metadata": {"Title": title, "Software": "bha"}, **kwargs})
        return buf.getvalue()
    finally:
        plt.close(fig)


def savefig_atomic(fig: Any, path: str | Path, **kwargs: Any) -> Path:
    """``fig.savefig(path, **kwargs)``, atomically: the image is rendered in memory and written by
    bha.io (a temporary name in the same folder, then a rename), so a kill leaves the old file or none."""
    import io

    path = Path(path)
    buf = io.BytesIO()
    fig.savefig(buf, format=kwargs.pop("format", path.suffix.lstrip(".") or "png"), **kwargs)
    return atomic_write_bytes(path, buf.getvalue())


def save_figure(fig: Any, out: Path | None, name: str) -> str | None:
    """Save a matplotlib figure as ``out/name`` atomically (bha.io: a temporary file, then a rename) and close
    it (:func:`figure_png`). Returns the path written, or None when ``out`` is None (the figure is only closed).
    """
    if out is None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        plt.close(fig)
        return None
    path = Path(out) / name
    atomic_write_bytes(path, figure_png(fig))
    return str(path)


class RunFolder:
    """One run's folder.

    Args:
        path: the folder (created). Use :meth:`new` for the default ``results/<experiment>/<run-id>``.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.path.mkdir(parents=True, exist_ok=True)

    @classmethod
    def new(cls, experiment: str, root: str | Path = "results", run_id: str | None = None) -> "RunFolder":
        run_id = run_id or _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
        return cls(Path(root) / experiment / run_id)

    def file(self, name: str) -> Path:
        return self.path / name

    def write_config(self, config: Any, kind: str) -> Path:
        """config.json with bha's run marker and provenance (bha.experiments.engine.run_folder)."""
        from bha.experiments.engine.run_folder import write_run_config

        return write_run_config(self.path, to_jsonable(config), kind)

    def write_metrics(self, metrics: Any, name: str = "metrics.json") -> Path:
        return atomic_write_json(self.file(name), to_jsonable(metrics))

    def read_json(self, name: str) -> Any:
        return json.loads(self.file(name).read_text())

    def save_arrays(self, name: str, **arrays: np.ndarray) -> Path:
        return atomic_savez(self.file(name), **{k: np.asarray(v) for k, v in arrays.items()})

    def write_report(self, text: str) -> Path:
        return atomic_write_text(self.file("report.md"), text)


def markdown_table(header: list[str], rows: list[list[Any]]) -> str:
    """A GitHub-markdown table; floats printed with 4 significant digits."""
    fmt = lambda v: f"{v:.4g}" if isinstance(v, float) else str(v)  # noqa: E731
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(fmt(v) for v in row) + " |" for row in rows]
    return "\n".join(lines)


def check_run_id(text: str) -> str:
    """A run folder name: a plain, printable name of at most 255 bytes (no path separator, not '.' or
    '..', no control character), so the folder stays where its root says (ValueError otherwise)."""
    if (not text or text in (".", "..") or any(c in text for c in "/\\") or not text.isprintable()
            or len(text.encode("utf-8", "surrogatepass")) > 255):
        raise ValueError(f"need a plain folder name (printable, at most 255 bytes, no '/', not '.' or '..'), got {text!r}")
    return text

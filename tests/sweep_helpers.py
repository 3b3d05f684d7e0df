"""Module-level task functions for the sweep backend tests (sent to worker processes by reference)."""

from pathlib import Path


def fail_first_attempt(folder: str, x: int) -> int:
    """Raises on the first call for ``x`` (a marker file remembers it), returns x * x on the next."""
    marker = Path(folder) / f"attempt_{x}"
    if not marker.exists():
        marker.write_text("1")
        raise RuntimeError(f"first attempt of {x} fails")
    return x * x


def always_fail(x: int) -> int:
    raise ValueError(f"run {x} cannot run\nsecond line")


def where_is_bha() -> str:
    """The folder the worker imported bha from."""
    import bha

    return str(Path(bha.__file__).parent)


def assigned_cpus() -> float:
    """The CPUs Ray assigned to this task."""
    import ray

    return ray.get_runtime_context().get_assigned_resources().get("CPU", 0.0)

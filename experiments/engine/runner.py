"""The one trial loop of every experiment (babble, nonstationary, reproduce, main, sweeps).

A trial is a plant and a goal babbler (branch ``"on"``), evaluated at fixed sample counts. The loop,
at every sample t up to T: ``condition(t)`` (a plant-condition schedule, Sec. V); at an evaluation
point ``evaluate(t)`` and a checkpoint; then, before the next sample, every branch is re-settled at its
last babbling command (``GoalBabbler.resume``: evaluation movements never enter the learning,
Sec. IV-A) and ``fork(t)`` may add branches (the frozen learning-off copy at T_s, Sec. V-B); every
branch then steps once. What varies between experiments lives in a :class:`Trial`.

With a :class:`Checkpoint`, the state after every evaluation is written (learner with its random
streams, plant, the trial's records; bha.experiments.engine.checkpoint), and ``resume=True`` continues from it to
exactly the numbers of an uninterrupted run. A finished trial's result is committed with
:func:`save_result` and read back by :func:`load_result`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable

from bha.learning.goal_babbling import GoalBabbler

Branches = dict[str, GoalBabbler]


class Trial:
    """An experiment's part of a trial; the runner calls these. Subclasses set ``samples`` and
    ``points`` (the evaluation sample counts) and define :meth:`learner` and :meth:`evaluate`."""

    samples: int
    points: Iterable[int]
    resume_s: float = 20.0  # [s] re-settling after an evaluation (GoalBabbler.resume's default)

    def learner(self) -> GoalBabbler:
        """A fresh plant and learner (the branch "on")."""
        raise NotImplementedError

    def condition(self, t: int, branches: Branches) -> None:
        """Before sample t and its evaluation: the plant condition (default: stationary)."""

    def evaluate(self, t: int, branches: Branches) -> None:
        """At an evaluation point: measure every branch and record it."""
        raise NotImplementedError

    def fork(self, t: int, branches: Branches) -> None:
        """After the evaluation at t and the re-settling: add branches (default: none)."""

    def state(self) -> dict[str, Any]:
        """The records so far, as a state dict (arrays + JSON scalars) for checkpoints."""
        return {}

    def load_state(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state`."""


@dataclass(frozen=True)
class Checkpoint:
    """Where a trial's checkpoints go (``folder``/``stem``_checkpoint.json + npz) and what they must
    match on resume (``meta``: e.g. the configuration and the trial index)."""

    folder: Path
    stem: str
    meta: dict[str, Any]

    def save(self, t: int, babbler: GoalBabbler, records: dict[str, Any], wall_s: float) -> None:
        from bha.experiments.engine.checkpoint import plant_state_tree, save_checkpoint

        save_checkpoint(self.folder, self.stem, t, {**self.meta, "wall_s": wall_s, "babbler": babbler.state_dict(),
                                                    "plant": plant_state_tree(babbler.plant.get_state()), "result": records})

    def load(self, babbler: GoalBabbler) -> tuple[dict[str, Any], float] | None:
        """Restore ``babbler`` and its plant from the last checkpoint; (records, wall_s), or None without one."""
        from bha.experiments.engine.checkpoint import load_checkpoint, plant_state_from_tree

        st = load_checkpoint(self.folder, self.stem)
        if st is None:
            return None
        if any(st.get(k) != v for k, v in self.meta.items()):
            raise ValueError(f"resume: the checkpoint of {self.stem} in {self.folder} was written with another configuration")
        babbler.load_state_dict(st["babbler"])
        babbler.plant.set_state(plant_state_from_tree(babbler.plant, st["plant"]))
        return st["result"], float(st["wall_s"])

    def remove(self) -> None:
        from bha.experiments.engine.checkpoint import remove_checkpoint

        remove_checkpoint(self.folder, self.stem)


def run_trial(trial: Trial, checkpoint: Checkpoint | None = None, resume: bool = False,
              progress: Callable[[int], None] | None = None, progress_every: int = 0) -> tuple[Branches, float]:
    """Run ``trial`` to ``trial.samples``; returns the branches and the wall time [s] of earlier,
    interrupted parts of the trial (0 unless resumed).

    ``checkpoint`` (for a single branch; ignored for a plant without get_state/set_state): written
    after every evaluation; ``resume`` continues from it (a fresh start without one). ``progress(t)`` is called
    every ``progress_every`` samples (if > 0), at every evaluation point and once at the checkpoint's t on resume.
    """
    from bha.experiments.engine.checkpoint import supports_state

    t0 = time.perf_counter()
    babbler = trial.learner()
    branches: Branches = {"on": babbler}
    if checkpoint is not None and not supports_state(babbler.plant):
        checkpoint = None
    elapsed, resumed = 0.0, False
    if checkpoint is not None and resume:
        loaded = checkpoint.load(babbler)
        if loaded is not None:
            trial.load_state(loaded[0])
            elapsed, resumed = loaded[1], True
            if progress is not None:
                progress(babbler.t)  # a progress bar continues from the checkpoint, not from 0
    points, end, start = set(trial.points), int(trial.samples), babbler.t
    t = start
    while True:
        trial.condition(t, branches)
        at_point = t in points
        if at_point and not (resumed and t == start):
            if progress is not None:
                progress(t)
            trial.evaluate(t, branches)
            if checkpoint is not None:
                checkpoint.save(t, babbler, trial.state(), elapsed + time.perf_counter() - t0)
        if t >= end:
            break
        if at_point:
            for b in branches.values():
                b.resume(seconds=trial.resume_s)
            trial.fork(t, branches)
            if checkpoint is not None and len(branches) > 1:
                raise ValueError("checkpoint: only for single-branch trials (a forked copy is not part of the checkpoint)")
        for b in branches.values():
            b.step()
        t += 1
        if progress_every and progress is not None and t % progress_every == 0 and t not in points:
            progress(t)
    return branches, elapsed


def save_result(folder: Path, stem: str, meta: dict[str, Any], state: dict[str, Any]) -> None:
    """Commit a finished trial: ``stem``_result.npz (arrays), then ``stem``_result.json naming it (the
    commit point read by :func:`load_result`); ``meta`` is what a resume must match."""
    from bha.io import atomic_savez, atomic_write_json
    from bha.learning.state import flatten_state

    meta_json, arrays = flatten_state(state)
    atomic_savez(Path(folder) / f"{stem}_result.npz", **arrays)
    atomic_write_json(Path(folder) / f"{stem}_result.json", {**meta, "npz": f"{stem}_result.npz", "result": meta_json})


def load_result(folder: Path, stem: str, meta: dict[str, Any]) -> dict[str, Any] | None:
    """The state dict of a committed result of ``stem``, or None when there is none (ValueError when it
    was written with another ``meta``)."""
    from bha.experiments.engine.checkpoint import read_arrays, read_json
    from bha.learning.state import unflatten_state

    path = Path(folder) / f"{stem}_result.json"
    if not path.exists():
        return None
    doc = read_json(path, "result")
    if not isinstance(doc, dict) or "result" not in doc:
        raise ValueError(f"resume: {path} is not a trial's result")
    if any(doc.get(k) != v for k, v in meta.items()):
        raise ValueError(f"resume: {path} was written with another configuration")
    return unflatten_state(doc["result"], read_arrays(folder, doc.get("npz"), path))


def one_blas_thread(fn: Callable[..., Any]) -> Callable[..., Any]:
    """Run ``fn`` with BLAS on one thread: a trial's numbers must not depend on the threads of the
    process's BLAS (a batched evaluation's matrix products sum in another order on two threads, and Ray
    workers run one), so they are the same in any process, pool or backend."""
    import functools

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        from threadpoolctl import threadpool_limits

        with threadpool_limits(limits=1, user_api="blas"):
            return fn(*args, **kwargs)

    return wrapper


class TrialProgress:
    """Progress of one trial: a tqdm bar on a terminal, else (if ``verbose``) one line per evaluation.

    The bar is ``tqdm(disable=None)``, i.e. off when stderr is not a terminal, so logs are never
    flooded; evaluation lines then go to stdout (flushed), one per evaluation.
    """

    def __init__(self, index: int, seed: int, total: int, verbose: bool, start: int = 0) -> None:
        self.verbose = verbose
        self.bar = None
        if verbose:
            from tqdm import tqdm

            self.bar = tqdm(total=total, initial=start, desc=f"trial {index} seed {seed}", position=index,
                            disable=None, mininterval=1.0, leave=True, unit="sample", dynamic_ncols=True)
            if self.bar.disable:
                self.bar = None

    def samples(self, t: int) -> None:
        if self.bar is not None:
            self.bar.update(t - self.bar.n)

    def message(self, text: str) -> None:
        if self.bar is not None:
            self.bar.set_postfix_str(text.split(": ", 1)[-1], refresh=True)
        elif self.verbose:
            print(text, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()

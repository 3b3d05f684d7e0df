"""One progress bar over a whole run (`bha main`, `bha reproduce`): trials, evaluations, feedback, videos.

Work is counted in *estimated seconds*: before the run, every stage (a plant's trials, the
re-evaluation, each video, ...) gets an estimate from what it will do, e.g. simulated seconds on the
twin x the measured cost of one (:data:`COSTS`). While a stage runs it advances by the work actually
done: plants are wrapped in :class:`MeteredPlant`, which counts samples and held seconds; videos count
frames. tqdm's ETA is then the remaining estimate at the measured pace, right on a slower or busier
machine as long as the *proportions* of the estimates hold. A stage never runs past its estimate and
jumps to its end when it finishes early.

On a terminal (stdout and stderr) this is one tqdm bar on stderr with an ETA; otherwise plain lines:
the run's own log lines, and one line per finished stage with the elapsed time and the time left.
Trials in worker processes report through a :class:`QueueLink` (a multiprocessing manager queue).
"""

from __future__ import annotations

import math
import sys
import threading
import time
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, Callable, Iterator, Protocol, Sequence


@dataclass(frozen=True)
class PlantCost:
    """Estimated wall time of a plant's work, measured with `bha main` on the 2-core development machine."""

    per_step: float  # [s] one sample besides its simulated time: learner, bookkeeping
    per_sim_s: float  # [s] per simulated second (dynamic plants; 0 for the instant CC plant)
    per_posture: float  # [s] per posture of a batch settle (settle_many; the CC plant)


COSTS = {  # idle machine
    "cc": PlantCost(per_step=5.5e-5, per_sim_s=0.0, per_posture=8e-6),  # 90 000-sample CC trial: ~5 s CPU (bha bench learner)
    "twin": PlantCost(per_step=7e-5, per_sim_s=2.7e-3, per_posture=0.0),  # main's trial: 76 s for 28 500 simulated s
}
FRAME_S = 0.055  # [s] one video frame: two camera views, markers, caption, encoding (main's babble video: 501 in 28-31 s)


class Link(Protocol):
    """Where work and log lines go: the run's progress (same process) or a queue (worker process)."""

    def units(self, amount: float) -> None: ...

    def log(self, text: str) -> None: ...


class MeteredPlant:
    """A plant that reports its work (``COSTS``-weighted) to a link; everything else is the plant's.

    ``settle_many`` exists exactly when the wrapped plant has it, so batch evaluation still chooses
    the same path.
    """

    def __init__(self, plant: Any, link: Link, cost: PlantCost, every_s: float = 0.25) -> None:
        self._plant, self._link, self._cost = plant, link, cost
        self._step_units = cost.per_step + cost.per_sim_s * float(plant.sample_period)
        self._pending, self._every_s, self._last = 0.0, every_s, time.perf_counter()

    def _add(self, units: float) -> None:
        self._pending += units
        now = time.perf_counter()
        if now - self._last >= self._every_s:  # a report per call would swamp a queue
            self._link.units(self._pending)
            self._pending, self._last = 0.0, now

    def step(self, q_star: Any) -> Any:
        obs = self._plant.step(q_star)
        self._add(self._step_units)
        return obs

    def settle(self, q_star: Any, seconds: float = 20.0) -> Any:
        obs = self._plant.settle(q_star, seconds)
        self._add(self._cost.per_sim_s * seconds + self._cost.per_posture)
        return obs

    def _settle_many(self, q_star: Any, seconds: float = 20.0) -> Any:
        out = self._plant.settle_many(q_star, seconds)
        self._add(len(q_star) * (self._cost.per_posture + self._cost.per_sim_s * seconds))
        return out

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__") or name in ("_plant", "_link", "_cost"):  # copy/pickle probes, half-built proxies
            raise AttributeError(name)
        if name == "settle_many" and callable(getattr(self._plant, "settle_many", None)):
            return self._settle_many
        return getattr(self._plant, name)


@dataclass(frozen=True)
class MeteredFactory:
    """Picklable seed -> MeteredPlant(factory(seed)) (for run_experiment's worker processes)."""

    factory: Callable[[int], Any]
    link: Link
    cost: PlantCost
    every_s: float = 0.25  # [s] report at most this often

    def __call__(self, seed: int) -> MeteredPlant:
        return MeteredPlant(self.factory(seed), self.link, self.cost, self.every_s)


def scaled(cost: PlantCost, factor: float) -> PlantCost:
    """``cost`` x ``factor`` (e.g. the share of wall time of one of several trials run in parallel)."""
    return PlantCost(cost.per_step * factor, cost.per_sim_s * factor, cost.per_posture * factor)


def evaluations(samples: int, eval_every: int, eval_at: tuple[int, ...] = ()) -> int:
    """Number of evaluations of a trial: at t = 0, every ``eval_every`` samples, at ``eval_at`` and at the end."""
    return len({*range(0, samples + 1, eval_every), samples, *(t for t in eval_at if t <= samples)})


def _holds(cost: PlantCost, postures: int, seconds: float) -> float:
    return postures * (cost.per_posture + cost.per_sim_s * seconds)


def _feedback(cost: PlantCost, batch: bool, trial: Any, targets: int) -> float:
    """The Sec. IV-C protocol on ``targets``: a feedforward hold, then a loop of samples."""
    from bha.learning.feedback import feedback_steps

    fb, period = trial.feedback_config, trial.sample_period
    steps = feedback_steps(fb, period)
    loop = steps * targets * (cost.per_posture if batch else cost.per_step + cost.per_sim_s * period)
    return _holds(cost, targets, fb.feedforward_s) + loop


def trial_work(trial: Any, cost: PlantCost, batch: bool, targets: int = 120) -> float:
    """Estimated seconds of one bha.experiments.babble trial (``trial``: its TrialConfig; ``batch``: the
    plant settles many postures at once, as the CC plant) on the K = ``targets`` grid."""
    import inspect

    from bha.learning.goal_babbling import GoalBabbler

    n_eval = evaluations(trial.samples, trial.eval_every, getattr(trial, "eval_at", ()))
    resume_s = inspect.signature(GoalBabbler.resume).parameters["seconds"].default  # the posture re-established after each
    held = 2 * trial.heldout  # the inside and outside sets of the targets file (the packaged ones hold 1000 points each)
    work = trial.samples * (cost.per_step + cost.per_sim_s * trial.sample_period)
    work += _holds(cost, n_eval * targets + held, trial.settle_s) + _holds(cost, n_eval - 1, resume_s)
    if trial.feedback:  # the protocol on the targets (every gain) and on the held-out sets (the first gain)
        work += (1 + len(trial.feedback_alphas)) * _feedback(cost, batch, trial, targets) + (_feedback(cost, batch, trial, held) if held else 0.0)
    return work


def reevaluation_work(trial: Any, cost: PlantCost, batch: bool, targets: int = 120) -> float:
    """Estimated seconds of re-evaluating a final learner: an evaluation and the feedback protocol."""
    return _holds(cost, targets, trial.settle_s) + _feedback(cost, batch, trial, targets)


# ---- the bar ------------------------------------------------------------------------------------------
def _clock(seconds: float) -> str:
    seconds = max(0, int(round(seconds)))
    return f"{seconds // 60}:{seconds % 60:02d}"


class RunProgress:
    """The progress of a run planned as ``stages`` [(name, estimated seconds)], in that order.

    Args:
        enabled: False prints nothing (``--json``: stdout is for the result).
        bar: tqdm bar (True), plain lines (False) or None: a bar when stdout and stderr are terminals.
    """

    def __init__(self, stages: Sequence[tuple[str, float]], enabled: bool = True, bar: bool | None = None) -> None:
        self.plan = {name: max(float(est), 1e-6) for name, est in stages}
        self.total = sum(self.plan.values())
        self.enabled = enabled
        self.done = 0.0
        self.t0 = time.perf_counter()
        self._lock = threading.RLock()
        use_bar = enabled and (sys.stdout.isatty() and sys.stderr.isatty() if bar is None else bar)
        self._bar = None
        if use_bar:
            from tqdm import tqdm

            self._bar = tqdm(total=self.total, bar_format="{desc} {percentage:3.0f}%|{bar}| {elapsed}<{remaining}",
                             smoothing=0.05, mininterval=0.5, dynamic_ncols=True, file=sys.stderr, desc="starting")

    def log(self, text: str) -> None:
        if not self.enabled:
            return
        with self._lock:
            if self._bar is not None:
                self._bar.write(text, file=sys.stdout)
            else:
                print(text, flush=True)

    def units(self, amount: float) -> None:
        """Work done outside any stage's accounting (clamped to the plan)."""
        self._advance(amount)

    def _advance(self, amount: float) -> None:
        with self._lock:
            amount = min(max(amount, 0.0), self.total - self.done)
            self.done += amount
            if self._bar is not None and amount > 0:
                self._bar.update(amount)

    def remaining_s(self) -> float | None:
        """Time left at the pace so far (None before any work)."""
        el = time.perf_counter() - self.t0
        return None if self.done <= 0 else el * (self.total - self.done) / self.done

    @contextmanager
    def stage(self, name: str) -> Iterator["Stage"]:
        """Run the planned stage ``name``; on exit it counts as complete."""
        st = Stage(self, name, self.plan.get(name, 0.0))
        if self._bar is not None:
            with self._lock:
                self._bar.set_description_str(name)
        t0 = time.perf_counter()
        try:
            yield st
        finally:
            st.finish()
        if self._bar is None and self.enabled:
            left = self.remaining_s()
            pct = 100.0 * self.done / self.total if self.total else 100.0
            print(f"[{pct:3.0f}%] {name}: {time.perf_counter() - t0:.1f} s (elapsed {_clock(time.perf_counter() - self.t0)}"
                  + (f", about {_clock(left)} left)" if left is not None and self.done < self.total else ")"), flush=True)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def __enter__(self) -> "RunProgress":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class Stage:
    """One planned stage: ``advance`` counts work up to the stage's estimate (also a :class:`Link`)."""

    def __init__(self, progress: RunProgress, name: str, estimate: float) -> None:
        self.progress, self.name, self.estimate, self.done = progress, name, estimate, 0.0

    def units(self, amount: float) -> None:
        amount = min(max(amount, 0.0), self.estimate - self.done)
        if amount > 0:
            self.done += amount
            self.progress._advance(amount)

    def log(self, text: str) -> None:
        self.progress.log(text)

    def fraction(self, f: float) -> None:
        """Advance to fraction ``f`` (0..1) of the stage."""
        self.units(self.estimate * min(max(f, 0.0), 1.0) - self.done)

    def finish(self) -> None:
        self.units(self.estimate - self.done)

    @contextmanager
    def remote(self, per_line: float = 0.0) -> Iterator["QueueLink"]:
        """A picklable link for worker processes; a thread here forwards what they report.

        ``per_line``: work each log line stands for (for workers that report lines only).
        """
        import multiprocessing as mp
        import os
        import queue as _queue
        from multiprocessing.managers import SyncManager

        from bha.experiments.engine.parallel import die_with_parent

        manager = SyncManager(ctx=mp.get_context("spawn"))
        manager.start(die_with_parent, (os.getpid(),))  # the queue's server process dies with this one
        with manager:
            q = manager.Queue()
            stop = threading.Event()

            def drain() -> None:
                while True:
                    try:
                        kind, value = q.get(timeout=0.2)
                    except _queue.Empty:
                        if stop.is_set():
                            return
                        continue
                    except (EOFError, OSError):
                        return
                    if kind == "units":
                        self.units(value)
                    else:
                        self.log(value)
                        self.units(per_line)

            thread = threading.Thread(target=drain, daemon=True)
            thread.start()
            try:
                yield QueueLink(q)
            finally:
                stop.set()
                thread.join()


@dataclass(frozen=True)
class QueueLink:
    """Link to a :class:`Stage` in another process (picklable: holds a manager queue proxy)."""

    queue: Any

    def units(self, amount: float) -> None:
        self.queue.put(("units", float(amount)))

    def log(self, text: str) -> None:
        self.queue.put(("log", str(text)))


def frames(samples: int, every: int) -> int:
    """Frames of a video taking one every ``every``-th of ``samples`` samples (and the last)."""
    return int(math.ceil(samples / every)) + (1 if (samples - 1) % every else 0)

"""Goal-babbling trials on a plant (Sec. III, IV-A, Table III): the protocol behind `bha babble`.

Each trial: a fresh plant (seeded), X* and the held-out sets from the targets file (models/targets.json,
``TrialConfig.targets``; a grid overrides X*), goal babbling with Table II parameters (or a learner
alternative of learning/README.md), an evaluation on the K = 120 targets every ``eval_every`` samples,
at ``eval_at`` and at the end; at the end the held-out sets (``heldout`` points each of inside and
outside) and the Cartesian feedback protocol of Sec. IV-C on X* and on the held-out sets. The learner
is saved as npz. Results folder: config.json, grid.json, results.json, table.txt, report.md,
trial_<i>_seed<S>.npz (learner), trial_<i>_seed<S>_curves.npz (raw arrays), curves.png (Fig. 5),
histograms.png (Fig. 7/9), samples.png (Fig. 6); trial_<i>_seed<S>_result.{json,npz} (the trial's
complete result, read back on resume). Every write is atomic (bha.io).

Trials run in parallel processes; trial i always uses seed + i, so the numbers do not depend on the
number of workers. While a trial runs, a checkpoint is written at every evaluation (learner,
exploration, perturbation and their rng streams, the plant's state, the partial curves;
bha.experiments.engine.checkpoint); resuming loads finished trials and continues unfinished ones
from their last checkpoint to exactly the numbers of an uninterrupted run.

Library use: ``run_trial(TrialConfig(plant="twin", samples=3000, trials=1))``; all trials with their
results folder: :func:`run_experiment`.
"""

from __future__ import annotations

import io
import json
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Callable

import numpy as np
from numpy.typing import NDArray

from bha.experiments.babble_results import (
    _RESULT_ARRAYS, TrialResult, error_stats, feedback_summary, heldout_errors, result_from_state, result_state, summarise, table,
)
from bha.experiments.engine.results import OMIT_DEFAULT
from bha.experiments.engine.runner import Trial, one_blas_thread
from bha.io import atomic_savez, atomic_write_bytes, atomic_write_json, atomic_write_text
from bha.learning.evaluation import Reached, evaluate
from bha.learning.feedback import FeedbackConfig
from bha.learning.goal_babbling import BabblingConfig, GoalBabbler
from bha.learning.metrics import performance
from bha.learning.plant import Plant
from bha.learning.targets import TargetSet, load_targets
from bha.learning.workspace import GridSpec, grid_layer, psi, target_grid

PlantFactory = Callable[[int], Plant]


@dataclass(frozen=True)
class TrialConfig:
    """One goal-babbling experiment (all trials share it; trial i uses seed + i)."""

    plant: str = "cc"  # plant name for bha.twin.plants.make_plant
    samples: int = 90_000  # T, Sec. IV-A
    eval_every: int = 9_000  # evaluation interval, Sec. IV-A
    eval_at: tuple[int, ...] = ()  # further evaluations at these sample counts (beyond the paper; e.g. 30 000, issue 10)
    seed: int = 0  # seed of the first trial
    trials: int = 3  # Sec. IV-A: three independent trials
    feedback: bool = True  # run the Sec. IV-C protocol on the final learner
    targets: str = ""  # targets file (bha.learning.targets; "" = the packaged models/targets.json, resolved in run_experiment)
    heldout: int = 1000  # points of each held-out set of the targets file evaluated (inside, outside; 0 = none)
    settle_s: float = 20.0  # [s] evaluation hold time, Sec. IV-A
    record_every: int = 10  # keep every 10th x_t (Fig. 6)
    sample_rate_hz: float = 5.0  # [Hz] learner's sampling rate, plant sample_period = 1 / rate (5 Hz, Sec. IV-A)
    babbling: BabblingConfig = field(default_factory=BabblingConfig)
    feedback_config: FeedbackConfig = field(default_factory=FeedbackConfig)
    # extra feedback gains measured side by side with feedback_config.alpha (reported under
    # "feedback_by_alpha"); the paper's 0.02 is tuned for a slow plant, see bha.learning.feedback
    feedback_alphas: tuple[float, ...] = ()
    # the twin's model as (field path, value) pairs on bha.twin.twin_params.ModelConfig, e.g.
    # (("stiffness_scale", 2.0),): what `--set twin.stiffness_scale=2` records (plant "twin" only)
    twin: tuple[tuple[str, Any], ...] = ()
    # the twin's parameter file (bha-twin-params-v1, `--twin-params`; "" = the packaged models/twin_params.json);
    # ``twin`` is applied on top of it, and run_inputs records its SHA-256 so a resume refuses a changed file
    twin_params: str = field(default="", metadata=OMIT_DEFAULT)

    def __post_init__(self) -> None:
        from bha.experiments.engine.limits import COUNT_MAX, EVALUATIONS_MAX, HOLD_MAX_S, RATE_HZ, RUNS_MAX, check_int, check_real

        for name, lo, hi in (("samples", 1, COUNT_MAX), ("eval_every", 1, COUNT_MAX), ("trials", 1, RUNS_MAX), ("heldout", 0, COUNT_MAX),
                             ("record_every", 0, COUNT_MAX), ("seed", 0, 2**32 - 1)):
            object.__setattr__(self, name, check_int(name, getattr(self, name), lo, hi))
        if any(isinstance(t, bool) or not isinstance(t, (int, float, np.integer)) or int(t) != t or not 1 <= t <= self.samples
               for t in self.eval_at):
            raise ValueError(f"eval_at: need sample counts in 1..samples ({self.samples}), got {list(self.eval_at)}")
        object.__setattr__(self, "eval_at", tuple(sorted({int(t) for t in self.eval_at})))
        if self.samples // self.eval_every + len(self.eval_at) > EVALUATIONS_MAX:
            raise ValueError(f"eval_every: {self.eval_every} gives more than {EVALUATIONS_MAX} evaluations of {self.samples} samples")
        check_real("settle_s", self.settle_s, 0.0, HOLD_MAX_S, unit="s")
        check_real("sample_rate_hz", self.sample_rate_hz, *RATE_HZ, unit="Hz")
        if self.twin and self.plant != "twin":
            raise ValueError("twin: model settings only with plant 'twin'")
        if self.twin_params and self.plant != "twin":
            raise ValueError("twin_params: a parameter file only with plant 'twin'")
        object.__setattr__(self, "twin", tuple((str(k), v) for k, v in self.twin))
        if any(isinstance(a, bool) or not isinstance(a, (int, float)) for a in self.feedback_alphas):
            raise ValueError(f"feedback_alphas: need numbers, got {list(self.feedback_alphas)}")
        for a in self.feedback_alphas:  # each a gain of the feedback protocol, checked as its own
            replace(self.feedback_config, alpha=float(a))

    @property
    def sample_period(self) -> float:
        """[s] time per sample, 1 / sample_rate_hz."""
        return 1.0 / float(self.sample_rate_hz)

    @classmethod
    def paper(cls, **overrides: Any) -> "TrialConfig":
        """Sec. IV-A: 3 trials of T = 90 000 samples, evaluated every 9000, Table II learner, feedback."""
        return cls(**overrides)

    @classmethod
    def quick(cls, **overrides: Any) -> "TrialConfig":
        """A short run for tests: 1 trial of 3000 samples, evaluated every 1000, 100 held-out points."""
        return cls(**{**dict(samples=3000, eval_every=1000, trials=1, heldout=100), **overrides})

    def model_config(self) -> Any:
        """The twin's ModelConfig: :attr:`twin_params`' values, then :attr:`twin` (None when there is nothing
        to apply). Read here, once: workers get the values, not the path, so all trials run the same twin."""
        if not self.twin and not self.twin_params:
            return None
        from bha.twin.twin_params import ModelConfig, load_params

        base = ModelConfig(params=load_params(self.twin_params)) if self.twin_params else ModelConfig()
        return base.with_settings(self.twin)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class PlantByName:
    """Picklable factory seed -> fresh plant through bha.twin.plants.make_plant (for worker processes).

    Args:
        name: plant name ("cc" or "twin").
        kwargs: keyword arguments of the plant's constructor as (name, value) pairs.
    """

    name: str
    kwargs: tuple[tuple[str, Any], ...] = ()

    def __call__(self, seed: int) -> Plant:
        from bha.twin.plants import make_plant

        return make_plant(self.name, seed=seed, **dict(self.kwargs))


def default_plant_factory(name: str, **kwargs: Any) -> PlantFactory:
    """Factory seed -> fresh plant through bha.twin.plants.make_plant (picklable)."""
    from bha.twin.plants import PLANTS

    if name not in PLANTS:
        raise ValueError(f"plant: unknown plant {name!r}; choose one of {', '.join(PLANTS)}")
    return PlantByName(name, tuple(sorted(kwargs.items())))


def plant_factory_for(trial: "TrialConfig", /, **kwargs: Any) -> PlantFactory:
    """The factory of ``trial.plant`` at ``trial.sample_rate_hz`` (sample_period = 1 / rate), the twin
    with ``trial.twin`` applied to its model; ``kwargs`` go to the plant's constructor as well."""
    model = trial.model_config()
    if model is not None:
        kwargs.setdefault("config", model)
    return default_plant_factory(trial.plant, sample_period=trial.sample_period, **kwargs)


def targets_file(config: TrialConfig) -> Path:
    """The targets file of ``config``: ``config.targets`` or the packaged models/targets.json."""
    from bha.experiments.targets import targets_path

    return Path(config.targets) if config.targets else targets_path()


def target_set(config: TrialConfig) -> TargetSet:
    """The target set X* and held-out sets of ``config`` (bha.learning.targets; ValueError naming the file)."""
    return load_targets(targets_file(config))


def default_grid(config: TrialConfig, factory: PlantFactory | None = None) -> GridSpec:
    """The grid of every experiment: the one in the targets file (``--targets``, default the packaged
    models/targets.json built by ``bha targets build``); ``--grid FILE`` overrides."""
    return target_set(config).grid


def trial_stem(config: TrialConfig, index: int) -> str:
    """File stem of trial ``index``: ``trial_<i>_seed<S>``."""
    return f"trial_{index}_seed{config.seed + index}"


def _config_json(config: TrialConfig) -> Any:
    """The config as config.json stores it (plain JSON types)."""
    from bha.experiments.engine.results import to_jsonable

    return json.loads(json.dumps(to_jsonable(config)))


class BabbleTrial(Trial):
    """The runner's hooks of one babble trial: a stationary plant, evaluations on the K targets
    recorded into a :class:`TrialResult` (the checkpointed records)."""

    def __init__(self, config: TrialConfig, plant_factory: PlantFactory, seed: int, X: NDArray[np.float64],
                 central: NDArray[np.bool_], say: Callable[[str], None]) -> None:
        self.config, self.factory, self.seed, self.X, self.central, self.say = config, plant_factory, seed, X, central, say
        self.samples = config.samples
        self.points = {0, *range(config.eval_every, config.samples, config.eval_every), *config.eval_at, config.samples}
        self.res = TrialResult(seed, [], [], [], [], [], [], [], [], [])

    def learner(self) -> GoalBabbler:
        c = self.config
        return GoalBabbler(self.factory(self.seed), psi(self.X), c.babbling, seed=self.seed, record_every=c.record_every)

    def evaluate(self, t: int, branches: dict[str, GoalBabbler]) -> None:
        b, res = branches["on"], self.res
        r: Reached = evaluate(b.estimate, b.plant, self.X, seconds=self.config.settle_s)
        pf = performance(r.x_star, r.x, r.q_star, r.q, self.central)
        for name, v in (("samples", int(t)), ("mean", pf.mean), ("median", pf.median), ("max", pf.max), ("angular", pf.angular),
                        ("radial", pf.radial), ("failure_corr", pf.failure_corr), ("prototypes", int(b.llm.size)), ("errors", pf.errors)):
            getattr(res, name).append(v)
        self.say(f"t={t}: mean {pf.mean * 100:.2f} cm, median {pf.median * 100:.2f} cm, K={b.llm.size}")

    def state(self) -> dict[str, Any]:
        return result_state(self.res)

    def load_state(self, state: dict[str, Any]) -> None:
        self.res = result_from_state(state)


@one_blas_thread
def babble_trial(
    config: TrialConfig,
    plant_factory: PlantFactory,
    index: int = 0,
    grid: GridSpec | None = None,
    out: Path | None = None,
    progress: Callable[[str], None] | None = None,
    resume: bool = False,
    bar: bool = False,
) -> TrialResult:
    """One trial with seed ``config.seed + index`` (bha.experiments.engine.runner); saves the learner and results under ``out`` if given.

    With ``out`` and a plant offering ``get_state``/``set_state``, a checkpoint (learner, exploration,
    perturbation, plant, partial curves; see bha.experiments.engine.checkpoint) is written at the end of every
    evaluation. ``resume=True`` returns the saved result of a finished trial, or continues an unfinished
    one from its last checkpoint to exactly the numbers of an uninterrupted run; without a checkpoint it
    starts afresh. ``progress`` receives one line per evaluation; ``bar`` shows a tqdm bar on a terminal
    (and prints the lines when there is none).
    """
    from bha.experiments.engine.runner import Checkpoint, TrialProgress, load_result, run_trial, save_result

    seed = config.seed + index
    stem = trial_stem(config, index)
    t0 = time.perf_counter()
    if resume and out is None:
        raise ValueError("resume: needs the results folder (out) of the run to resume")
    meta = {"config": _config_json(config)}
    checkpoint = None
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        if resume and (st := load_result(out, stem, meta)) is not None:
            return result_from_state(st)
        checkpoint = Checkpoint(out, stem, {**meta, "index": index, "seed": seed})
        if not resume:
            (out / f"{stem}_result.json").unlink(missing_ok=True)
            checkpoint.remove()
    ts = target_set(config)
    if grid is None:
        grid = ts.grid
    held = {name: pts[: config.heldout] for name, pts in (("inside", ts.inside), ("outside", ts.outside))} if config.heldout > 0 else {}
    X = target_grid(grid)
    central = grid_layer(grid) == 1
    batch = bool(config.plant == "cc")  # the CC plant is stateless: feedback may run all targets at once
    show = TrialProgress(index, seed, config.samples, bar) if bar else None

    def say(text: str) -> None:
        msg = f"trial {index} seed {seed} {text}"
        if progress is not None:
            progress(msg)
        if show is not None:
            show.message(msg)

    trial = BabbleTrial(config, plant_factory, seed, X, central, say)
    try:
        branches, earlier_s = run_trial(trial, checkpoint, resume, progress=show.samples if show is not None else None, progress_every=500 if show is not None else 0)
    finally:
        if show is not None:
            show.close()
    babbler, res = branches["on"], trial.res
    plant = babbler.plant
    deployed = babbler.estimate  # built once: averaging and range-aware deployment copy and index the samples
    res.saturated_fraction = babbler.stats.saturated / max(1, babbler.stats.samples)
    for name, xs in held.items():  # held-out sets of the targets file (bha.learning.targets), feedforward
        res.heldout.update(error_stats(name, heldout_errors(evaluate(deployed, plant, xs, seconds=config.settle_s))))
    if config.feedback:
        res.feedback = feedback_summary(deployed, plant, X, central, config.feedback_config, batch, held)
        for a in config.feedback_alphas:
            s = feedback_summary(deployed, plant, X, central, replace(config.feedback_config, alpha=float(a)), batch)
            s.pop("errors_m")
            res.feedback_by_alpha[f"{a:g}"] = s
    if isinstance(getattr(deployed, "stats", None), dict):  # a range-aware map: its corrections and fallbacks
        res.range_aware = dict(deployed.stats)
    if babbler.stats.history_x:
        res.history_x = np.array(babbler.stats.history_x)
    res.wall_s = earlier_s + time.perf_counter() - t0
    if out is not None:
        save_trial_files(out, stem, babbler, deployed, grid, res, X)
        save_result(out, stem, meta, result_state(res))
        if checkpoint is not None:
            checkpoint.remove()
    return res


def run_trial(config: TrialConfig = TrialConfig(trials=1), index: int = 0, out: Path | None = None,
              progress: Callable[[str], None] | None = None) -> TrialResult:
    """One goal-babbling trial of ``config`` on its plant (seed ``config.seed + index``), evaluated on the
    targets file's X* and held-out sets: the library form of ``bha babble`` for a single trial."""
    factory = plant_factory_for(config)
    return babble_trial(config, factory, index, grid=default_grid(config, factory), out=out, progress=progress)


def save_trial_files(out: Path, stem: str, babbler: GoalBabbler, deployed: Any, grid: GridSpec, res: TrialResult,
                     X: NDArray[np.float64]) -> None:
    """The trial's deployed learner (``stem``.npz, sets ``res.learner_path``) and raw curves (``stem``_curves.npz)."""
    path = out / f"{stem}.npz"
    buf = io.BytesIO()
    deployed.save(buf, grid_radii=np.array(grid.radii), grid_polar=np.array(grid.polar), psi_home=babbler.psi_home,
                     q_home=babbler.q_home, samples=np.array(babbler.t), seed=np.array(res.seed))
    atomic_write_bytes(path, buf.getvalue())
    res.learner_path = str(path)
    curves = {name: np.array(getattr(res, name)) for name in _RESULT_ARRAYS}
    atomic_savez(out / f"{stem}_curves.npz", **curves, errors=np.array(res.errors), targets=X,
                 history_x=res.history_x if res.history_x is not None else np.zeros((0, 3)))


def _picklable(*objs: Any) -> bool:
    """Whether ``objs`` can be sent to a worker process (spawn pickles the task)."""
    import pickle

    try:
        pickle.dumps(objs)
    except (pickle.PicklingError, AttributeError, TypeError):
        return False
    return True


def run_experiment(
    config: TrialConfig,
    plant_factory: PlantFactory | None = None,
    out: Path | None = None,
    grid: GridSpec | None = None,
    progress: Callable[[str], None] | None = None,
    workers: int | None = None,
    resume: bool = False,
    bar: bool = False,
) -> tuple[list[TrialResult], GridSpec]:
    """All trials of ``config``, in parallel processes; writes the results folder when ``out`` is given.

    Args:
        plant_factory: seed -> plant; default ``plant_factory_for(config)`` (``config.plant`` at
            ``config.sample_rate_hz``).
        workers: processes (default: the number of cores, at most one per trial). Trial i always uses
            seed ``config.seed + i``, so the numbers do not depend on ``workers``. The factory and
            ``progress`` are sent to the workers: with ``workers=None`` and an unpicklable one (a
            lambda) the trials run in this process; an explicit ``workers > 1`` then raises ValueError.
        resume: continue the run in ``out``: finished trials are loaded from their saved results,
            unfinished ones continue from their last checkpoint (see :func:`babble_trial`). The folder's
            config.json must match ``config``; its grid.json is reused.
        bar: a tqdm progress bar per trial when stderr is a terminal, else one line per evaluation.
    """
    from bha.experiments.engine.run_folder import check_resume, run_lock, write_run_config

    config = with_targets(config)  # config.json names the targets file used
    if workers is not None and (int(workers) != workers or workers < 1):
        raise ValueError(f"workers: need an integer >= 1, got {workers!r}")
    if resume and out is None:
        raise ValueError("resume: needs the results folder (out) of the run to resume")
    if out is None:
        return _run_trials(config, plant_factory, None, grid, progress, workers, False, bar)
    with run_lock(out):  # one writer per run folder, its workers included
        inputs = run_inputs(config)
        if resume and (Path(out) / "config.json").is_file():
            check_resume(out, _config_json(config), inputs)
            if grid is None and (Path(out) / "grid.json").is_file():
                grid = GridSpec.from_dict(json.loads((Path(out) / "grid.json").read_text()))
        write_run_config(out, _config_json(config), "babble", inputs)
        return _run_trials(config, plant_factory, Path(out), grid, progress, workers, resume, bar)


def with_targets(config: TrialConfig) -> TrialConfig:
    """``config`` naming its targets file (the packaged one when none is given)."""
    return config if config.targets else replace(config, targets=str(targets_file(config)))


def resume_config_json(config: TrialConfig) -> Any:
    """What a run folder's config.json holds of ``config`` (and a resume must match)."""
    return _config_json(with_targets(config))


def run_inputs(config: TrialConfig) -> dict[str, Path | None]:
    """The files a run reads, whose content config.json records and a resume checks: the targets file,
    the packaged actuation ranges (the CC plant's Q; the twin's reach checks) and a ``--twin-params`` file."""
    from bha.twin.ranges import ranges_path

    return {"targets": targets_file(config), "ranges": ranges_path(), "twin_params": Path(config.twin_params) if config.twin_params else None}


def _run_trials(config: TrialConfig, plant_factory: PlantFactory | None, out: Path | None, grid: GridSpec | None,
                progress: Callable[[str], None] | None, workers: int | None, resume: bool, bar: bool) -> tuple[list[TrialResult], GridSpec]:
    from bha.experiments.engine.parallel import default_workers, run_parallel

    ts = target_set(config)
    factory = plant_factory or plant_factory_for(config)
    if grid is None:
        grid = ts.grid
    if resume and out is not None:  # a checkpoint that cannot be read is refused before the reach survey's work
        from bha.experiments.engine.checkpoint import load_checkpoint

        for i in range(config.trials):
            load_checkpoint(out, trial_stem(config, i))
    reach = reachability(target_grid(grid), seed=config.seed, checked=ts if np.allclose(target_grid(grid), ts.targets, atol=1e-8) else None)
    if reach["count"]:
        import sys

        print(f"warning: {reach['count']} of {len(target_grid(grid))} targets are farther than {reach['threshold_m']} m from the "
              f"plant's surveyed reach (unreachable_targets in results.json)", file=sys.stderr)
    if out is not None:
        atomic_write_json(out / "grid.json", grid.to_dict())
    tasks = [(config, factory, i, grid, out, progress, resume, bar) for i in range(config.trials)]
    if workers is None:
        workers = default_workers() if _picklable(factory, progress) else 1
    elif workers > 1 and config.trials > 1 and not _picklable(factory, progress):
        raise ValueError("workers: the plant factory or progress callback cannot be sent to worker processes; use workers=1")
    results = run_parallel(babble_trial, tasks, workers=min(int(workers), max(1, config.trials)))
    if out is not None:
        doc = {"trials": [r.to_json() for r in results], "summary": summarise(results), "unreachable_targets": reach}
        atomic_write_json(out / "results.json", doc)
        atomic_write_text(out / "table.txt", table(results) + "\n")
        from bha.experiments.babble_plots import plot_run
        from bha.experiments.babble_report import report_md
        from bha.experiments.report_html import write_reports

        figures = plot_run(results, config, target_grid(grid), out)
        write_reports(out, report_md(out, table(results), [Path(f).name for f in figures]))
    return results, grid


def reachability(targets: NDArray[np.float64], seed: int = 0, n: int = 1_000_000, threshold: float = 0.005,
                 checked: TargetSet | None = None) -> dict[str, Any]:
    """The ``unreachable_targets`` entry of results.json: targets (N, 3) [m] farther than ``threshold``
    from every position of a CC survey of the packaged ranges (n postures plus a local survey around
    each target, as ``bha targets build`` does). Count 0 when all are reachable; never silent.

    ``checked``: a target set whose file records its nearest-survey distances (``bha targets build``)
    against the same ranges as the packaged ones: its record is used instead of a new survey.
    """
    from bha.experiments.targets import nearest_distance, refine, survey

    if checked is not None:
        rec = checked.meta.get("reach", {}).get("targets_nearest_survey_m", {})
        same = checked.meta.get("survey", {}).get("ranges_source") == _packaged_ranges_source()
        if same and "max" in rec and rec["max"] <= threshold:
            return {"count": 0, "indices": [], "threshold_m": threshold, "max_distance_m": float(rec["max"]),
                    "survey": f"recorded in {checked.source} ({checked.meta['survey']['postures_with_local_surveys']} postures)"}
    rng = np.random.default_rng(seed)
    q, x = survey("cc", n, rng)
    rq, rx = refine(targets, q, x, rng)
    d = nearest_distance(targets, np.concatenate([x, rx]))
    bad = np.flatnonzero(d > threshold)
    return {"count": int(bad.size), "indices": bad.tolist(), "threshold_m": threshold, "max_distance_m": float(d.max()),
            "survey": f"{n} CC postures + {len(rx)} local (bha.experiments.babble.reachability)"}


def _packaged_ranges_source() -> str:
    from bha.twin.ranges import ActuationRanges

    return ActuationRanges.load().source



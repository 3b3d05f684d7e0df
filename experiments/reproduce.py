"""`bha reproduce NAME|all`: the paper's experiments of Sec. II-V on the CC plant and on the twin.

Names:

- ``sec2`` (aliases ``fig3``, ``table1``): Fig. 3 effector spread, repeatability D, Table I "before"
  (segment 3) and settling, through the plant validations (``bha validate``) where they exist;
- ``sec4`` (aliases ``fig5``, ``fig6``, ``fig7``, ``table3``, ``fig9``): one ``run_experiment`` per plant
  (3 trials x 90 000 samples, evaluation every 9 000, feedback at the end), then Fig. 5 a-c, Fig. 6,
  Fig. 7, Table III and Fig. 9;
- ``main``: the README's main job, one twin trial of 20 000 samples, evaluation every 5 000, feedback,
  a babbling, a grid and a feedback video (``bha main`` runs the same);
- ``fig10a``, ``fig10b``, ``fig11``, ``table1-drift``: Sec. V and II-C (bha.experiments.nonstationary.run_named);
- ``all``: sec2, sec4 and the Sec. V names.

Each run writes ``<out>/<name>/<run-id>/`` (``<run-id>``: ``--run-id``, default a time stamp): for sec2,
sec4 and main config.json, arrays (.npz), metrics.json, plots (.png), videos (.mp4, twin only; skipped
with the reason when no OpenGL backend works) and report.md (bha.experiments.reproduce_report): the
paper beside every plant that was run and the paper targets marked met / missed, with whether they
apply to the run's sample budget. The per-plant ``run_experiment`` folders (learners, curves,
checkpoints, babble's own plots) are kept in ``<plant>/`` inside the run folder. An existing run
folder is refused unless ``--overwrite`` (delete it first) or ``--resume`` (continue its trials from
their checkpoints; the rest is redone) is given.

The grid video is filmed during the re-evaluation of the final learner (the 3-D figures need that
evaluation anyway, so the video costs only its frames), and both camera views come from one scene
in one pass. Progress: one bar over the whole run (bha.experiments.engine.progress).

Reproduce the full Sec. IV:   bha reproduce sec4 --plants cc,twin --trials 3 --samples 90000

Measured on the 2-core development machine: sec2 32 s (both plants, --no-video, load ~1.5); sec4
17 min (trials in parallel; 20 min in one process, identical numbers; measured before the twin's
speed-up); quick modes 5-20 s; main: README.
"""

from __future__ import annotations

import datetime as _dt
import math
import os
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bha.experiments.engine.progress import (
    COSTS, FRAME_S, MeteredFactory, MeteredPlant, RunProgress, Stage, reevaluation_work, scaled, trial_work,
)
from bha.experiments.reproduce_report import report_sec2, report_sec4, targets_table
from bha.experiments.engine.results import RunFolder, check_run_id

EXPERIMENTS = ("sec2", "sec4", "main")
ALIASES = {"fig3": "sec2", "table1": "sec2", "fig5": "sec4", "fig6": "sec4", "fig7": "sec4", "table3": "sec4", "fig9": "sec4"}
NONSTATIONARY = ("fig10a", "fig10b", "fig11", "table1-drift")  # Sec. V and II-C: bha.experiments.nonstationary
NAMES = ("sec2", "fig3", "table1", "sec4", "fig5", "fig6", "fig7", "table3", "fig9", "main", *NONSTATIONARY, "all")
PLANT_NAMES = ("cc", "twin")
SEC2_VALIDATIONS = ("fig3", "repeatability", "table1", "settling")
# [s] wall time of each Sec. II validation, (quick, full): `bha reproduce sec2 [--quick] --no-video`, 2 cores, load ~1.5
SEC2_S = {("cc", "fig3"): (0.5, 0.5), ("twin", "fig3"): (2.1, 10.1), ("twin", "repeatability"): (1.4, 19.4),
          ("twin", "table1"): (1.0, 1.0), ("twin", "settling"): (0.4, 0.8)}


@dataclass(frozen=True)
class ReproduceConfig:
    """One reproduction run."""

    experiment: str = "sec4"  # sec2 | sec4 | main
    plants: tuple[str, ...] = ("cc", "twin")
    trials: int = 3  # Sec. IV-A: three independent trials
    samples: int = 90_000  # T, Sec. IV-A
    eval_every: int = 9_000  # Sec. IV-A
    seed: int = 0  # seed of the first trial (trial i: seed + i)
    quick: bool = False  # small sizes for tests; numbers are not comparable with the paper
    videos: bool = True  # render videos on the twin (needs an OpenGL backend)
    babble_video_samples: int = 1000  # samples in the babbling video (from scratch, same seed as trial 0)
    video_every: int = 2  # a video frame every n-th sample
    heldout: int = 500  # points of each held-out set of the targets file (inside, outside) per trial (0 = none)
    settle_s: float = 20.0  # [s] evaluation hold per target, Sec. IV-A (quick: 2 s)
    feedforward_s: float = 5.0  # [s] feedback protocol: feedforward hold, Sec. IV-C (quick: 1 s)
    feedback_s: float = 15.0  # [s] feedback protocol: loop duration, Sec. IV-C (quick: 1 s)
    feedback_alphas: tuple[float, ...] = ()  # extra feedback gains measured beside the paper's 0.02
    root: Path = Path("results")
    run_id: str | None = None  # None: a time stamp
    requested: str = ""  # the name given on the command line (alias), for the record

    def __post_init__(self) -> None:
        if self.experiment not in EXPERIMENTS:
            raise ValueError(f"experiment: unknown {self.experiment!r}; choose one of {', '.join(EXPERIMENTS)}")
        if not self.plants or any(p not in PLANT_NAMES for p in self.plants) or len(set(self.plants)) != len(self.plants):
            raise ValueError(f"plants: need distinct names from {', '.join(PLANT_NAMES)}, got {self.plants!r}")
        for name in ("trials", "samples", "eval_every", "video_every"):
            v = getattr(self, name)
            if not isinstance(v, (int, np.integer)) or v < 1:
                raise ValueError(f"{name}: need an integer >= 1, got {v!r}")
        for name in ("settle_s", "feedforward_s", "feedback_s"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
                raise ValueError(f"{name}: need a finite duration > 0 s, got {v!r}")
        if any(not (np.isfinite(a) and a > 0) for a in self.feedback_alphas):
            raise ValueError(f"feedback_alphas: need finite gains > 0, got {self.feedback_alphas!r}")
        for name in ("heldout", "babble_video_samples"):
            v = getattr(self, name)
            if not isinstance(v, (int, np.integer)) or v < 0:
                raise ValueError(f"{name}: need an integer >= 0, got {v!r}")
        if self.run_id is not None:
            check_run_id(self.run_id)  # a plain name: the run folder stays under root/experiment


def preset(name: str, quick: bool = False, **overrides: Any) -> ReproduceConfig:
    """The default configuration of experiment or alias ``name`` (``quick``: test sizes)."""
    exp = ALIASES.get(name, name)
    if exp not in EXPERIMENTS:
        raise ValueError(f"name: unknown experiment {name!r}; choose one of {', '.join(n for n in NAMES if n not in NONSTATIONARY)}")
    base: dict[str, Any] = dict(experiment=exp, requested=name, quick=quick)
    if exp == "main":
        # 100 held-out points per set: their feedback runs target by target on the twin (2 x 500 took 2 min)
        base.update(plants=("twin",), trials=1, samples=20_000, eval_every=5_000, babble_video_samples=1000, heldout=100)
    if quick:
        base.update(trials=1, samples=600, eval_every=600, heldout=20, babble_video_samples=12, video_every=4,
                    settle_s=2.0, feedforward_s=1.0, feedback_s=1.0)
    base.update({k: v for k, v in overrides.items() if v is not None})
    return ReproduceConfig(**base)


def run_folder(config: ReproduceConfig) -> Path:
    """``root/<experiment>/<run-id>`` (the run id must be set)."""
    if config.run_id is None:
        raise ValueError("run_id: not set (reproduce() stamps it)")
    return Path(config.root) / config.experiment / config.run_id


def stamp() -> str:
    """The default run id: the local time to the second."""
    return _dt.datetime.now().strftime("%Y%m%d-%H%M%S")


# ---- the work plan (progress) ------------------------------------------------------------------------------
def _parallel(trials: int) -> int:
    from bha.experiments.engine.parallel import default_workers

    return max(1, min(default_workers(), trials))


def plan(config: ReproduceConfig) -> list[tuple[str, float]]:
    """The stages of a run with their estimated wall time [s] (bha.experiments.engine.progress)."""
    from bha.experiments.render import expected_frames

    stages: list[tuple[str, float]] = []
    if config.experiment == "sec2":
        for (p, name), seconds in SEC2_S.items():
            if p in config.plants:
                stages.append((f"{p} {name}", seconds[0 if config.quick else 1]))
        if "twin" in config.plants and config.videos:
            stages.append(("video posture", FRAME_S * expected_frames(_render_config(config, "posture", **_posture_kw(config)))))
        return stages
    for p in config.plants:
        tc = _trial_config(config, p)
        rounds = math.ceil(tc.trials / _parallel(tc.trials))
        stages.append((_trial_stage(tc), rounds * trial_work(tc, COSTS[p], batch=p == "cc")))
        film = FRAME_S * (120 + 1) if p == "twin" and config.videos else 0.0  # a frame per grid target, then the grid
        stages.append((_reevaluation_stage(p, config), reevaluation_work(tc, COSTS[p], batch=p == "cc") + film))
    stages.append(("figures", 3.0))  # [s] plot_sec4: 2.6 s of CPU (5.2 s wall at load 8.5, 2 cores; main job, 2026-12-18)
    if "twin" in config.plants and config.videos:
        for kind, kw in _video_kinds(config).items():
            stages.append((f"video {kind}", FRAME_S * expected_frames(_render_config(config, kind, **kw))))
    return stages


def _trial_stage(tc: Any) -> str:
    return f"{tc.plant}: {tc.trials} trial(s) x {tc.samples} samples"


def _reevaluation_stage(plant: str, config: ReproduceConfig) -> str:
    return f"{plant}: re-evaluation" + (" + grid video" if plant == "twin" and config.videos else "")


# ---- videos (twin only) --------------------------------------------------------------------------------
_GL_STATUS: list[tuple[bool, str]] = []  # the first probe's outcome, kept for the process


def gl_status() -> tuple[bool, str]:
    """(available, backend or reason). Must first run before mujoco is imported, unless MUJOCO_GL is set."""
    from bha.twin.rendering import select_gl_backend

    if not _GL_STATUS or (not _GL_STATUS[0][0] and os.environ.get("MUJOCO_GL")):
        try:
            _GL_STATUS[:] = [(True, select_gl_backend())]
        except RuntimeError as exc:
            _GL_STATUS[:] = [(False, str(exc))]
    return _GL_STATUS[0]


def video_status(config: ReproduceConfig) -> tuple[bool, str]:
    """(render videos?, the GL backend or why not)."""
    return gl_status() if config.videos else (False, "videos off (--no-video)")


def _render_config(config: ReproduceConfig, kind: str, **kw: Any):  # noqa: ANN202 - RenderConfig
    from bha.experiments.render import RenderConfig

    return RenderConfig.quick(kind, **kw) if config.quick else RenderConfig(kind=kind, **kw)


def _posture_kw(config: ReproduceConfig) -> dict[str, Any]:
    return dict(seed=config.seed, every=1 if config.quick else 2)


def _video_kinds(config: ReproduceConfig, learner: Path | None = None) -> dict[str, dict[str, Any]]:
    """The sec4/main videos besides the grid (filmed in the re-evaluation): kind -> RenderConfig fields."""
    return {
        "babble": dict(seed=config.seed, samples=config.babble_video_samples or 1, every=config.video_every),
        "feedback": dict(seed=config.seed, learner=learner, every=config.video_every),
    }


def _render(config: ReproduceConfig, folder: Path, kind: str, progress: RunProgress, **kw: Any) -> dict[str, Any]:
    """Render one video in its own progress stage."""
    from bha.experiments.render import render

    with progress.stage(f"video {kind}") as stage:
        t0 = time.perf_counter()
        info = render(_render_config(config, kind, **kw), folder, on_frame=lambda: stage.units(FRAME_S))
        info["wall_s"] = time.perf_counter() - t0
        stage.log(f"video {kind}: {info['frames']} frames in {info['wall_s']:.1f} s -> {info['video']}")
    return info


# ---- Sec. II -------------------------------------------------------------------------------------------
def run_sec2(config: ReproduceConfig, run: RunFolder, progress: RunProgress) -> dict[str, Any]:
    """Fig. 3, D, Table I (before) and settling via the plant validations that exist."""
    from bha.experiments.validate import validations

    metrics: dict[str, Any] = {}
    for plant in config.plants:
        table = validations(plant)
        metrics[plant] = {}
        for name in SEC2_VALIDATIONS:
            if name not in table:
                metrics[plant][name] = None
                continue
            with progress.stage(f"{plant} {name}") as stage:
                t0 = time.perf_counter()
                res = table[name](quick=config.quick, seed=config.seed, out=run.path / plant)
                res["wall_s"] = time.perf_counter() - t0
                metrics[plant][name] = res
                stage.log(f"{plant} {name}: {res['wall_s']:.1f} s")
    if "twin" in config.plants:
        ok, how = video_status(config)
        metrics["videos"] = {"gl_backend": how, "posture": _render(config, run.path, "posture", progress, **_posture_kw(config))} if ok else {"skipped": how}
    return metrics


# ---- Sec. IV -------------------------------------------------------------------------------------------
def _trial_config(config: ReproduceConfig, plant: str):  # noqa: ANN202
    from bha.experiments.babble import TrialConfig

    return TrialConfig(
        settle_s=config.settle_s,
        feedback_config=_feedback_config(config),
        plant=plant,
        samples=config.samples,
        eval_every=config.eval_every,
        seed=config.seed,
        trials=config.trials,
        feedback=True,
        heldout=config.heldout,
        feedback_alphas=tuple(float(a) for a in config.feedback_alphas),
    )


def _feedback_config(config: ReproduceConfig):  # noqa: ANN202
    from bha.learning.feedback import FeedbackConfig

    return FeedbackConfig(feedforward_s=config.feedforward_s, feedback_s=config.feedback_s)


def _reevaluate(plant_name: str, seed: int, learner_path: str, X: NDArray[np.float64], config: ReproduceConfig,
                stage: Stage, film: Path | None) -> tuple[dict[str, NDArray[np.float64]], dict[str, Any] | None]:
    """Final learner re-evaluated on a fresh plant: reached points without and with feedback (3-D figures).

    With ``film`` (a folder) the evaluation is filmed as it runs (grid.mp4, grid.png there); returns
    the reached points and the video's info (None without).
    """
    from bha.twin.plants import make_plant
    from bha.learning.evaluation import evaluate
    from bha.learning.feedback import run_feedback
    from bha.learning.llm import LocalLinearMap

    g = LocalLinearMap.load(learner_path)
    plant = MeteredPlant(make_plant(plant_name, seed=seed), stage, COSTS[plant_name])
    info = None
    if film is not None:
        from bha.experiments.render import film_evaluation

        t0 = time.perf_counter()
        r, info = film_evaluation(g, plant, X, _render_config(config, "grid", seed=config.seed), film, on_frame=lambda: stage.units(FRAME_S),
                                  who=f"paper's learner (LLM, Table II) after {config.samples} samples, first trial")
        info["wall_s"] = time.perf_counter() - t0
        stage.log(f"video grid: {info['frames']} frames, filmed during the re-evaluation -> {info['video']}")
    else:
        r = evaluate(g, plant, X, seconds=config.settle_s)
    plant.reset()
    fb = run_feedback(g, plant, X, _feedback_config(config), batch=plant_name == "cc")
    return {"x_ff": r.x, "x_fb": fb.reached.x}, info


def run_sec4(config: ReproduceConfig, run: RunFolder, progress: RunProgress, resume: bool = False) -> dict[str, Any]:
    """One run_experiment per plant, then everything the figures need (arrays saved in the run folder).

    ``resume``: each plant's trials continue from their checkpoints in ``<plant>/`` (babble --resume).
    """
    from bha.experiments.babble import plant_factory_for, run_experiment, summarise
    from bha.learning.workspace import grid_layer, target_grid

    metrics: dict[str, Any] = {"plants": {}}
    ok, how = video_status(config) if "twin" in config.plants else (False, "")
    for plant in config.plants:
        t0 = time.perf_counter()
        tc = _trial_config(config, plant)
        with progress.stage(_trial_stage(tc)) as stage:
            stage.log(f"[{plant}] {tc.trials} trial(s) x {tc.samples} samples")
            parallel = _parallel(tc.trials)
            cost = scaled(COSTS[plant], math.ceil(tc.trials / parallel) / tc.trials)  # wall time, not work, on the bar
            if not progress.enabled:
                results, grid = run_experiment(tc, out=run.path / plant, resume=resume)
            elif parallel > 1:
                with stage.remote() as link:  # trials in worker processes report through a queue
                    results, grid = run_experiment(tc, MeteredFactory(plant_factory_for(tc), link, cost), out=run.path / plant,
                                                   progress=link.log, resume=resume)
            else:
                results, grid = run_experiment(tc, MeteredFactory(plant_factory_for(tc), stage, cost), out=run.path / plant,
                                               progress=stage.log, workers=1, resume=resume)
        wall = time.perf_counter() - t0
        X = target_grid(grid)
        t1 = time.perf_counter()
        with progress.stage(_reevaluation_stage(plant, config)) as stage:
            film = run.path if plant == "twin" and ok else None
            re, grid_video = _reevaluate(plant, results[0].seed, results[0].learner_path, X, config, stage, film) if results[0].learner_path else ({}, None)
            stage.log(f"[{plant}] {len(results)} trial(s) in {wall:.1f} s; re-evaluation for the 3-D figures {time.perf_counter() - t1:.1f} s")
        trials = [r.to_json() for r in results]
        per_trial = [
            {
                "seed": r.seed,
                "ff_mean_m": r.mean[-1],
                "ff_median_m": r.median[-1],
                "ff_failure_corr": r.failure_corr[-1],
                "fb_mean_m": (r.feedback or {}).get("mean_m"),
                "fb_median_m": (r.feedback or {}).get("median_m"),
                "fb_failure_corr": (r.feedback or {}).get("failure_corr"),
                "fb_diverged": (r.feedback or {}).get("diverged"),
            }
            for r in results
        ]
        errors = np.array([np.array(r.errors) for r in results])  # (trials, evals, K)
        run.save_arrays(
            f"{plant}_arrays.npz",
            samples=np.array(results[0].samples),
            mean=np.array([r.mean for r in results]),
            median=np.array([r.median for r in results]),
            max=np.array([r.max for r in results]),
            angular=np.array([r.angular for r in results]),
            radial=np.array([r.radial for r in results]),
            failure_corr=np.array([r.failure_corr for r in results]),
            errors=errors,
            fb_errors=np.array([(r.feedback or {}).get("errors_m", []) for r in results], dtype=np.float64),
            targets=X,
            layer=grid_layer(grid),
            history_x=results[0].history_x if results[0].history_x is not None else np.zeros((0, 3)),
            reached_ff=re.get("x_ff", np.zeros((0, 3))),
            reached_fb=re.get("x_fb", np.zeros((0, 3))),
        )
        for t in trials:  # per-target lists are in the npz
            if t.get("feedback"):
                t["feedback"] = {k: v for k, v in t["feedback"].items() if k != "errors_m"}
        metrics["plants"][plant] = {
            "summary": summarise(results),
            "table3": per_trial,
            "trials": trials,
            "grid": grid.to_dict(),
            "wall_s": wall,
            "reevaluation": {
                "mean_m": float(np.linalg.norm(re["x_ff"] - X, axis=1).mean()) if re else None,
                "feedback_mean_m": float(np.linalg.norm(re["x_fb"] - X, axis=1).mean()) if re else None,
            },
        }
        if plant == "twin":
            metrics["videos"] = {"gl_backend": how, **({"grid": grid_video} if grid_video else {})} if ok else {"skipped": how}
    with progress.stage("figures"):
        from bha.experiments.reproduce_plots import plot_sec4

        plot_sec4(config, run)
    if ok:
        learner = Path(metrics["plants"]["twin"]["trials"][0]["learner"] or "")
        for kind, kw in _video_kinds(config, learner if learner.is_file() else None).items():
            if kind == "feedback" and kw["learner"] is None:
                continue  # nothing learned to show
            metrics["videos"][kind] = _render(config, run.path, kind, progress, **kw)
    return metrics


# ---- driver --------------------------------------------------------------------------------------------
def reproduce(config: ReproduceConfig, progress: RunProgress | None = None, resume: bool = False) -> dict[str, Any]:
    """Run one experiment into ``root/<experiment>/<run-id>/``; returns a summary with the report's path.

    ``progress``: the run's progress (default: plain lines); ``resume``: continue the trials of an
    interrupted run in that folder from their checkpoints.
    """
    if config.run_id is None:
        config = replace(config, run_id=stamp() + ("-quick" if config.quick else ""))
    from bha.experiments.engine.run_folder import run_lock

    progress = progress or RunProgress(plan(config), bar=False)
    with run_lock(run_folder(config)):  # one writer per run folder
        return _reproduce(config, RunFolder(run_folder(config)), progress, resume)


def _reproduce(config: ReproduceConfig, run: RunFolder, progress: RunProgress, resume: bool) -> dict[str, Any]:
    run.write_config(config, "reproduce")
    t0 = time.perf_counter()
    if config.experiment == "sec2":
        metrics = run_sec2(config, run, progress)
        metrics["wall_s"] = time.perf_counter() - t0
        text, head, rows = report_sec2(config, metrics, run.path)
    else:
        metrics = run_sec4(config, run, progress, resume)
        metrics["targets"] = targets_table(config, metrics)
        metrics["wall_s"] = time.perf_counter() - t0
        text, head, rows = report_sec4(config, metrics, run.path)
    metrics["header"], metrics["table"] = head, rows
    run.write_metrics(metrics)
    from bha.experiments.report_html import write_reports

    report = write_reports(run.path, text)
    return {"experiment": config.experiment, "requested": config.requested, "folder": str(run.path), "report": str(report),
            "wall_s": metrics["wall_s"], "header": head, "table": rows, "targets": metrics.get("targets")}


def names_for(name: str) -> list[str]:
    if name == "all":
        return ["sec2", "sec4", *NONSTATIONARY]
    return [name]



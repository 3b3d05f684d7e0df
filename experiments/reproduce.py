"""`bha reproduce NAME|all`: the paper's experiments of Sec. II-IV on the CC plant and on the twin.

Names:

- ``sec2`` (aliases ``fig3``, ``table1``): Fig. 3 effector spread, repeatability D, Table I "before"
  (segment 3) and settling, through the plant validations (``bha validate``) where they exist;
- ``sec4`` (aliases ``fig5``, ``fig6``, ``fig7``, ``table3``, ``fig9``): one ``run_experiment`` per plant
  (3 trials x 90 000 samples, evaluation every 9 000, feedback at the end), then Fig. 5 a-c, Fig. 6,
  Fig. 7, Table III and Fig. 9;
- ``main``: the README's main job, one twin trial of 20 000 samples, evaluation every 5 000, feedback,
  a babbling video and a grid video (``bha main`` runs the same);
- ``all``: sec2 and sec4.

Each run writes ``<out>/<experiment>/<run-id>/``: config.json, arrays (.npz), metrics.json, plots (.png),
videos (.mp4, twin only; skipped with a printed reason when no OpenGL backend works) and report.md with
a table *paper vs CC plant vs twin* and the issue's targets on the twin marked met / missed.
The per-plant ``run_experiment`` folders (learners, curves, babble's own plots) are kept in
``<plant>/`` inside the run folder.

Reproduce the full Sec. IV:   bha reproduce sec4 --plants cc,twin --trials 3 --samples 90000

Measured on the 2-core development machine (shared with other jobs): sec2 3.6 min, sec4 17 min
(trials in parallel; 20 min in one process, identical numbers), main 5.7 min, quick modes 5-20 s.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np
from numpy.typing import NDArray

from experiments.results import RunFolder, markdown_table, to_jsonable

# ---- the paper's numbers -----------------------------------------------------------------------------
PAPER_TABLE3 = {  # Table III, per trial
    "ff_mean_m": (0.0186, 0.0184, 0.0209),
    "ff_median_m": (0.0155, 0.0149, 0.0162),
    "ff_failure_corr": (0.832, 0.728, 0.845),
    "fb_mean_m": (0.0074, 0.0088, 0.0071),
    "fb_median_m": (0.0067, 0.0080, 0.0064),
    "fb_failure_corr": (-0.045, 0.101, 0.017),
}
PAPER_SEC2 = {
    "D_m": 0.0047,  # Sec. II-B
    "fig3_std_cm": (4.4, 4.4, 0.6),  # Sec. II-B, Fig. 3
    "settle_max_s": 20.0,  # Sec. II-A
}
PAPER_SEC4 = {"initial_mean_m": 0.30, "angular_first_eval_m": 0.02, "angular_final_m": 0.013}  # Sec. IV-A text
# Issue #5 targets on the twin: (metric key, comparison, threshold)
TARGETS: tuple[tuple[str, str, str, float], ...] = (
    ("final mean E^X", "ff_mean_m", "<=", 0.020),
    ("final median E^X", "ff_median_m", "<=", 0.015),
    ("feedback mean E^X", "fb_mean_m", "<=", 0.009),
    ("failure corr. C, feedforward", "ff_failure_corr", ">=", 0.6),
    ("failure corr. abs(C), feedback", "fb_failure_corr", "|<=|", 0.2),
)

EXPERIMENTS = ("sec2", "sec4", "main")
ALIASES = {"fig3": "sec2", "table1": "sec2", "fig5": "sec4", "fig6": "sec4", "fig7": "sec4", "table3": "sec4", "fig9": "sec4"}
PLANT_NAMES = ("cc", "twin")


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
    heldout: int = 500  # held-out random targets per trial (0 = none)
    grid_samples: int = 100_000  # random commands deriving the target grid (CC plant)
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
        for name in ("trials", "samples", "eval_every", "video_every", "grid_samples"):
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


def preset(name: str, quick: bool = False, **overrides: Any) -> ReproduceConfig:
    """The default configuration of experiment or alias ``name`` (``quick``: test sizes)."""
    exp = ALIASES.get(name, name)
    if exp not in EXPERIMENTS:
        raise ValueError(f"name: unknown experiment {name!r}; choose one of {', '.join((*EXPERIMENTS, *ALIASES, 'all'))}")
    base: dict[str, Any] = dict(experiment=exp, requested=name, quick=quick)
    if exp == "main":
        base.update(plants=("twin",), trials=1, samples=20_000, eval_every=5_000, babble_video_samples=1000)
    if quick:
        base.update(trials=1, samples=600, eval_every=600, heldout=20, grid_samples=20_000, babble_video_samples=12, video_every=4,
                    settle_s=2.0, feedforward_s=1.0, feedback_s=1.0)
    base.update({k: v for k, v in overrides.items() if v is not None})
    return ReproduceConfig(**base)


# ---- videos (twin only) --------------------------------------------------------------------------------
_GL_STATUS: list[tuple[bool, str]] = []  # the first probe's outcome, kept for the process


def gl_status() -> tuple[bool, str]:
    """(available, backend or reason). Must first run before mujoco is imported, unless MUJOCO_GL is set."""
    from bha_twin.rendering import select_gl_backend

    if not _GL_STATUS or (not _GL_STATUS[0][0] and os.environ.get("MUJOCO_GL")):
        try:
            _GL_STATUS[:] = [(True, select_gl_backend())]
        except RuntimeError as exc:
            _GL_STATUS[:] = [(False, str(exc))]
    return _GL_STATUS[0]


def _videos(config: ReproduceConfig, folder: Path, kinds: dict[str, dict[str, Any]], log: Callable[[str], None]) -> dict[str, Any]:
    """Render the requested videos (kind -> RenderConfig overrides) into ``folder``; reasons if skipped."""
    if not config.videos:
        return {"skipped": "videos off (--no-video)"}
    ok, how = gl_status()
    if not ok:
        log(f"videos skipped: {how}")
        return {"skipped": how}
    from experiments.render import RenderConfig, render

    out: dict[str, Any] = {"gl_backend": how}
    for kind, kw in kinds.items():
        rc = RenderConfig.quick(kind, **kw) if config.quick else RenderConfig(kind=kind, **kw)
        t0 = time.perf_counter()
        info = render(rc, folder)
        info["wall_s"] = time.perf_counter() - t0
        log(f"video {kind}: {info['frames']} frames in {info['wall_s']:.1f} s -> {info['video']}")
        out[kind] = info
    return out


# ---- Sec. II -------------------------------------------------------------------------------------------
def run_sec2(config: ReproduceConfig, run: RunFolder, log: Callable[[str], None]) -> dict[str, Any]:
    """Fig. 3, D, Table I (before) and settling via the plant validations that exist."""
    from experiments.validate import validations

    wanted = ("fig3", "repeatability", "table1", "settling")
    metrics: dict[str, Any] = {}
    for plant in config.plants:
        table = validations(plant)
        metrics[plant] = {}
        for name in wanted:
            if name not in table:
                metrics[plant][name] = None
                continue
            t0 = time.perf_counter()
            res = table[name](quick=config.quick, seed=config.seed, out=run.path / plant)
            res["wall_s"] = time.perf_counter() - t0
            metrics[plant][name] = res
            log(f"{plant} {name}: {time.perf_counter() - t0:.1f} s")
    if "twin" in config.plants:
        q = config.quick
        metrics["videos"] = _videos(config, run.path, {"posture": dict(seed=config.seed, every=1 if q else 2)}, log)
    return metrics


def _fmt(v: Any, scale: float = 1.0, digits: int = 2) -> str:
    if v is None or (isinstance(v, float) and not np.isfinite(v)):
        return "—"
    if isinstance(v, (list, tuple)):
        return " / ".join(_fmt(x, scale, digits) for x in v)
    return f"{float(v) * scale:.{digits}f}"


def report_sec2(config: ReproduceConfig, m: dict[str, Any], run: RunFolder) -> tuple[str, list[list[str]]]:
    def get(plant: str, name: str, key: str) -> Any:
        r = (m.get(plant) or {}).get(name)
        return None if r is None else r.get(key)

    rows = [
        ["Fig. 3 std x1 / x2 / x3 [cm]", _fmt(PAPER_SEC2["fig3_std_cm"]), _fmt(get("cc", "fig3", "std_cm")), _fmt(get("twin", "fig3", "std_cm"))],
        ["repeatability D [mm]", _fmt(PAPER_SEC2["D_m"], 1e3, 1), "— (deterministic)", _fmt(get("twin", "repeatability", "D_m"), 1e3, 1)],
        ["time to equilibrium, max [s]", "up to ~20", "0 (instant)", _fmt(get("twin", "settling", "max_s"), 1, 1)],
    ]
    t1 = (m.get("twin") or {}).get("table1")
    if t1:
        for row, paper, twin in zip(t1["paper_seg3_rows"], t1["paper_seg3_length_m"], t1["twin_seg3_length_m"]):
            p = " ".join("1.2" if c == "1" else "0" for c in row)
            rows.append([f"Table I seg. 3, p = ({p}) bar: lengths [cm]", _fmt(paper, 100, 2), "— (ranges from twin)", _fmt(twin, 100, 2)])
        rows.append(["Table I seg. 3, largest abs(twin - paper) [mm]", "—", "—", _fmt(t1["max_abs_error_seg3_m"], 1e3, 1)])
    lines = [
        f"# Sec. II on the CC plant and the twin ({config.requested or config.experiment})",
        "",
        _run_note(config),
        "",
        "## Paper vs CC plant vs twin",
        "",
        markdown_table(["quantity", "paper", "CC plant", "twin"], rows),
        "",
        "CC plant: the constant-curvature model is instant and noise-free, so repeatability and settling are trivial there; "
        "its actuation ranges (Table I) are measured on the twin (DESIGN.md), so Table I is a twin-only comparison.",
        "",
        "## Figures",
        "",
    ]
    for png in sorted(run.path.rglob("*.png")):
        rel = png.relative_to(run.path)
        lines += [f"![{rel.stem}]({rel.as_posix()})", ""]
    lines += _video_lines(m.get("videos"))
    return "\n".join(lines) + "\n", rows


# ---- Sec. IV -------------------------------------------------------------------------------------------
def _trial_config(config: ReproduceConfig, plant: str):  # noqa: ANN202
    from experiments.babble import TrialConfig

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
        grid_samples=config.grid_samples,
        feedback_alphas=tuple(float(a) for a in config.feedback_alphas),
    )


def _feedback_config(config: ReproduceConfig):  # noqa: ANN202
    from learning.feedback import FeedbackConfig

    return FeedbackConfig(feedforward_s=config.feedforward_s, feedback_s=config.feedback_s)


def _reached(plant_name: str, seed: int, learner_path: str, X: NDArray[np.float64], config: ReproduceConfig) -> dict[str, NDArray[np.float64]]:
    """Final learner re-evaluated on a fresh plant: reached points without and with feedback (3-D figs)."""
    from experiments.plants import make_plant
    from learning.evaluation import evaluate
    from learning.feedback import run_feedback
    from learning.llm import LocalLinearMap

    g = LocalLinearMap.load(learner_path)
    plant = make_plant(plant_name, seed=seed)
    r = evaluate(g, plant, X, seconds=config.settle_s)
    plant.reset()
    fb = run_feedback(g, plant, X, _feedback_config(config), batch=plant_name == "cc")
    return {"x_ff": r.x, "x_fb": fb.reached.x}


def run_sec4(config: ReproduceConfig, run: RunFolder, log: Callable[[str], None]) -> dict[str, Any]:
    """One run_experiment per plant, then everything the figures need (arrays saved in the run folder)."""
    from experiments.babble import run_experiment, summarise
    from learning.workspace import grid_layer, target_grid

    metrics: dict[str, Any] = {"plants": {}}
    for plant in config.plants:
        t0 = time.perf_counter()
        tc = _trial_config(config, plant)
        log(f"[{plant}] {tc.trials} trial(s) x {tc.samples} samples")
        # a picklable progress callback lets run_experiment run the trials in parallel processes
        results, grid = run_experiment(tc, out=run.path / plant, progress=print if log is print else None)
        wall = time.perf_counter() - t0
        X = target_grid(grid)
        t1 = time.perf_counter()
        re = _reached(plant, results[0].seed, results[0].learner_path, X, config) if results[0].learner_path else {}
        log(f"[{plant}] {len(results)} trial(s) in {wall:.1f} s; re-evaluation for the 3-D figures {time.perf_counter() - t1:.1f} s")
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
    if "twin" in config.plants:
        learner = Path(metrics["plants"]["twin"]["trials"][0]["learner"] or "")
        kinds: dict[str, dict[str, Any]] = {
            "babble": dict(seed=config.seed, samples=config.babble_video_samples or 1, every=config.video_every),
        }
        if learner.is_file():
            kinds["grid"] = dict(seed=config.seed, learner=learner)
            kinds["feedback"] = dict(seed=config.seed, learner=learner, every=config.video_every)
        metrics["videos"] = _videos(config, run.path, kinds, log)
    return metrics


def _agg(per_trial: list[dict[str, Any]], key: str) -> float | None:
    v = [t[key] for t in per_trial if t.get(key) is not None and np.isfinite(t[key])]
    return float(np.mean(v)) if v else None


def _met(value: float | None, op: str, thr: float) -> str:
    if value is None:
        return "not measured"
    ok = value <= thr if op == "<=" else value >= thr if op == ">=" else abs(value) <= thr
    return "**met**" if ok else "**missed**"


def targets_table(metrics: dict[str, Any]) -> list[dict[str, Any]]:
    """The issue's targets on the twin (mean over trials) with met / missed."""
    tw = metrics["plants"].get("twin")
    out = []
    for label, key, op, thr in TARGETS:
        v = _agg(tw["table3"], key) if tw else None
        out.append({"target": label, "key": key, "op": op.strip("|"), "threshold": thr, "twin": v, "status": _met(v, op, thr).strip("*")})
    return out


def plot_sec4(config: ReproduceConfig, run: RunFolder) -> list[Path]:
    """Fig. 5 a-c, Fig. 6, Fig. 7, Fig. 9 from the saved arrays."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from experiments.render import _save_fig, plot_grid_3d

    plants = [p for p in config.plants if run.file(f"{p}_arrays.npz").is_file()]
    data = {p: dict(np.load(run.file(f"{p}_arrays.npz"), allow_pickle=False)) for p in plants}
    colors = {"cc": "tab:orange", "twin": "tab:blue"}
    paths = []

    # Fig. 5: mean/median, angular, radial vs samples
    fig, ax = plt.subplots(1, 3, figsize=(14, 4))
    for p, d in data.items():
        s = d["samples"]
        for i in range(d["mean"].shape[0]):
            lab = f"{p} trial {i}" if i == 0 else None
            ax[0].plot(s, d["mean"][i] * 100, "-o", ms=3, color=colors[p], label=f"{p} mean" if i == 0 else None)
            ax[0].plot(s, d["median"][i] * 100, "--", color=colors[p], label=f"{p} median" if i == 0 else None)
            ax[1].plot(s, d["angular"][i] * 100, "-o", ms=3, color=colors[p], label=lab)
            ax[2].plot(s, d["radial"][i] * 100, "-o", ms=3, color=colors[p], label=lab)
    ax[0].axhline(2.0, color="k", lw=0.8, ls=":", label="paper: mean ~2 cm")
    ax[0].axhline(1.5, color="gray", lw=0.8, ls=":", label="paper: median ~1.5 cm")
    ax[1].axhline(1.3, color="k", lw=0.8, ls=":", label="paper ~1.3 cm")
    for a, title in zip(ax, ("(a) Cartesian error $E^X$", "(b) angular part (central layer)", "(c) radial part")):
        a.set_yscale("log")
        a.set_xlabel("samples t")
        a.set_ylabel("error [cm]")
        a.set_title(title)
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=7)
    paths.append(run.file("fig5_curves.png"))
    _save_fig(fig, paths[-1])

    # Fig. 6: babbling samples (every record_every-th x_t), side and top view, first trial
    fig, ax = plt.subplots(len(data), 2, figsize=(10, 4.4 * len(data)), squeeze=False)
    for row, (p, d) in enumerate(data.items()):
        h, X = d["history_x"], d["targets"]
        for a, (i, j, name) in zip(ax[row], ((0, 2, "side (x1, x3)"), (0, 1, "top (x1, x2)"))):
            a.plot(h[:, i] * 100, h[:, j] * 100, ".", ms=1.2, alpha=0.35, color=colors[p], label=f"samples x_t ({len(h)})")
            a.plot(X[:, i] * 100, X[:, j] * 100, "o", ms=2.5, color="tab:red", label="targets X*")
            a.set_aspect("equal")
            a.set_xlabel(f"x{i + 1} [cm]")
            a.set_ylabel(f"x{j + 1} [cm]")
            a.set_title(f"Fig. 6, {p}: {name}, trial 0")
            a.legend(fontsize=7, markerscale=4)
    paths.append(run.file("fig6_samples.png"))
    _save_fig(fig, paths[-1])

    # Fig. 7: histograms at t = 0, ~9000, final + 3-D grid; Fig. 9: with feedback
    for figname, use_fb in (("fig7_histograms", False), ("fig9_feedback", True)):
        fig = plt.figure(figsize=(17 if not use_fb else 9, 3.8 * len(data)))
        cols = 4 if not use_fb else 2
        for row, (p, d) in enumerate(data.items()):
            s, err = d["samples"], d["errors"][0]
            if use_fb:
                panels = [(f"{p}: t = {s[-1]} + feedback", d["fb_errors"][0] if d["fb_errors"].size else np.zeros(0))]
                reached = d["reached_fb"]
            else:
                k9 = int(np.argmin(np.abs(s - 9000))) if len(s) > 2 else 0
                k9 = k9 if 0 < k9 < len(s) - 1 else min(1, len(s) - 1)
                panels = [(f"{p}: t = {s[0]}", err[0]), (f"{p}: t = {s[k9]}", err[k9]), (f"{p}: t = {s[-1]}", err[-1])]
                reached = d["reached_ff"]
            for c, (title, e) in enumerate(panels):
                a = fig.add_subplot(len(data), cols, row * cols + c + 1)
                a.hist(np.asarray(e) * 100, bins=30, color=colors[p])
                a.set_title(f"{title}: mean {np.mean(e) * 100:.2f} cm" if len(e) else title, fontsize=9)
                a.set_xlabel("error [cm]")
                a.set_ylabel("targets")
            a3 = fig.add_subplot(len(data), cols, row * cols + cols, projection="3d")
            if len(reached):
                plot_grid_3d(d["targets"], reached, run.file(f"{figname}.png"), title=f"{p}: targets (red) vs reached (blue)" + (" with feedback" if use_fb else ""), ax=a3)
        paths.append(run.file(f"{figname}.png"))
        _save_fig(fig, paths[-1])
    return paths


def report_sec4(config: ReproduceConfig, m: dict[str, Any], run: RunFolder) -> tuple[str, list[list[str]]]:
    plants = m["plants"]
    cm = lambda v: _fmt(v, 100, 2)  # noqa: E731
    cc = lambda v: _fmt(v, 1, 3)  # noqa: E731
    P = PAPER_TABLE3
    rows = []
    for label, key, conv in (
        ("final mean E^X [cm]", "ff_mean_m", cm),
        ("final median E^X [cm]", "ff_median_m", cm),
        ("failure correlation C (feedforward)", "ff_failure_corr", cc),
        ("feedback: mean E^X [cm]", "fb_mean_m", cm),
        ("feedback: median E^X [cm]", "fb_median_m", cm),
        ("feedback: failure correlation C", "fb_failure_corr", cc),
    ):
        rows.append([label, conv(float(np.mean(P[key]))), *(conv(_agg(plants[p]["table3"], key)) if p in plants else "—" for p in PLANT_NAMES)])
    for label, key in (("initial mean E^X (t = 0) [cm]", "initial_mean_m"), ("angular part after 1st evaluation [cm]", "angular_first_eval_m"), ("angular part, final [cm]", "angular_final_m")):
        rows.append([label, cm(PAPER_SEC4[key]), *(cm(plants[p]["summary"][key]["mean"]) if p in plants else "—" for p in PLANT_NAMES)])
    rows.append(["radial part, final [cm]", "—", *(cm(plants[p]["summary"]["radial_final_m"]["mean"]) if p in plants else "—" for p in PLANT_NAMES)])
    for a in config.feedback_alphas:
        for label, k, conv in (("mean E^X [cm]", "mean_m", cm), ("failure correlation C", "failure_corr", cc)):
            key = f"feedback_alpha_{a:g}_{k}"
            rows.append([f"feedback alpha = {a:g} (paper 0.02): {label}", "—",
                         *(conv((plants[p]["summary"].get(key) or {}).get("mean")) if p in plants else "—" for p in PLANT_NAMES)])
    rows.append(["held-out random targets, mean E^X [cm]", "—", *(cm(plants[p]["summary"]["heldout_mean_m"]["mean"]) if p in plants else "—" for p in PLANT_NAMES)])

    t3 = []
    n = max([len(plants[p]["table3"]) for p in plants] + [3])
    for i in range(n):
        row = [f"trial {i + 1}"]
        for key in ("ff_mean_m", "ff_median_m", "ff_failure_corr", "fb_mean_m", "fb_median_m", "fb_failure_corr"):
            conv = cc if "corr" in key else cm
            vals = [conv(P[key][i]) if i < 3 else "—"]
            vals += [conv(plants[p]["table3"][i][key]) if p in plants and i < len(plants[p]["table3"]) else "—" for p in PLANT_NAMES]
            row.append(" / ".join(vals))
        t3.append(row)
    tg = targets_table(m)
    lines = [
        ("# Main job: goal babbling on the twin, evaluation, feedback, videos" if config.experiment == "main"
         else f"# Sec. IV on the CC plant and the twin ({config.requested or config.experiment})"),
        "",
        _run_note(config),
        "",
        "## Paper vs CC plant vs twin",
        "",
        f"Final numbers after T = {config.samples} samples, mean over {config.trials} trial(s); paper: mean over its 3 trials "
        f"(Table III, Sec. IV-A); evaluation hold {config.settle_s:g} s per target; feedback: Sec. IV-C protocol "
        f"({config.feedforward_s:g} s feedforward, {config.feedback_s:g} s loop at 5 Hz, alpha = 0.02; paper 5 s + 15 s).",
        "",
        markdown_table(["quantity", "paper (robot)", "CC plant", "twin"], rows),
        "",
        "## Targets on the twin (issue #5)",
        "",
        markdown_table(["target", "threshold", "twin", "status"],
                       [[t["target"], f"{t['op']} {t['threshold']:g}" + (" m" if t["key"].endswith("_m") else ""), _fmt(t["twin"], 1, 4), f"**{t['status']}**"] for t in tg]),
        "",
        "## Table III per trial (paper / CC plant / twin)",
        "",
        markdown_table(["", "ff mean [cm]", "ff median [cm]", "ff C", "fb mean [cm]", "fb median [cm]", "fb C"], t3),
        "",
        "## Figures",
        "",
        "Fig. 5 (a-c): error curves over samples, every trial.",
        "",
        "![fig5](fig5_curves.png)",
        "",
        "Fig. 6: effector samples x_t recorded during babbling (every 10th), first trial.",
        "",
        "![fig6](fig6_samples.png)",
        "",
        "Fig. 7: error histograms at t = 0, the evaluation nearest 9 000 and the end (first trial); 3-D: targets (red) vs "
        "reached points (blue) of the final learner, re-evaluated on a fresh plant.",
        "",
        "![fig7](fig7_histograms.png)",
        "",
        "Fig. 9: with Cartesian feedback (histogram from the trial; 3-D from the re-evaluation).",
        "",
        "![fig9](fig9_feedback.png)",
        "",
    ]
    lines += _video_lines(m.get("videos"))
    lines += ["## Wall time", "", markdown_table(["plant", "trials", "wall [s]"], [[p, len(plants[p]["table3"]), f"{plants[p]['wall_s']:.1f}"] for p in plants]), ""]
    return "\n".join(lines) + "\n", rows


def _video_lines(videos: dict[str, Any] | None) -> list[str]:
    if not videos:
        return []
    if "skipped" in videos:
        return ["## Videos", "", f"Skipped: {videos['skipped']}", ""]
    lines = ["## Videos", "", f"Rendered offscreen ({videos.get('gl_backend')}):", ""]
    for kind, info in videos.items():
        if isinstance(info, dict) and "video" in info:
            rel = Path(info["video"]).name
            extra = f", grid mean {info['mean_m'] * 100:.2f} cm" if "mean_m" in info else ""
            lines.append(f"- [{rel}]({rel}) — {kind}, {info['frames']} frames{extra}")
    return lines + [""]


def _run_note(config: ReproduceConfig) -> str:
    note = f"Run `{config.requested or config.experiment}`: plants {', '.join(config.plants)}, seed {config.seed}"
    if config.experiment != "sec2":
        note += f", {config.trials} trial(s) x {config.samples} samples, evaluation every {config.eval_every}"
    if config.quick:
        note += ". **Quick mode**: sizes for tests, the numbers are not comparable with the paper"
    return note + "."


# ---- driver --------------------------------------------------------------------------------------------
def reproduce(config: ReproduceConfig, log: Callable[[str], None] = print) -> dict[str, Any]:
    """Run one experiment into ``root/<experiment>/<run-id>/``; returns a summary with the report's path."""
    run_id = config.run_id or _dt.datetime.now().strftime("%Y%m%d-%H%M%S") + ("-quick" if config.quick else "")
    run = RunFolder.new(config.experiment, config.root, run_id)
    run.write_config(config)
    t0 = time.perf_counter()
    if config.experiment == "sec2":
        metrics = run_sec2(config, run, log)
        metrics["wall_s"] = time.perf_counter() - t0
        text, rows = report_sec2(config, metrics, run)
    else:
        metrics = run_sec4(config, run, log)
        plot_sec4(config, run)
        metrics["targets"] = targets_table(metrics)
        metrics["wall_s"] = time.perf_counter() - t0
        text, rows = report_sec4(config, metrics, run)
    metrics["table"] = rows
    run.write_metrics(metrics)
    report = run.write_report(text)
    return {"experiment": config.experiment, "requested": config.requested, "folder": str(run.path), "report": str(report),
            "wall_s": metrics["wall_s"], "table": rows, "targets": metrics.get("targets")}


# Sec. V (and the Table I drift) live in experiments.nonstationary; reproduce forwards to it.
NONSTATIONARY = ("fig10a", "fig10b", "fig11", "table1-drift")


def names_for(name: str) -> list[str]:
    if name == "all":
        return ["sec2", "sec4", *NONSTATIONARY]
    return [name]


def _run_nonstationary(name: str, args: argparse.Namespace) -> int:
    """`bha reproduce fig10a|fig10b|fig11|table1-drift` = `bha nonstationary NAME` with the same options."""
    from experiments import nonstationary_cli

    argv = [name, "--seed", str(args.seed), "--out", str(args.out / "nonstationary" / name)]
    if args.plants is not None:
        plants = sorted({p.strip() for p in args.plants.split(",") if p.strip()})
        argv += ["--plant", plants[0] if len(plants) == 1 else "both"]
    for flag, value in (("--trials", args.trials), ("--samples", args.samples), ("--eval-every", args.eval_every)):
        if value is not None:
            argv += [flag, str(value)]
    argv += ["--quick"] * bool(args.quick) + ["--json"] * bool(args.json)
    parser = argparse.ArgumentParser(prog=f"bha reproduce {name}")
    nonstationary_cli.add_arguments(parser)
    return int(nonstationary_cli.run(parser.parse_args(argv)) or 0)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "name",
        help="sec2 (aliases fig3, table1), sec4 (aliases fig5, fig6, fig7, table3, fig9), main, "
        "fig10a, fig10b, fig11, table1-drift (Sec. V, via `bha nonstationary`), or all",
    )
    parser.add_argument("--quick", action="store_true", help="test sizes (1 trial, 600 samples, few frames); numbers not comparable")
    parser.add_argument("--plants", default=None, help="comma-separated plants, e.g. cc,twin (default: both; main: twin)")
    parser.add_argument("--trials", type=int, default=None, help="trials per plant (default 3; main 1)")
    parser.add_argument("--samples", type=int, default=None, help="samples per trial (default 90000; main 20000)")
    parser.add_argument("--eval-every", type=int, default=None, help="evaluation interval (default 9000; main 5000)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first trial")
    parser.add_argument("--out", type=Path, default=Path("results"), help="results root: writes OUT/<experiment>/<run-id>/")
    parser.add_argument("--run-id", default=None, help="run folder name (default: a time stamp)")
    parser.add_argument("--no-video", action="store_true", help="do not render videos")
    parser.add_argument("--alpha", type=float, nargs="+", default=None,
                        help="extra feedback gains measured beside the paper's alpha = 0.02 (e.g. 0.05 0.1)")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")


def config_from_args(args: argparse.Namespace, name: str) -> ReproduceConfig:
    plants = None
    if args.plants is not None:
        plants = tuple(p.strip() for p in args.plants.split(",") if p.strip())
    return preset(
        name, quick=args.quick, plants=plants, trials=args.trials, samples=args.samples, eval_every=args.eval_every,
        seed=args.seed, root=args.out, run_id=args.run_id, videos=not args.no_video,
        feedback_alphas=tuple(getattr(args, "alpha", None) or ()) or None,
    )


def _print_summary(s: dict[str, Any]) -> None:
    print(f"\n{s['requested'] or s['experiment']}: {s['wall_s']:.1f} s")
    rows = [["", "paper", "CC plant", "twin"], *s["table"]]
    w = [max(len(str(r[i])) for r in rows) for i in range(4)]
    for r in rows:
        print(f"{r[0]:<{w[0]}}  " + "  ".join(f"{r[i]:>{w[i]}}" for i in range(1, 4)))
    for t in s.get("targets") or []:
        print(f"target {t['target']} {t['op']} {t['threshold']:g}: twin {_fmt(t['twin'], 1, 4)} -> {t['status']}")
    print(f"report: {s['report']}")


def run(args: argparse.Namespace) -> int:
    names = names_for(args.name)
    sec5 = [n for n in names if n in NONSTATIONARY]
    names = [n for n in names if n not in NONSTATIONARY]
    configs = [config_from_args(args, n) for n in names]  # validate everything before running
    if any(c.videos and "twin" in c.plants for c in configs) and not os.environ.get("MUJOCO_GL"):
        gl_status()  # choose the GL backend before the twin imports mujoco (reason printed when rendering)
    log = (lambda s: None) if args.json else print
    summaries = [reproduce(c, log) for c in configs]
    if args.json and summaries:
        print(json.dumps(to_jsonable(summaries if len(summaries) > 1 else summaries[0])))
    else:
        for s in summaries:
            _print_summary(s)
    for name in sec5:
        _run_nonstationary(name, args)
    return 0

"""`bha render`: offscreen videos of the MuJoCo twin (no screen needed).

Four kinds, each a plain function with a :class:`RenderConfig`:

- ``babble``   goal babbling (Sec. III) on the twin: the trunk, the current target psi*_t (vermillion),
               the reached effector x_t (blue) and a trail of recent effector positions (green);
- ``grid``     the evaluation on the K = 120 targets (Sec. IV-A): targets vermillion, reached points
               blue, as Fig. 7 (right), one frame per target at the end of its hold
               (:func:`film_evaluation` films any evaluation as it runs); also grid_3d.png, the 3-D grids;
- ``feedback`` Cartesian feedback control (Sec. IV-C, 5 s feedforward + 15 s loop) on a few targets;
- ``posture``  a posture command being settled by the length controller (up to 20 s, Sec. II-A).

Frames show the ``side`` and ``top`` cameras of ``models/scene.xml`` side by side, drawn from one
scene in one pass, each view labelled with a 10 cm scale bar, the caption and a legend in a band below
(bha.twin.scene_view); a frame is taken every ``every``-th sample (0.2 s of simulated time each). Each
video's last frame is also written as a still, ``KIND.png``, on axes in cm (bha.experiments.stills). The
scene is a separate MjModel loaded from scene.xml; each frame copies the twin's joint positions into
it (the default twin model only: another model variant has another nq and is refused). Without
``--learner`` the grid and feedback videos first babble ``pretrain`` samples (not rendered) to get an
inverse estimate.

The OpenGL backend is chosen (EGL, then OSMesa) before mujoco is imported; with neither, the command
stops with a clear error.

Example:  bha render babble --samples 1500 --every 2 --out results/render
"""

from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable

import numpy as np
from numpy.typing import NDArray

from bha.twin.rendering import MARKER_RADIUS, REACHED_RGBA, TARGET_RGBA, TRAIL_RGBA, Marker, write_video
from bha.twin.scene_view import SceneView
from bha.experiments import plots as P

KINDS = ("babble", "grid", "feedback", "posture")


@dataclass(frozen=True)
class RenderConfig:
    """What to render and how."""

    kind: str = "babble"  # babble | grid | feedback | posture
    samples: int = 1500  # babble: samples rendered (0.2 s each; 1500 = 5 min of robot time)
    every: int = 2  # a frame every n-th sample
    seed: int = 0  # seed of the twin's noise and of the babbler / target choice
    learner: Path | None = None  # learner npz (bha babble output); None = pretrain
    pretrain: int = 3000  # grid/feedback without a learner: babbling samples before rendering
    targets: int = 4  # feedback: number of grid targets shown
    max_targets: int | None = None  # grid: only the first N of the 120 targets (None = all)
    grid_fps: float = 12.5  # grid: targets per second of video (one frame each, at the end of its hold)
    postures: int = 2  # posture: number of postures settled one after the other
    settle_s: float = 20.0  # [s] hold per target / posture (Sec. II-B, IV-A)
    width: int = 400  # [px] per camera view
    height: int = 304  # [px] (a multiple of 8 for the video codec)
    cameras: tuple[str, ...] = ("side", "top")
    fps: float = 25.0
    trail: int = 60  # effector positions kept in the trail (every sample)
    twin_params: str = ""  # the twin's parameter file (bha-twin-params-v1, `--twin-params`; "" = the packaged one)

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"kind: unknown video {self.kind!r}; choose one of {', '.join(KINDS)}")
        for name in ("samples", "every", "targets", "postures", "width", "height"):
            v = getattr(self, name)
            if not isinstance(v, (int, np.integer)) or v < 1:
                raise ValueError(f"{name}: need an integer >= 1, got {v!r}")
        for name in ("pretrain", "trail"):
            v = getattr(self, name)
            if not isinstance(v, (int, np.integer)) or v < 0:
                raise ValueError(f"{name}: need an integer >= 0, got {v!r}")
        if self.max_targets is not None and (int(self.max_targets) != self.max_targets or not 1 <= self.max_targets <= 120):
            raise ValueError(f"max_targets: need None or an integer in 1..120, got {self.max_targets!r}")
        for name in ("fps", "grid_fps"):
            if not (np.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise ValueError(f"{name}: need a finite value > 0, got {getattr(self, name)!r}")
        if not (np.isfinite(self.settle_s) and self.settle_s > 0):
            raise ValueError(f"settle_s: need a finite duration > 0 s, got {self.settle_s!r}")
        if not self.cameras:
            raise ValueError("cameras: need at least one camera name")
        if self.learner is not None and not Path(self.learner).is_file():
            raise ValueError(f"learner: no such learner file: {self.learner}")

    @staticmethod
    def quick(kind: str, **kw: Any) -> "RenderConfig":
        """A few frames at small size (tests)."""
        base = dict(kind=kind, samples=12, every=3, pretrain=300, targets=1, max_targets=3,
                    postures=1, settle_s=2.0, width=160, height=120, trail=10)
        base.update(kw)
        return RenderConfig(**base)


def _trail(points: Iterable[NDArray[np.float64]]) -> list[Marker]:
    return [Marker(p, TRAIL_RGBA, MARKER_RADIUS["trail"], "recent x") for p in points]


def _grid_markers(X: NDArray[np.float64], reached: Iterable[NDArray[np.float64]] = (), faint: bool = False) -> list[Marker]:
    """The targets X* (faint: see-through, behind what moves) and reached points as markers."""
    rgba = (*TARGET_RGBA[:3], 0.35) if faint else TARGET_RGBA
    return ([Marker(x, rgba, MARKER_RADIUS["grid"], "targets X*") for x in X]
            + [Marker(x, REACHED_RGBA, MARKER_RADIUS["grid"], "reached x") for x in reached])


def learner_text(config: "RenderConfig") -> str:
    """Which learner a video shows: its file, or the paper's learner babbled from scratch."""
    if config.learner is not None:
        return f"learner {Path(config.learner).parent.name}/{Path(config.learner).name}"
    if config.kind == "posture":
        return "no learner (random postures, length controller)"
    if config.kind == "babble":
        return "paper's learner (LLM, Table II) from scratch"
    return f"paper's learner (LLM, Table II) after {config.pretrain} samples"


class _RecordingPlant:
    """Plant proxy that calls ``on_sample(obs)`` after every sample period (settle is split into samples).

    Splitting a hold into sample periods runs the same physics (the same number of controller ticks),
    only the sensor noise is drawn once per sample instead of once per hold.
    """

    def __init__(self, plant: Any, on_sample: Callable[[Any], None]) -> None:
        self.plant = plant
        self.on_sample = on_sample
        self.sample_period = plant.sample_period
        self.q_home = plant.q_home

    def reset(self):  # noqa: ANN201 - bha.learning.plant.Observation
        obs = self.plant.reset()
        self.on_sample(obs)
        return obs

    def step(self, q_star):  # noqa: ANN001, ANN201
        obs = self.plant.step(q_star)
        self.on_sample(obs)
        return obs

    def settle(self, q_star, seconds: float = 20.0):  # noqa: ANN001, ANN201
        n = int(round(seconds / self.sample_period))
        obs = None
        for _ in range(n):
            obs = self.step(q_star)
        rest = seconds - n * self.sample_period
        if obs is None or rest > 1e-9:
            obs = self.plant.settle(q_star, max(rest, 0.0))
        return obs


# ---- helpers -------------------------------------------------------------------------------------------
def _twin(seed: int, params: str = ""):  # noqa: ANN202
    from bha.twin.plants import make_plant

    return make_plant("twin", seed=seed, **({"params": params} if params else {}))


def _grid(config: RenderConfig):  # noqa: ANN202
    """The target grid: stored with the learner if it has one, else derived as `bha babble` does."""
    from bha.learning.llm import LocalLinearMap
    from bha.learning.workspace import GridSpec

    if config.learner is not None:
        meta = LocalLinearMap.load_meta(config.learner)
        if "grid_radii" in meta and "grid_polar" in meta:
            return GridSpec(tuple(float(v) for v in meta["grid_radii"]), tuple(float(v) for v in meta["grid_polar"]))  # type: ignore[arg-type]
    from bha.experiments.babble import TrialConfig, default_grid

    return default_grid(TrialConfig(plant="twin", seed=config.seed))


def _learner(config: RenderConfig, plant: Any, targets: NDArray[np.float64]):  # noqa: ANN202
    """The loaded learner, or one babbled for ``pretrain`` samples on ``plant`` (which is reset after)."""
    from bha.learning.goal_babbling import GoalBabbler
    from bha.learning.llm import LocalLinearMap
    from bha.learning.workspace import psi

    if config.learner is not None:
        return LocalLinearMap.load(config.learner)
    babbler = GoalBabbler(plant, psi(targets), seed=config.seed)
    for _ in range(config.pretrain):
        babbler.step()
    plant.reset()
    return babbler.llm


def _finish(frames: list[NDArray[np.uint8]], view: SceneView, out: Path, name: str, fps: float, info: dict[str, Any],
            learner: str) -> dict[str, Any]:
    """Write the video and its still (``name``.png: the last frame on cm axes, bha.experiments.stills) atomically."""
    from bha.experiments.stills import caption_of, plot_still

    path = write_video(out / f"{name}.mp4", frames, fps=fps)
    info.update(video=str(path), frames=len(frames), frame_std=float(np.mean([f.std() for f in frames])))
    title = P.run_title(f"{name.capitalize()} video, last frame", "twin", learner, P.run_name(out))
    info["still"] = plot_still(view, caption_of(info), title, out, f"{name}.png")
    return info


# ---- the four videos -----------------------------------------------------------------------------------
def render_babble(config: RenderConfig, out: Path, plant: Any | None = None, on_frame: Callable[[], None] | None = None) -> dict[str, Any]:
    """Video of ``samples`` samples of goal babbling from scratch (or continuing ``--learner``)."""
    from bha.learning.goal_babbling import GoalBabbler
    from bha.learning.llm import LocalLinearMap
    from bha.learning.paths import GOAL
    from bha.learning.workspace import psi, psi_inverse, target_grid

    t0 = time.perf_counter()
    plant = plant or _twin(config.seed, config.twin_params)
    X = target_grid(_grid(config))
    babbler = GoalBabbler(plant, psi(X), seed=config.seed)
    if config.learner is not None:
        babbler.llm = LocalLinearMap.load(config.learner)
    trail: deque[NDArray[np.float64]] = deque(maxlen=max(1, config.trail))
    frames = []
    grid_markers = _grid_markers(X, faint=True)
    with SceneView(plant, config.width, config.height, config.cameras, on_frame) as view:
        for t in range(config.samples):
            obs = babbler.step()
            trail.append(np.asarray(obs.x, dtype=np.float64))
            if t % config.every == 0 or t == config.samples - 1:
                ex = babbler.exploration
                target = psi_inverse(ex.psi_star) if ex.mode == GOAL and ex.psi_star is not None else None
                text = f"goal babbling  t={babbler.t}  {plant.time:.1f} s  prototypes {babbler.llm.size}" + ("" if target is not None else "  (go home)")
                frames.append(view.frame(target, obs.x, grid_markers + (_trail(trail) if config.trail else []), text,
                                         labels=("current target", "palm x_t")))
    return _finish(frames, view, out, "babble", config.fps, {"kind": "babble", "samples": config.samples, "prototypes": int(babbler.llm.size),
                                                              "wall_s": time.perf_counter() - t0}, learner_text(config))


def render_grid(config: RenderConfig, out: Path, plant: Any | None = None, on_frame: Callable[[], None] | None = None) -> dict[str, Any]:
    """Video of the evaluation on the grid targets (held ``settle_s`` each) and a 3-D png (Fig. 7 right)."""
    from bha.learning.workspace import target_grid

    t0 = time.perf_counter()
    plant = plant or _twin(config.seed, config.twin_params)
    X = target_grid(_grid(config))
    learner = _learner(config, plant, X)
    _, info = film_evaluation(learner, plant, X[: config.max_targets or len(X)], config, out, on_frame, learner_text(config))
    info["wall_s"] = time.perf_counter() - t0
    return info


class _FilmedHolds:
    """Plant proxy that renders a frame at the end of every hold of an evaluation.

    The plant receives exactly the calls it would unfilmed (one batch of independent settles on the
    twin, ``settle_many``; else one settle after the other), so the evaluation's numbers do not depend on
    whether it is filmed: a batch is filmed from where each of its simulations ended.
    """

    def __init__(self, plant: Any, view: SceneView, X: NDArray[np.float64]) -> None:
        self._plant, self._view, self._X = plant, view, X
        self.frames: list[NDArray[np.uint8]] = []
        self.reached: list[NDArray[np.float64]] = []

    def _film(self, x: NDArray[np.float64], qpos: NDArray[np.float64] | None = None) -> None:
        k, X = len(self.reached), self._X
        done = _grid_markers(X, self.reached)
        e = float(np.linalg.norm(x - X[k]))
        self.frames.append(self._view.frame(X[k], x, done, f"evaluation target {k + 1}/{len(X)}  error {e * 100:.1f} cm", qpos=qpos))
        self.reached.append(np.asarray(x, dtype=np.float64))

    def settle(self, q_star, seconds: float = 20.0):  # noqa: ANN001, ANN201 - bha.learning.plant.Observation
        obs = self._plant.settle(q_star, seconds)
        self._film(obs.x)
        return obs

    def __getattr__(self, name: str) -> Any:
        batch = getattr(self._plant, name)
        if name != "settle_many":
            return batch

        def filmed(q_star, seconds: float = 20.0):  # noqa: ANN001, ANN202
            q, x, sat = batch(q_star, seconds)
            for xk, qpos in zip(x, self._plant.last_batch_qpos):
                self._film(xk, qpos)
            return q, x, sat

        return filmed


def film_evaluation(learner: Any, plant: Any, X: NDArray[np.float64], config: RenderConfig, out: Path,
                    on_frame: Callable[[], None] | None = None, who: str = "the evaluated learner"):  # noqa: ANN201 - (Reached, info)
    """``bha.learning.evaluation.evaluate(learner, plant, X)`` filmed as it runs: grid.mp4 (a frame per target at
    the end of its hold, then the whole grid for a second), its still grid.png and grid_3d.png (Fig. 7
    right); ``who`` names the learner in the figures' titles.

    Returns the evaluation's Reached and the video's info.
    """
    from bha.experiments.babble_plots import plot_grid_3d

    from bha.learning.evaluation import evaluate

    with SceneView(plant, config.width, config.height, config.cameras, on_frame) as view:
        film = _FilmedHolds(plant, view, X)
        r = evaluate(learner, film, X, seconds=config.settle_s)
        err = np.linalg.norm(r.x - X, axis=1)
        frames = film.frames + [view.frame(None, None, _grid_markers(X, r.x), f"all {len(X)} targets: mean error {err.mean() * 100:.2f} cm")] * max(1, int(config.grid_fps))
    png = plot_grid_3d(X, r.x, P.run_title("Evaluation on the targets", "twin", who, P.run_name(out)), Path(out), "grid_3d.png")
    return r, _finish(frames, view, Path(out), "grid", config.grid_fps, {
        "kind": "grid", "targets": len(X), "mean_m": float(err.mean()), "median_m": float(np.median(err)), "png": png,
    }, who)


def render_feedback(config: RenderConfig, out: Path, plant: Any | None = None, on_frame: Callable[[], None] | None = None) -> dict[str, Any]:
    """Video of the Sec. IV-C protocol (bha.learning.feedback.run_feedback) on ``targets`` grid targets."""
    from bha.learning.feedback import FeedbackConfig, run_feedback
    from bha.learning.workspace import target_grid

    t0 = time.perf_counter()
    plant = plant or _twin(config.seed, config.twin_params)
    X = target_grid(_grid(config))
    learner = _learner(config, plant, X)
    rng = np.random.default_rng(config.seed)
    pick = rng.choice(len(X), size=min(config.targets, len(X)), replace=False)
    fb = FeedbackConfig(feedforward_s=min(5.0, config.settle_s / 4), feedback_s=config.settle_s - min(5.0, config.settle_s / 4))
    frames: list[NDArray[np.uint8]] = []
    state: dict[str, Any] = {"k": 0, "i": 0, "target": None, "trail": deque(maxlen=max(1, config.trail))}
    results = []
    with SceneView(plant, config.width, config.height, config.cameras, on_frame) as view:

        def on_sample(obs) -> None:  # noqa: ANN001
            state["trail"].append(np.asarray(obs.x, dtype=np.float64))
            if state["i"] % config.every == 0:
                e = float(np.linalg.norm(obs.x - state["target"]))
                phase = "feedforward" if state["i"] * plant.sample_period < fb.feedforward_s else f"feedback alpha={fb.alpha:g}"
                frames.append(view.frame(state["target"], obs.x, _trail(state["trail"]), f"target {state['k'] + 1}/{len(pick)}  {phase}  error {e * 100:.1f} cm",
                                         labels=("target x*", "palm x")))
            state["i"] += 1

        rec = _RecordingPlant(plant, on_sample)
        for k, idx in enumerate(pick):
            state.update(k=k, i=0, target=X[idx])
            state["trail"].clear()
            r = run_feedback(learner, rec, X[idx : idx + 1], fb)
            results.append({
                "target": int(idx),
                "feedforward_error_m": float(np.linalg.norm(r.feedforward.x[0] - X[idx])),
                "feedback_error_m": float(np.linalg.norm(r.reached.x[0] - X[idx])),
                "diverged": bool(r.diverged[0]),
            })
    return _finish(frames, view, out, "feedback", config.fps, {"kind": "feedback", "targets": results, "wall_s": time.perf_counter() - t0},
                   learner_text(config))


def render_posture(config: RenderConfig, out: Path, plant: Any | None = None, on_frame: Callable[[], None] | None = None) -> dict[str, Any]:
    """Video of reachable random postures being settled; red = where the effector ends after ``settle_s``."""
    from bha.experiments.twin_physics import reachable_postures

    t0 = time.perf_counter()
    plant = plant or _twin(config.seed, config.twin_params)
    postures = reachable_postures(np.random.default_rng(config.seed), config.postures)
    frames = []
    n = int(round(config.settle_s / plant.sample_period))
    finals = []
    with SceneView(plant, config.width, config.height, config.cameras, on_frame) as view:
        for p, q in enumerate(postures):
            ghost = plant.clone(seed=config.seed)
            final = ghost.settle(q, config.settle_s).x  # where this hold will end
            trail: deque[NDArray[np.float64]] = deque(maxlen=max(1, config.trail or n))
            for i in range(n):
                obs = plant.step(q)
                trail.append(np.asarray(obs.x, dtype=np.float64))
                if i % config.every == 0 or i == n - 1:
                    d = float(np.linalg.norm(obs.x - final))
                    frames.append(view.frame(final, obs.x, _trail(trail), f"posture {p + 1}/{len(postures)}  t={(i + 1) * plant.sample_period:.1f} s  {d * 1000:.0f} mm from rest",
                                             labels=(f"rest after {config.settle_s:g} s", "palm x")))
            finals.append(np.asarray(obs.x).tolist())
    return _finish(frames, view, out, "posture", config.fps, {"kind": "posture", "postures": len(postures), "final_x_m": finals,
                                                               "wall_s": time.perf_counter() - t0}, learner_text(config))


RENDERERS: dict[str, Callable[..., dict[str, Any]]] = {
    "babble": render_babble,
    "grid": render_grid,
    "feedback": render_feedback,
    "posture": render_posture,
}


def expected_frames(config: RenderConfig, sample_period: float = 0.2) -> int:
    """Frames :func:`render` will draw for ``config`` (progress estimates; the twin samples at 5 Hz)."""
    from bha.experiments.engine.progress import frames

    per_hold = int(round(config.settle_s / sample_period))
    if config.kind == "babble":
        return frames(config.samples, config.every)
    if config.kind == "grid":
        return (config.max_targets or 120) + 1  # one per target, then the whole grid (drawn once, shown a second)
    if config.kind == "feedback":
        return min(config.targets, 120) * math.ceil(per_hold / config.every)
    return config.postures * frames(per_hold, config.every)


def render(config: RenderConfig, out: Path, plant: Any | None = None, on_frame: Callable[[], None] | None = None) -> dict[str, Any]:
    """Render ``config.kind`` into ``out`` (the OpenGL backend must have been selected, see :func:`prepare_gl`);
    ``on_frame`` is called after every frame."""
    from bha.experiments.engine.run_folder import input_record

    record = input_record({"twin_params": config.twin_params or None})  # taken before the file is read
    info = RENDERERS[config.kind](config, Path(out), plant, on_frame)
    return {**info, "inputs": record} if record else info


def prepare_gl() -> str:
    """Choose the offscreen OpenGL backend; call before anything imports mujoco (RuntimeError if none)."""
    from bha.twin.rendering import select_gl_backend

    return select_gl_backend()


# ---- CLI -----------------------------------------------------------------------------------------------
# the options each kind uses; any other given is refused rather than silently ignored
OPTIONS: dict[str, tuple[str, ...]] = {
    "babble": ("learner", "samples", "every"),
    "grid": ("learner", "samples", "n_targets"),
    "feedback": ("learner", "samples", "every", "n_targets"),
    "posture": ("every",),
}



"""BHAReach-v0: move the BHA's palm to a target of X*, one sample period per step.

    gymnasium.make("BHAReach-v0")                     # the MuJoCo twin, length commands
    gymnasium.make("BHAReach-v0", plant="cc")         # the constant-curvature plant (Sec. V-A)
    gymnasium.make("BHAReach-v0", action="pressure")  # chamber pressure set-points (twin only)
    gymnasium.make("BHAReach-v0", randomize=True)     # domain randomisation: a new twin every episode

Action: Box(-1, 1, (9,), float32), one value per bellow (segment-major), mapped affinely onto a
command box (bha.gym.actions) and clipped to [-1, 1] first: lengths over the box of the actuation
ranges (default), or chamber pressure set-points [0, p_max] bar held open loop for the step
(``action="pressure"``, TwinPlant.hold_pressure).

Observation: a Dict in the goal-conditioned layout of gymnasium-robotics (so HER-style code works
unchanged; ``gymnasium.wrappers.FlattenObservation`` gives one flat Box):
  observation   (9,) measured lengths q [m], on the twin followed by (9,) chamber gauge pressures [bar]
  achieved_goal (3,) measured palm position x [m]
  desired_goal  (3,) target x* [m]
all float64, in bounds well beyond what the plants reach (lengths 0..0.5 m; positions within 1.5 m of
the base, farther than the trunk's greatest reach, 1.01 m; pressures from vacuum to twice the largest
supply pressure; tested under bang-bang actions).

Reward: -||x - x*|| [m] on the measured palm (what the agent sees; :meth:`compute_reward` gives the same
for any goals). A continuing task by default, as gymnasium-robotics' goal envs: success (distance below
``tolerance``, default 1 cm) is reported in ``info["is_success"]`` and never ends the episode, so the
stored dones stay valid for goals relabelled by HER. ``terminate_on_success=True`` ends the episode on
success (the behaviour before issue 22). :meth:`compute_terminated` and :meth:`compute_truncated` give
the flags for any goals, as gymnasium-robotics' ``GoalEnv`` does. The time limit
belongs to the registry (``max_episode_steps`` = 100 steps = 20 s at 5 Hz: the paper's time per target,
Sec. IV-A/IV-C, in which the twin settles, Sec. II-B): ``gymnasium.make`` truncates there, and
``gymnasium.make("BHAReach-v0", max_episode_steps=N)`` changes it. The unwrapped environment never
truncates.
info: ``distance`` [m], ``is_success``, ``saturated`` (the plant could not execute the
command), ``time`` [s] of the plant; after a randomised reset also ``parameters``.

Reset: the plant returns to its home posture (at equilibrium); the target is drawn uniformly from
``target_set`` (X* = "grid", K = 120, or the held-out sets "inside" / "outside" of models/targets.json)
or given as ``options={"target": (3,) [m]}``. The plant's sensor noise is reseeded from the
environment's ``np_random`` at every reset, so ``reset(seed=s)`` fixes the episode (observations and
rewards) exactly.

Domain randomisation (twin only): ``randomize=True`` (the default for every reset) or
``reset(options={"randomize": True})`` (this episode; ``False`` turns it off for one) draws the twin's 31
uncertain parameters (bha.twin.uncertain: every parameter tagged [assume] in the twin's declarations,
uniform or log-uniform over its declared range, the table of models/README.md and of ``bha validate
uncertainty``; segments 1 and 2 derived from segment 3 as in the shipped twin) from ``np_random``, after
the target and the noise seed, so one seed gives the same target, the same parameters and the same
episode to the bit. 19 of them shape the MJCF and its home equilibrium (section, walls, end stops,
folds, creep, wrist), so such a reset compiles a new model (0.2-0.5 s on the loaded 2-core
machine, ``python -m benchmarks.randomize``); a draw without a static equilibrium is drawn again.
Segment-1/2 values of a ``twin_params`` file are re-derived from segment 3 there. ``randomize="runtime"``
draws only the other 12, which the model builder never reads (the valves and chambers, the length
controller, the marker noise): no compile, the twin runs on a copy of the model. The episode's values
are ``env.unwrapped.parameters`` ({name: value} of all 31, the shipped ones where not drawn) and, when
drawn, reset's ``info["parameters"]``. The CC plant has no physical parameters to draw: randomising it
is a ValueError, not a silent no-op. Unrandomised episodes run on the environment's own twin
(``nominal_plant``), unchanged.
"""

from __future__ import annotations

import math
import os
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import ArrayLike, NDArray

from bha.gym.actions import ActionBox, length_box, pressure_box

PLANTS = ("twin", "cc")
ACTIONS = ("length", "pressure")
TARGET_SETS = ("grid", "inside", "outside")
MAX_LENGTH = 0.5  # [m] observation bound of a bellow length: about twice the longest (0.27 m)
MAX_POSITION = 1.5  # [m] observation bound of a position coordinate: beyond the greatest reach (1.01 m)


class BHAReachEnv(gym.Env):
    """The reaching task on the twin or the CC plant (see the module docstring).

    Args:
        plant: "twin" (default) or "cc", built by bha.twin.plants.make_plant.
        action: "length" (default) or "pressure" (twin only).
        target_set: where reset draws targets: "grid" (X*, default), "inside" or "outside".
        tolerance: success distance [m] (default 0.01).
        terminate_on_success: end the episode on success (default False: a continuing task).
        sample_period: time per step [s] (default 0.2 = 5 Hz; on the twin a multiple of 40 ms).
        render_mode: None or "rgb_array" (bha.gym.render).
        width, height: size of each of the two rendered views [px].
        plant_kwargs: further arguments of the plant's constructor (e.g. sensor noise).
        twin_params: a twin parameter file (bha-twin-params-v1, e.g. written by ``bha calibrate``) whose
            values replace the shipped ones (plant "twin"; read once, here).
        randomize: domain randomisation by default at every reset (plant "twin"; the module docstring):
            False, True (= "all") or "runtime"; ``reset(options={"randomize": ...})`` overrides it for one
            episode.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 5}

    def __init__(
        self,
        plant: str = "twin",
        action: str = "length",
        target_set: str = "grid",
        tolerance: float = 0.01,
        terminate_on_success: bool = False,
        sample_period: float = 0.2,
        render_mode: str | None = None,
        width: int = 320,
        height: int = 240,
        plant_kwargs: dict[str, Any] | None = None,
        twin_params: str | os.PathLike[str] | None = None,
        randomize: bool | str = False,
    ) -> None:
        _choice("plant", plant, PLANTS)
        _choice("action", action, ACTIONS)
        _choice("target_set", target_set, TARGET_SETS)
        if action == "pressure" and plant != "twin":
            raise ValueError("action: 'pressure' needs plant='twin' (the CC plant has no chambers)")
        if not (isinstance(tolerance, (int, float)) and math.isfinite(tolerance) and tolerance > 0):
            raise ValueError(f"tolerance: need a finite distance > 0 m, got {tolerance!r}")
        if not isinstance(terminate_on_success, (bool, np.bool_)):
            raise ValueError(f"terminate_on_success: need True or False, got {terminate_on_success!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode: choose None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        for name, v in (("width", width), ("height", height)):
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 16:
                raise ValueError(f"{name}: need an integer >= 16 px, got {v!r}")
        if plant_kwargs is not None and (not isinstance(plant_kwargs, dict) or {"seed", "sample_period"} & set(plant_kwargs)):
            raise ValueError("plant_kwargs: need a dict of plant arguments other than seed and sample_period (the environment sets those)")
        plant_kwargs = dict(plant_kwargs or {})
        _randomizable("randomize", randomize, plant, plant_kwargs)
        if twin_params is not None:
            if plant != "twin":
                raise ValueError(f"twin_params: a parameter file only with plant='twin', got plant={plant!r}")
            if "config" in plant_kwargs or "params" in plant_kwargs:
                raise ValueError("twin_params: give the parameter file or plant_kwargs' config/params, not both")
            from bha.twin.twin_params import ModelConfig, load_params

            plant_kwargs["config"] = ModelConfig(params=load_params(os.fspath(twin_params)))  # ValueError naming the file
        self.plant_kwargs = plant_kwargs  # the vector env builds its batch from the same
        from bha.learning.targets import load_targets
        from bha.twin.plants import make_plant
        from bha.twin.ranges import ActuationRanges
        from bha.twin.twin_params import PA_PER_BAR

        self.plant_name, self.action_kind = plant, action
        self.tolerance = float(tolerance)
        self.terminate_on_success = bool(terminate_on_success)
        self.render_mode, self.width, self.height = render_mode, int(width), int(height)
        self.plant = make_plant(plant, seed=0, sample_period=sample_period, **plant_kwargs)
        ranges = getattr(self.plant, "ranges", None)  # the CC plant's own; the twin's are the packaged measurement
        self.ranges = ranges if ranges is not None else ActuationRanges.load()
        self.box: ActionBox = length_box(self.ranges) if action == "length" else pressure_box(self.plant.geometry.pressure_max_per_bellow)
        sets = load_targets()  # the packaged models/targets.json
        self.targets: NDArray[np.float64] = {"grid": sets.targets, "inside": sets.inside, "outside": sets.outside}[target_set]
        self.metadata = {**self.metadata, "render_fps": 1.0 / self.plant.sample_period}

        self.action_space = spaces.Box(-1.0, 1.0, (9,), np.float32)
        low, high = np.zeros(9), np.full(9, MAX_LENGTH)
        if plant == "twin":  # chamber gauge pressures [bar]: from vacuum to twice the largest supply pressure
            p_atm = self.plant.pneumatics.params.p_atm / PA_PER_BAR
            low = np.concatenate([low, np.full(9, -p_atm)])
            high = np.concatenate([high, np.full(9, 2.0 * max(self.plant.geometry.pressure_max))])
        position = spaces.Box(-MAX_POSITION, MAX_POSITION, (3,), np.float64)
        self.observation_space = spaces.Dict(
            {"observation": spaces.Box(low, high, dtype=np.float64), "achieved_goal": position, "desired_goal": position}
        )
        self._target: NDArray[np.float64] | None = None
        self._last = None  # the plant's last Observation
        self._view: Any = None
        self.randomize = _scope(randomize)  # False, "all" (True) or "runtime"
        self.nominal_plant = self.plant  # a randomised episode's twin is built from it; the others run on it
        self.parameters: dict[str, Any] = {}  # the episode's uncertain parameters (bha.twin.uncertain), twin only

    # ---- gymnasium API --------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[dict[str, NDArray[np.float64]], dict[str, Any]]:
        super().reset(seed=seed)
        options = dict(options or {})
        randomize = reset_options(options, self.randomize, self.plant_name, self.plant_kwargs)
        if "target" in options:
            target = _position(options["target"], "options['target']")
        else:
            target = self.targets[int(self.np_random.integers(len(self.targets)))].copy()
        noise_seed = int(self.np_random.integers(2**63))
        info: dict[str, Any] = {}
        if randomize:  # drawn after the target and noise seed: a seed's targets do not depend on randomize
            from bha.twin.uncertain import draw

            plant, self.parameters = draw(self.np_random, self.nominal_plant, randomize)
            info["parameters"] = dict(self.parameters)
        else:
            plant = self.nominal_plant
            if self.plant_name == "twin" and (not self.parameters or plant is not self.plant):
                from bha.twin.uncertain import factors, nominal

                self.parameters = nominal(plant, factors())
        self.plant = plant
        self.plant.reseed(noise_seed)
        self._target = target
        self._last = self.plant.reset()
        return self._observation(), {**self._info(), **info}

    def step(self, action: ArrayLike) -> tuple[dict[str, NDArray[np.float64]], float, bool, bool, dict[str, Any]]:
        if self._target is None:
            raise gym.error.ResetNeeded("step: call reset() before the first step")
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (9,) or not np.all(np.isfinite(a)):
            raise ValueError(f"action: need 9 finite values in [-1, 1], got shape {a.shape}{'' if a.shape != (9,) else ' with NaN/inf'}")
        command = self.box.to_command(a)
        if self.action_kind == "length":
            self._last = self.plant.step(command)
        else:
            self._last = self.plant.hold_pressure(command, self.plant.sample_period)
        distance = self._distance()
        terminated = self.terminate_on_success and distance < self.tolerance
        return self._observation(), -distance, terminated, False, self._info(distance)

    def compute_reward(self, achieved_goal: ArrayLike, desired_goal: ArrayLike, info: Any = None) -> NDArray[np.float64] | float:
        """-||achieved - desired|| [m] over the last axis (HER relabelling); the step reward for the step's goals."""
        d = -np.linalg.norm(np.asarray(achieved_goal, dtype=np.float64) - np.asarray(desired_goal, dtype=np.float64), axis=-1)
        return float(d) if np.ndim(d) == 0 else d

    def compute_terminated(self, achieved_goal: ArrayLike, desired_goal: ArrayLike, info: Any = None) -> NDArray[np.bool_] | bool:
        """Whether the goals end an episode (over the last axis): within ``tolerance`` if
        ``terminate_on_success``, else never (a continuing task)."""
        return _terminated(achieved_goal, desired_goal, self.tolerance, self.terminate_on_success)

    def compute_truncated(self, achieved_goal: ArrayLike, desired_goal: ArrayLike, info: Any = None) -> NDArray[np.bool_] | bool:
        """Never from the goals: the time limit is the registry's (``max_episode_steps``)."""
        shape = np.shape(np.asarray(achieved_goal))[:-1]
        return False if shape == () else np.zeros(shape, dtype=bool)

    def render(self) -> NDArray[np.uint8] | None:
        if self.render_mode is None:
            return None
        if self._target is None:
            raise gym.error.ResetNeeded("render: call reset() before the first frame")
        if self._view is None:
            from bha.gym.render import CCView, TwinView

            if self.plant_name == "twin":
                self._view = TwinView(self.plant, self.width, self.height)
            else:
                from bha.twin.reach import max_reach

                self._view = CCView(self.plant, self.width, self.height, max_reach(self.ranges, self.plant.geometry))
        palm = np.asarray(self._last.x, dtype=np.float64)
        if self.plant_name == "twin":  # this episode's twin (a randomised one is another plant than the view's)
            return self._view.frame(self._target, palm, self.plant.data.qpos)
        return self._view.frame(self._target, palm)

    def __getstate__(self) -> dict[str, Any]:
        # The renderer holds an OpenGL context (and modules); drop it, render() rebuilds it on the next frame.
        state = self.__dict__.copy()
        state["_view"] = None
        return state

    def close(self) -> None:
        if self._view is not None:
            self._view.close()
            self._view = None

    # ---- internals ------------------------------------------------------------------------------------
    def _distance(self) -> float:
        return float(np.linalg.norm(np.asarray(self._last.x, dtype=np.float64) - self._target))

    def _observation(self) -> dict[str, NDArray[np.float64]]:
        obs = self._last
        parts = [np.asarray(obs.q, dtype=np.float64)]
        if self.plant_name == "twin":
            parts.append(np.asarray(obs.extra["pressure"], dtype=np.float64))
        return {
            "observation": np.concatenate(parts),
            "achieved_goal": np.array(obs.x, dtype=np.float64),
            "desired_goal": self._target.copy(),
        }

    def _info(self, distance: float | None = None) -> dict[str, Any]:
        d = self._distance() if distance is None else distance
        return {"distance": d, "is_success": bool(d < self.tolerance), "saturated": bool(self._last.saturated), "time": float(self._last.t)}


def _terminated(achieved: ArrayLike, desired: ArrayLike, tolerance: float, on_success: bool) -> NDArray[np.bool_] | bool:
    d = np.linalg.norm(np.asarray(achieved, dtype=np.float64) - np.asarray(desired, dtype=np.float64), axis=-1)
    t = (d < tolerance) & on_success
    return bool(t) if np.ndim(t) == 0 else t


def reset_options(options: dict[str, Any], default: bool | str, plant: str, plant_kwargs: dict[str, Any]) -> bool | str:
    """Check reset's ``options`` (keys target, randomize); this episode's randomisation: False, "all" or
    "runtime" (bha.twin.uncertain.draw's scopes)."""
    unknown = sorted(set(options) - {"target", "randomize"})
    if unknown:
        raise ValueError(f"options: unknown key(s) {unknown}; the options are 'target' and 'randomize'")
    randomize = options.get("randomize", default)
    _randomizable("options['randomize']", randomize, plant, plant_kwargs)
    return _scope(randomize)


def _scope(value: bool | str) -> bool | str:
    """True -> "all", False -> False; the scope names (checked by _randomizable) as they are."""
    if isinstance(value, str):
        return value
    return "all" if value else False


def _randomizable(name: str, value: Any, plant: str, plant_kwargs: dict[str, Any]) -> None:
    if not (isinstance(value, (bool, np.bool_)) or value in ("all", "runtime")):
        raise ValueError(f"{name}: need True (= 'all'), 'runtime' or False, got {value!r}")
    if value and plant != "twin":
        raise ValueError(f"{name}: domain randomisation needs plant='twin' (the CC plant has no uncertain physical parameters)")
    if value and value != "runtime" and "model" in plant_kwargs:
        raise ValueError(f"{name}: not with plant_kwargs['model'] (a randomised twin compiles its own model; 'runtime' keeps it)")


def _choice(name: str, value: Any, choices: tuple[str, ...]) -> None:
    if value not in choices:
        raise ValueError(f"{name}: choose one of {', '.join(choices)}, got {value!r}")


def _position(value: ArrayLike, name: str) -> NDArray[np.float64]:
    try:
        x = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: not a position ({exc})") from None
    if x.shape != (3,) or not np.all(np.isfinite(x)):
        raise ValueError(f"{name}: need 3 finite coordinates [m], got shape {x.shape}")
    if np.any(np.abs(x) > MAX_POSITION):
        raise ValueError(f"{name}: coordinates must lie within {MAX_POSITION} m of the base, got {x.tolist()}")
    return x

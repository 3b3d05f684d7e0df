"""Online goal babbling, eq. (3) of Sec. III-A, with the defaults of Table II.

One sample t:

1. the exploration (eqs. 4, 8) yields a target psi*_t, or a go-home command q*_t;
2. goal-directed: q*_t = g(psi*_t) + E_t(psi*_t)                                    (3)
   (E_t the structured variation of eq. 9);
3. the plant executes q*_t for one sample period and reports the *measured* (q_t, x_t);
4. weight w_t = w_dir * w_eff (eqs. 5-7; w_eff alone for go-home samples);
5. the local-linear map takes one gradient step on w_t ||q_t - g(psi_t)||^2 at psi_t = psi(x_t),
   inserting a prototype first if psi_t is at least d from all (Sec. III-D).

Learning uses q_t, never q*_t (Sec. III-A): the command may be unreachable or not yet reached.

Every draw comes from one numpy Generator created from ``seed`` (exploration and perturbation get
independent child streams), so the same seed gives identical numbers on a deterministic plant.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Callable, Iterable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from bha.learning.averaging import ParameterAverage
from bha.learning.hull import FlatHullError
from bha.learning.observed import ObservedRanges
from bha.learning.range_aware import RESERVOIR, RangeAwareMap, RangeAwareSettings
from bha.learning.regressor import Regressor
from bha.learning.paths import GOAL, Exploration
from bha.learning.perturbation import Perturbation
from bha.learning.plant import Observation, Plant
from bha.learning.weights import sample_weight
from bha.learning.workspace import psi_point


@dataclass(frozen=True)
class BabblingConfig:
    """Parameters of exploration and learning; the defaults are Table II of the paper."""

    delta_psi: float = 0.01  # target step width delta_psi [psi units: m and rad], Table II
    delta_q: float = 0.002  # posture step width delta_q [m], Table II
    p_home: float = 0.1  # go-home probability p_home, Table II
    sigma: float = 0.0025  # perturbation amplitude sigma of A_t [m per psi unit], Table II
    sigma_b: float = 0.005  # perturbation amplitude sigma^(b) of b_t [m], Table II
    sigma_delta_ratio: float = 0.1  # sigma_Delta = 0.1 sigma, Table II
    sigma_delta_b_ratio: float = 0.1  # sigma_Delta^(b) = 0.1 sigma^(b), Table II
    radius: float = 0.1  # local learning distance d [psi units], Table II
    rate: float = 0.05  # learning rate eta, Table II
    # --- options beyond the paper, all off by default ---------------------------------------------
    # Upper bound on w_t (None = paper: unbounded). w_eff can be large for tiny noisy posture steps.
    max_weight: float | None = None
    # Learning-rate schedule (None = paper: constant eta). eta_t = max(rate_floor,
    # eta * 0.5 ** (t / rate_half_life)); trades the ongoing adaptivity the paper relies on under
    # nonstationarity (Sec. V) for less end-of-run fluctuation.
    rate_half_life: float | None = None
    rate_floor: float = 0.0
    # Regressor of g (bha.learning.regressor; "llm" = paper: gradient step of Sec. III-D; "rls" = the same
    # local-linear map, each local model fitted by recursive least squares, bha.learning.rls).
    regressor: str = "llm"
    # beta of bha.learning.rls [-] per fully responsible sample; 0.97 gave the lowest 5-seed mean at 90k on the
    # CC plant among 0.90-0.995 (learning/README.md, "Alternatives")
    rls_forgetting: float = 0.97
    rls_prior: float = 1.0  # initial P_k = prior I of bha.learning.rls
    # Deploy the tail average of the map's parameters over the last fraction c of the updates
    # (bha.learning.averaging; None = paper: the babbling map itself is evaluated, fed back and saved).
    average: float | None = None
    # Deploy g's commands moved into the ranges observed so far, with a forward model fitted to the
    # executed samples (bha.learning.range_aware; False = paper: commands outside Q are projected by the plant).
    range_aware: bool = False
    # how (bha.learning.range_aware.RangeAwareSettings, checked on seeds 5-7 by studies.range_selection,
    # learning/README.md "Range-aware commands, second version"): executed samples kept, postures per forward fit, damping lam, trust radius (x the fit's
    # neighbourhood radius), Gauss-Newton steps, hull shrink (x the length spread)
    range_reservoir: int = RESERVOIR
    range_neighbours: int = RangeAwareSettings.neighbours
    range_damping: float = RangeAwareSettings.damping
    range_trust: float = RangeAwareSettings.trust
    range_iterations: int = RangeAwareSettings.iterations
    range_shrink: float = RangeAwareSettings.shrink

    def __post_init__(self) -> None:
        for name in ("delta_psi", "delta_q", "radius", "rate"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name}: need a finite value > 0, got {v!r}")
        for name in ("sigma", "sigma_b", "sigma_delta_ratio", "sigma_delta_b_ratio"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f"{name}: need a finite value >= 0, got {v!r}")
        # numeric bounds: a step beyond eta = 1 overshoots the error it corrects (diverges); perturbations
        # beyond 1 m exceed every bellow's length; below d = 1e-6 (a micrometre) every sample is a prototype
        # and (psi / d)^2 overflows for d -> 1e-300
        for name, hi in (("rate", 1.0), ("rate_floor", 1.0), ("sigma", 1.0), ("sigma_b", 1.0)):
            if getattr(self, name) > hi:
                raise ValueError(f"{name}: need a value <= {hi:g}, got {getattr(self, name)!r}")
        from bha.learning.llm import RADIUS_MIN

        if self.radius < RADIUS_MIN:
            raise ValueError(f"radius: need d >= {RADIUS_MIN:g} psi units, got {self.radius!r}")
        if not (0.0 <= self.p_home <= 1.0):
            raise ValueError(f"p_home: need a probability in [0, 1], got {self.p_home!r}")
        if self.max_weight is not None and not (math.isfinite(self.max_weight) and self.max_weight > 0):
            raise ValueError(f"max_weight: need None or a finite value > 0, got {self.max_weight!r}")
        if self.rate_half_life is not None and not (math.isfinite(self.rate_half_life) and self.rate_half_life > 0):
            raise ValueError(f"rate_half_life: need None or a finite number of samples > 0, got {self.rate_half_life!r}")
        if not (math.isfinite(self.rate_floor) and self.rate_floor >= 0):
            raise ValueError(f"rate_floor: need a finite value >= 0, got {self.rate_floor!r}")
        from bha.learning.regressor import REGRESSORS

        if self.regressor not in REGRESSORS:
            raise ValueError(f"regressor: unknown kind {self.regressor!r}; choose one of {', '.join(REGRESSORS)}")
        if not (math.isfinite(self.rls_forgetting) and 0.0 < self.rls_forgetting <= 1.0):
            raise ValueError(f"rls_forgetting: need 0 < beta <= 1, got {self.rls_forgetting!r}")
        if not (math.isfinite(self.rls_prior) and self.rls_prior > 0):
            raise ValueError(f"rls_prior: need a finite value > 0, got {self.rls_prior!r}")
        if self.average is not None and not (math.isfinite(self.average) and 0.0 < self.average <= 1.0):
            raise ValueError(f"average: need None or a fraction 0 < c <= 1, got {self.average!r}")
        self.range_settings()  # raises ValueError naming a bad range_* field
        if int(self.range_reservoir) != self.range_reservoir or self.range_reservoir <= self.range_neighbours:
            raise ValueError(f"range_reservoir: need an integer > range_neighbours ({self.range_neighbours}), got {self.range_reservoir!r}")

    def range_settings(self) -> RangeAwareSettings:
        """The range-aware deployment's settings (bha.learning.range_aware)."""
        try:
            return RangeAwareSettings(self.range_neighbours, self.range_damping, self.range_trust, self.range_iterations, self.range_shrink)
        except ValueError as exc:
            raise ValueError(f"range_{exc}") from None

    def make_regressor(self, center: ArrayLike, offset: ArrayLike) -> "Regressor":
        """The configured inverse estimate, constant ``offset`` with its first local model at ``center``."""
        from bha.learning.regressor import make_regressor

        options = {"forgetting": self.rls_forgetting, "prior": self.rls_prior} if self.regressor == "rls" else {}
        return make_regressor(self.regressor, center, offset, self.radius, **options)

    def rate_at(self, t: int) -> float:
        """Learning rate of sample t: eta (paper), or the optional schedule."""
        if self.rate_half_life is None:
            return self.rate
        return max(self.rate_floor, self.rate * 0.5 ** (t / self.rate_half_life))

    def to_dict(self) -> dict[str, object]:
        return asdict(self)


@dataclass
class BabblingStats:
    """Counters of a run (diagnostics)."""

    samples: int = 0
    home_samples: int = 0
    saturated: int = 0
    weight_sum: float = 0.0
    history_x: list[NDArray[np.float64]] = field(default_factory=list)  # every record_every-th x_t


class GoalBabbler:
    """Online goal babbling on a plant (eq. 3).

    Args:
        plant: anything satisfying :class:`bha.learning.plant.Plant`.
        targets_psi: (K, 3) the representative targets psi(X*).
        config: exploration and learning parameters (Table II).
        seed: seed of the run's generator (or pass ``rng``).
        rng: an explicit generator (overrides ``seed``).
        record_every: keep every n-th observed effector position in ``stats.history_x`` (0 = none).
    """

    def __init__(
        self,
        plant: Plant,
        targets_psi: ArrayLike,
        config: BabblingConfig = BabblingConfig(),
        seed: int = 0,
        rng: np.random.Generator | None = None,
        record_every: int = 0,
    ) -> None:
        if not isinstance(plant, Plant):
            raise ValueError("plant: does not satisfy bha.learning.plant.Plant (reset/step/settle, sample_period, q_home)")
        if rng is None:
            rng = np.random.default_rng(seed)
        if not isinstance(rng, np.random.Generator):
            raise ValueError("rng: need a numpy.random.Generator")
        if record_every < 0:
            raise ValueError(f"record_every: need >= 0, got {record_every}")
        self.plant = plant
        self.config = config
        self.record_every = int(record_every)
        rng_path, rng_noise = rng.spawn(2)
        rng_reservoir = rng.spawn(1)[0] if config.range_aware else None  # a third stream: babbling's two are unchanged
        obs = plant.reset()
        self.q_home = np.asarray(plant.q_home, dtype=np.float64).copy()
        self.psi_home = psi_point(obs.x)
        self._llm = config.make_regressor(self.psi_home, self.q_home)  # the inverse estimate g (bha.learning.regressor)
        self._pending: tuple | None = None  # the last sample's update, applied with the next prediction (see llm)
        self._average = None if config.average is None else ParameterAverage(config.average)
        self._samples = ObservedRanges(self.q_home.size, config.range_reservoir, rng_reservoir) if rng_reservoir is not None else None
        self.exploration = Exploration(
            targets_psi, self.psi_home, self.q_home, config.delta_psi, config.delta_q, config.p_home, rng_path
        )
        m, n = self.q_home.size, 3
        self.perturbation = Perturbation(
            m,
            n,
            config.sigma,
            config.sigma_delta_ratio * config.sigma,
            config.sigma_b,
            config.sigma_delta_b_ratio * config.sigma_b,
            rng_noise,
        )
        self.learning = True  # switch off to keep exploring without adapting g (Sec. V-B "learning off")
        self.t = 0
        self.stats = BabblingStats()
        self._prev_q_star: NDArray[np.float64] = self.q_home.copy()
        self._prev_target: NDArray[np.float64] | None = None
        self._prev_psi = self.psi_home
        self._prev_q = np.asarray(obs.q, dtype=np.float64)

    @property
    def llm(self) -> "Regressor":
        """The inverse estimate g, with every sample so far learned (a pending update is applied first)."""
        self._apply_pending()
        return self._llm

    @property
    def estimate(self) -> "Regressor":
        """The inverse estimate to deploy (evaluate, feed back, save): :attr:`llm`, or its parameter
        average when ``config.average`` is set (bha.learning.averaging), with range-aware commands when
        ``config.range_aware`` is (bha.learning.range_aware)."""
        g = self.llm
        if self._average is not None:
            g = self._average.apply(g)  # type: ignore[arg-type]
        s = self._samples
        if s is not None and len(s.q) > self.config.range_neighbours:  # enough samples for one forward fit
            try:
                return RangeAwareMap(g, s.q, s.x, s.hull_points(), s.spread(), self.config.range_settings())  # type: ignore[return-value]
            except FlatHullError:  # the postures span no volume yet: no observed ranges to move commands into
                return g
        return g

    def _apply_pending(self) -> None:
        if self._pending is not None:
            pending, self._pending = self._pending, None
            self._llm.update_unchecked(*pending)
            self._learned()

    def _learned(self) -> None:
        """After each applied update: average it in (when averaging)."""
        if self._average is not None:
            self._average.update(self._llm)  # type: ignore[arg-type]

    @llm.setter
    def llm(self, value: "Regressor") -> None:
        self._llm, self._pending = value, None
        if self._average is not None:
            self._average.reset()

    def step(self) -> Observation:
        """One sample of goal babbling (eq. 3); returns the plant's observation.

        The update on this sample's (psi_t, q_t) is applied at the start of the next step, in one pass
        with the next prediction (``update_predict``), or whenever :attr:`llm` is read: the same
        sequence of updates and predictions, so the same numbers (to round-off), at one pass over the
        local models per sample instead of two.
        """
        mode, v = self.exploration.next(self._prev_q_star)
        if mode == GOAL:
            target: NDArray[np.float64] | None = v
            pending, self._pending = self._pending, None
            if pending is None:
                g = self._llm.predict_unchecked(v)
            else:
                g = self._llm.update_predict(*pending, v)
                self._learned()
            q_star = g + self.perturbation(v)
        else:
            target = None
            q_star = v
            self._apply_pending()
            self.stats.home_samples += 1
        obs = self.plant.step(q_star)
        self.perturbation.step()
        psi_t = psi_point(obs.x)
        q_t = np.asarray(obs.q, dtype=np.float64)
        if self.learning:
            w = sample_weight(target, self._prev_target, psi_t, self._prev_psi, q_t, self._prev_q)
            if self.config.max_weight is not None and w > self.config.max_weight:
                w = self.config.max_weight
            rate = self.config.rate if self.config.rate_half_life is None else self.config.rate_at(self.t)
            self._pending = (psi_t, q_t, w, rate)
            self.stats.weight_sum += w
            if self._samples is not None:
                self._samples.append(q_t, np.asarray(obs.x, dtype=np.float64), mode != GOAL)
        self._prev_target = target
        self._prev_psi = psi_t
        self._prev_q = q_t
        self._prev_q_star = q_star
        self.t += 1
        self.stats.samples += 1
        self.stats.saturated += bool(obs.saturated)
        if self.record_every and self.t % self.record_every == 0:
            self.stats.history_x.append(np.asarray(obs.x, dtype=np.float64).copy())
        return obs

    def resume(self, seconds: float = 20.0) -> None:
        """Re-establish the babbling posture after an interruption (e.g. an evaluation).

        The plant is settled at the last babbling command, and that observation becomes the
        reference (psi_{t-1}, q_{t-1}) of the next weight, so the evaluation's movements never
        enter eqs. (5)-(6).
        """
        obs = self.plant.settle(self._prev_q_star, seconds=seconds)
        self._prev_psi = psi_point(obs.x)
        self._prev_q = np.asarray(obs.q, dtype=np.float64)

    def retarget(self, targets_psi: ArrayLike, psi_home: ArrayLike, q_home: ArrayLike) -> None:
        """New representative targets psi(X*) (K, 3), home psi_home (3,) and home posture q_home (m,)
        for a changed body (e.g. growth, Sec. V-C). The current movement goes on to its endpoint; the
        next goal-directed phase starts from the new home and picks among the new targets."""
        t = np.asarray(targets_psi, dtype=np.float64)
        if t.shape != self.exploration.targets.shape or not np.all(np.isfinite(t)):
            raise ValueError(f"targets_psi: need a finite {self.exploration.targets.shape} array, got shape {t.shape}")
        ph, qh = (np.asarray(v, dtype=np.float64) for v in (psi_home, q_home))
        if ph.shape != (3,) or qh.shape != self.q_home.shape:
            raise ValueError(f"psi_home, q_home: need shapes (3,) and {self.q_home.shape}, got {ph.shape} and {qh.shape}")
        self.exploration.targets = t
        self.exploration.psi_home = self.psi_home = ph
        self.exploration.q_home = self.q_home = qh

    # -- state capture (resumable runs) -------------------------------------------------------------
    def state_dict(self) -> dict[str, object]:
        """Everything that determines the learner's future, as arrays + JSON scalars.

        Includes the map, the exploration and perturbation (with their rng streams), the previous
        sample's values the next weight depends on, t and the statistics. The plant's state is not
        included: capture it with the plant's own ``get_state()``.
        """
        from bha.learning.state import optional_array

        st = self.stats
        hist = np.array(st.history_x, dtype=np.float64).reshape(-1, 3)
        return {
            "format": _STATE_FORMAT,
            "config": self.config.to_dict(),
            "record_every": self.record_every,
            "learning": bool(self.learning),
            "t": int(self.t),
            "stats": {
                "samples": int(st.samples),
                "home_samples": int(st.home_samples),
                "saturated": int(st.saturated),
                "weight_sum": float(st.weight_sum),
                "history_x": hist,
            },
            "q_home": self.q_home.copy(),
            "psi_home": np.array(self.psi_home, dtype=np.float64),
            "prev_q_star": self._prev_q_star.copy(),
            "prev_target": optional_array(self._prev_target),
            "prev_psi": np.array(self._prev_psi, dtype=np.float64),
            "prev_q": self._prev_q.copy(),
            "llm": self.llm.state_dict(),
            "average": None if self._average is None else self._average.state_dict(),
            "samples": None if self._samples is None else self._samples.state_dict(),
            "exploration": self.exploration.state_dict(),
            "perturbation": self.perturbation.state_dict(),
        }

    def load_state_dict(self, state: dict[str, object]) -> None:
        """Restore a state from :meth:`state_dict`; the babbler must have the same config and targets.

        Raises ValueError when the state was taken with another configuration.
        """
        from bha.learning.state import as_float_array, require

        keys = ("format", "config", "record_every", "learning", "t", "stats", "q_home", "psi_home", "prev_q_star",
                "prev_target", "prev_psi", "prev_q", "llm", "exploration", "perturbation")
        st = require(state, keys, "GoalBabbler")
        if st["format"] != _STATE_FORMAT:
            raise ValueError(f"state: not a {_STATE_FORMAT} state (format {st['format']!r})")
        saved = dict(st["config"])  # type: ignore[arg-type]
        if not saved.get("range_aware"):  # states from before the range_* settings (issue 23) did not deploy range-aware
            saved.update({k: v for k, v in self.config.to_dict().items() if k.startswith("range_") and k not in saved})
        if _jsonish(saved) != _jsonish(self.config.to_dict()):
            raise ValueError(f"state: babbling config {st['config']} differs from this babbler's {self.config.to_dict()}")
        m = self.q_home.size
        stats = require(st["stats"], ("samples", "home_samples", "saturated", "weight_sum", "history_x"), "BabblingStats")
        self._pending = None
        self._llm.load_state_dict(st["llm"])  # type: ignore[arg-type]
        if self._average is not None:
            self._average.load_state_dict(state["average"])  # type: ignore[arg-type]
        if self._samples is not None:
            self._samples.load_state_dict(state["samples"])  # type: ignore[arg-type]
        self.exploration.load_state_dict(st["exploration"])  # type: ignore[arg-type]
        self.perturbation.load_state_dict(st["perturbation"])  # type: ignore[arg-type]
        self.record_every = int(st["record_every"])  # type: ignore[arg-type]
        self.learning = bool(st["learning"])
        self.t = int(st["t"])  # type: ignore[arg-type]
        hist = np.array(stats["history_x"], dtype=np.float64).reshape(-1, 3)
        self.stats = BabblingStats(
            samples=int(stats["samples"]),
            home_samples=int(stats["home_samples"]),
            saturated=int(stats["saturated"]),
            weight_sum=float(stats["weight_sum"]),
            history_x=[row.copy() for row in hist],
        )
        self.q_home = as_float_array(st["q_home"], "q_home", (m,))
        self.psi_home = as_float_array(st["psi_home"], "psi_home", (3,))
        self.exploration.psi_home = self.psi_home
        self._prev_q_star = as_float_array(st["prev_q_star"], "prev_q_star", (m,))
        self._prev_target = None if st["prev_target"] is None else as_float_array(st["prev_target"], "prev_target", (3,))
        self._prev_psi = as_float_array(st["prev_psi"], "prev_psi", (3,))
        self._prev_q = as_float_array(st["prev_q"], "prev_q", (m,))


_STATE_FORMAT = "bha-goal-babbling-state-v1"


def _jsonish(v: object) -> object:
    """Config dicts compared as JSON would store them (tuples as lists)."""
    if isinstance(v, dict):
        return {k: _jsonish(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonish(x) for x in v]
    return v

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
from typing import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from learning.llm import LocalLinearMap
from learning.paths import GOAL, Exploration
from learning.perturbation import Perturbation
from learning.plant import Observation, Plant
from learning.weights import sample_weight
from learning.workspace import psi_point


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

    def __post_init__(self) -> None:
        for name in ("delta_psi", "delta_q", "radius", "rate"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name}: need a finite value > 0, got {v!r}")
        for name in ("sigma", "sigma_b", "sigma_delta_ratio", "sigma_delta_b_ratio"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f"{name}: need a finite value >= 0, got {v!r}")
        if not (0.0 <= self.p_home <= 1.0):
            raise ValueError(f"p_home: need a probability in [0, 1], got {self.p_home!r}")
        if self.max_weight is not None and not (math.isfinite(self.max_weight) and self.max_weight > 0):
            raise ValueError(f"max_weight: need None or a finite value > 0, got {self.max_weight!r}")
        if self.rate_half_life is not None and not (math.isfinite(self.rate_half_life) and self.rate_half_life > 0):
            raise ValueError(f"rate_half_life: need None or a finite number of samples > 0, got {self.rate_half_life!r}")
        if not (math.isfinite(self.rate_floor) and self.rate_floor >= 0):
            raise ValueError(f"rate_floor: need a finite value >= 0, got {self.rate_floor!r}")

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
        plant: anything satisfying :class:`learning.plant.Plant`.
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
            raise ValueError("plant: does not satisfy learning.plant.Plant (reset/step/settle, sample_period, q_home)")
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
        obs = plant.reset()
        self.q_home = np.asarray(plant.q_home, dtype=np.float64).copy()
        self.psi_home = psi_point(obs.x)
        self.llm = LocalLinearMap(self.psi_home, self.q_home, radius=config.radius)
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

    def step(self) -> Observation:
        """One sample of goal babbling (eq. 3); returns the plant's observation."""
        mode, v = self.exploration.next(self._prev_q_star)
        if mode == GOAL:
            target: NDArray[np.float64] | None = v
            q_star = self.llm.predict_unchecked(v) + self.perturbation(v)
        else:
            target = None
            q_star = v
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
            self.llm.update_unchecked(psi_t, q_t, w, rate)
            self.stats.weight_sum += w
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

    def run(
        self,
        samples: int,
        eval_every: int = 9000,
        hook: Callable[[int, "GoalBabbler"], None] | None = None,
        progress: Callable[[int], None] | None = None,
    ) -> None:
        """Run ``samples`` samples; call ``hook(t, self)`` at t = 0, every ``eval_every`` and at the end.

        After each hook call except the last the plant is :meth:`resume` d, so a hook may move the
        plant freely (evaluations, Sec. IV-A: "learning was interrupted").
        """
        if int(samples) != samples or samples < 0:
            raise ValueError(f"samples: need an integer >= 0, got {samples}")
        if int(eval_every) != eval_every or eval_every < 1:
            raise ValueError(f"eval_every: need an integer >= 1, got {eval_every}")
        end = self.t + int(samples)
        if hook is not None:
            hook(self.t, self)
            if self.t < end:
                self.resume()
        while self.t < end:
            stop = min(end, (self.t // eval_every + 1) * eval_every)
            while self.t < stop:
                self.step()
            if progress is not None:
                progress(self.t)
            if hook is not None:
                hook(self.t, self)
                if self.t < end:
                    self.resume()

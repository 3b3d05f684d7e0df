"""Cartesian feedback control on top of the learned inverse estimate (Sec. IV-C).

    x^*_0 = x*,   x^*_t = x^*_{t-1} + alpha * e_{t-1},   e_t = x* - x_t,   q*_t = g(psi(x^*_t))

The paper's protocol per target (the default): q* = g(psi(x*)) is held for 5 s (feedforward), then
the loop runs at the plant's sample rate (5 Hz) for 15 s with alpha = 0.02, 20 s in total like every
other evaluation.

Choice of the gain at 5 Hz. With a well-learned g, f(g(psi(x^))) ~ x^ locally, so on a plant that
settles within one sample (the CC plant) the error obeys e_{t+1} = (1 - alpha k) e_t with a local
gain k ~ 1: stable for 0 < alpha k < 2, residual (1 - alpha)^75 after 75 steps (15 s at 5 Hz), i.e.
22 % of the feedforward error at alpha = 0.02, 2 % at 0.05, 0.04 % at 0.1. On a slow plant (real
BHA, MuJoCo twin: up to 20 s to equilibrium, Sec. II-B) the loop sees lengths that have not
settled; an integrator in series with a lag of time constant tau stays well damped only for
alpha k <~ T / tau (T = 0.2 s), which is why the paper's 0.02 is small. So: 0.02 (paper) is the
default and safe on slow plants; on the instant CC plant 0.1 removes practically all of the
remaining error within the 15 s (measured side by side by ``bha babble --alpha ...``).

Divergence (the loop is not guaranteed to converge if g cannot move the effector towards the
error, Sec. IV-C): a target's loop is stopped and reported as diverged when its error exceeds
``divergence_factor`` times max(initial error, ``divergence_floor``), or when the virtual target
has been shifted more than ``max_shift`` from x*. A diverged target falls back, for the rest of its
time, to the command that gave the smallest error observed so far (the feedforward command if
nothing was better).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from bha.learning.evaluation import Reached, _targets
from bha.learning.llm import LocalLinearMap
from bha.learning.plant import Plant
from bha.learning.workspace import psi, psi_inverse


@dataclass(frozen=True)
class FeedbackConfig:
    """Protocol of Sec. IV-C; defaults are the paper's."""

    feedforward_s: float = 5.0  # [s] hold g(psi(x*)) before the loop starts, Sec. IV-C
    feedback_s: float = 15.0  # [s] loop duration at the plant's rate, Sec. IV-C
    alpha: float = 0.02  # integral gain per sample, Sec. IV-C
    divergence_factor: float = 2.0  # error growth (x initial) that counts as divergence
    divergence_floor: float = 0.01  # [m] initial error below this is taken as this (tiny errors)
    max_shift: float = 0.2  # [m] largest admissible ||x^* - x*||
    # Where the integrator acts: "cartesian" (paper: x^_t = x^_{t-1} + alpha e_{t-1}, q* = g(psi(x^))) or
    # "psi" (psi^_t = psi^_{t-1} + alpha (psi(x*) - psi(x_{t-1})), q* = g(psi^)), a diagnosis option.
    space: str = "cartesian"

    def __post_init__(self) -> None:
        for name in ("feedforward_s", "feedback_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name}: need a finite duration >= 0 s, got {v!r}")
        for name in ("alpha", "divergence_factor", "divergence_floor", "max_shift"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name}: need a finite value > 0, got {v!r}")
        # bounds: a gain beyond 1 per sample overshoots the error it integrates; a phase beyond an hour
        # (720x the paper's) would hold the run for days on the twin
        if self.alpha > 1.0:
            raise ValueError(f"alpha: need a gain <= 1 per sample, got {self.alpha!r}")
        for name in ("feedforward_s", "feedback_s"):
            if getattr(self, name) > 3600.0:
                raise ValueError(f"{name}: need a duration <= 3600 s, got {getattr(self, name)!r}")
        if self.space not in ("cartesian", "psi"):
            raise ValueError(f"space: choose cartesian or psi, got {self.space!r}")

    def to_dict(self) -> dict[str, float]:
        return asdict(self)


@dataclass(frozen=True)
class FeedbackResult:
    """Outcome per target: the final reached state and diagnostics.

    Attributes:
        reached: final x, q and the last command q* per target.
        feedforward: the state after the feedforward phase (what evaluation without feedback sees).
        diverged: (N,) bool, the loop was stopped for divergence.
        steps: number of feedback samples per target.
    """

    reached: Reached
    feedforward: Reached
    diverged: NDArray[np.bool_]
    steps: int


def _shift(x_hat: NDArray[np.float64], x_star: NDArray[np.float64], x: NDArray[np.float64], config: FeedbackConfig) -> NDArray[np.float64]:
    """One integrator step of the virtual target (..., 3) [m]: in Cartesian space (paper) or in psi."""
    if config.space == "cartesian":
        return x_hat + config.alpha * (x_star - x)
    return psi_inverse(psi(x_hat) + config.alpha * (psi(x_star) - psi(x)))


def feedback_steps(config: FeedbackConfig, sample_period: float) -> int:
    """Feedback samples in ``feedback_s`` at the plant's rate (15 s at 5 Hz -> 75)."""
    if not (math.isfinite(sample_period) and sample_period > 0):
        raise ValueError(f"sample_period: need > 0 s, got {sample_period}")
    return int(round(config.feedback_s / sample_period))


def run_feedback(
    learner: LocalLinearMap,
    plant: Plant,
    x_star: ArrayLike,
    config: FeedbackConfig = FeedbackConfig(),
    batch: bool | None = None,
) -> FeedbackResult:
    """Reach each target of x_star (N, 3) [m] with the Sec. IV-C protocol.

    Args:
        batch: run all targets at once through ``plant.settle_many`` (valid only for a plant without
            dynamics, where holding a command for one period equals settling it). None: use it when
            the plant declares ``stateless = True`` and has ``settle_many``.
    """
    xs = _targets(x_star)
    steps = feedback_steps(config, plant.sample_period)
    if batch is None:
        batch = bool(getattr(plant, "stateless", False)) and callable(getattr(plant, "settle_many", None))
    if batch:
        return _run_batch(learner, plant, xs, config, steps)
    n = xs.shape[0]
    m = np.asarray(plant.q_home).size
    out_x, out_q, out_qs = np.empty((n, 3)), np.empty((n, m)), np.empty((n, m))
    ff_x, ff_q, ff_qs = np.empty((n, 3)), np.empty((n, m)), np.empty((n, m))
    diverged = np.zeros(n, dtype=bool)
    for k in range(n):
        loop = FeedbackLoop(learner, xs[k], config)
        obs = plant.settle(loop.command, seconds=config.feedforward_s)
        ff_x[k], ff_q[k], ff_qs[k] = obs.x, obs.q, loop.command
        loop.start(obs.x)
        for t in range(steps):
            q_cmd = loop.update(obs.x)
            if loop.diverged:
                diverged[k] = True
                obs = plant.settle(q_cmd, seconds=(steps - t) * plant.sample_period)
                break
            obs = plant.step(q_cmd)
        out_x[k], out_q[k], out_qs[k] = obs.x, obs.q, loop.command
    return FeedbackResult(Reached(xs, out_x, out_qs, out_q), Reached(xs, ff_x, ff_qs, ff_q), diverged, steps)


class FeedbackLoop:
    """The Sec. IV-C protocol for one target x* (3,) [m], one sample at a time: what :func:`run_feedback`
    runs per target, for callers that own the sample loop (e.g. a policy in an environment).

    ``command`` is q0 = g(psi(x*)) until :meth:`start` is called with the position reached after the
    feedforward hold; from then on each :meth:`update` with the latest measured position returns the
    next command. On divergence (see the module docstring) ``diverged`` becomes True and the command
    stays the best one observed.
    """

    def __init__(self, learner: LocalLinearMap, x_star: NDArray[np.float64], config: FeedbackConfig = FeedbackConfig()) -> None:
        self.learner, self.x_star, self.config = learner, x_star, config
        self.command: NDArray[np.float64] = learner.predict(psi(x_star))
        self.diverged = False
        self.started = False

    def start(self, x: NDArray[np.float64]) -> None:
        """Begin the loop at the position x (3,) [m] reached with the feedforward command."""
        self.best_err = float(np.linalg.norm(self.x_star - x))
        self.e0 = max(self.best_err, self.config.divergence_floor)
        self.x_hat = self.x_star.copy()
        self.best_cmd = self.command
        self.started = True

    def update(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """One feedback sample on the measured position x (3,) [m]: the command (9,) [m] to send next."""
        if not self.started:
            raise ValueError("update: call start() with the feedforward position first")
        if self.diverged:
            return self.command
        c = self.config
        err = float(np.linalg.norm(self.x_star - x))
        if err < self.best_err:
            self.best_err, self.best_cmd = err, self.command
        if err > c.divergence_factor * self.e0 or np.linalg.norm(self.x_hat - self.x_star) > c.max_shift:
            self.diverged = True
            self.command = self.best_cmd
            return self.command
        self.x_hat = _shift(self.x_hat, self.x_star, x, c)
        self.command = self.learner.predict(psi(self.x_hat))
        return self.command


def _run_batch(learner: LocalLinearMap, plant: Plant, xs: NDArray[np.float64], config: FeedbackConfig, steps: int) -> FeedbackResult:
    """All targets in lock-step through ``settle_many`` (stateless plants only)."""
    q0 = learner.predict(psi(xs))
    q, x, _ = plant.settle_many(q0, config.feedforward_s)  # type: ignore[attr-defined]
    q, x = np.array(q, dtype=np.float64), np.array(x, dtype=np.float64)  # own copies, updated in place
    ff = Reached(xs, x.copy(), q0.copy(), q.copy())
    best_err = np.linalg.norm(xs - x, axis=1)
    best_cmd = q0.copy()
    e0 = np.maximum(best_err, config.divergence_floor)
    x_hat = xs.copy()
    q_cmd = q0.copy()
    active = np.ones(len(xs), dtype=bool)
    diverged = np.zeros(len(xs), dtype=bool)
    for _ in range(steps):
        e = xs - x
        err = np.linalg.norm(e, axis=1)
        better = active & (err < best_err)
        best_err[better], best_cmd[better] = err[better], q_cmd[better]
        bad = active & ((err > config.divergence_factor * e0) | (np.linalg.norm(x_hat - xs, axis=1) > config.max_shift))
        if bad.any():
            diverged |= bad
            active &= ~bad
            q_cmd[bad] = best_cmd[bad]
            qb, xb, _ = plant.settle_many(best_cmd[bad], plant.sample_period)  # type: ignore[attr-defined]
            q[bad], x[bad] = qb, xb
        if not active.any():
            break
        x_hat[active] = _shift(x_hat[active], xs[active], x[active], config)
        q_cmd[active] = learner.predict(psi(x_hat[active]))
        qa, xa, _ = plant.settle_many(q_cmd[active], plant.sample_period)  # type: ignore[attr-defined]
        q[active], x[active] = qa, xa
    return FeedbackResult(Reached(xs, x, q_cmd, q), ff, diverged, steps)

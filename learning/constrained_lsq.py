"""The range-aware correction's subproblem, solved for many commands at once: a damped linear least-squares
step inside a product of convex polytopes, with a trust region (beyond the paper).

For each command k (N of them), with the effector residual r0 = x_hat(q0) - x* (3,) and the Jacobian J
(3, m) of a forward model linearised at q0 (m,), a point of Q_hat:

    min_d ||r0 + J d||^2 + lam ||d||^2   subject to  q0 + d in Q_hat,  ||d|| <= Delta.          (P)

The objective couples the 9 lengths only through the 3-D effector, while Q_hat = Q_1 x Q_2 x Q_3 is
separable per segment, so (P) is solved in its 3-D dual. With ||u||^2 = max_mu 2 mu.u - ||mu||^2,

    d(mu) = Proj(q0 - J^T mu / lam) - q0,      F(mu) = mu - r0 - J d(mu) = 0                       (D)

(Proj the nearest point of Q_hat, bha.learning.hull; at the solution mu = r0 + J d is the residual). F
is -1/2 the gradient of the concave dual function phi(mu) = min_d 2 mu.(r0 + J d) - ||mu||^2 + lam ||d||^2,
piecewise affine since Proj is, with generalised Jacobian I + J P J^T / lam (P: the projector onto the
face Proj lands on, positive semidefinite). Semismooth Newton with Armijo backtracking on phi (steps
1, 1/2, ..., 1/2^11 tried at once) finds the exact solution, finitely once the face is identified, from
the better (larger phi) of the unconstrained solution and a given start. Every iterate's q is feasible
(a projection). A command whose ||F|| is not below ``tol`` (1 + ||r0||) after ``max_iter`` steps, or
that finds no ascent, is reported as not converged; the caller then keeps its previous feasible point.
Measured in CC trials (learning/README.md): 17 % of the commands are solved at the start, 59 % within
one step, 98 % within four; fewer than 0.01 % need more than ten.

The trust region ||d|| <= Delta is enforced in Levenberg-Marquardt's way (Moré 1978): the damping is
raised to the lam at which the unconstrained step is Delta long (the secular equation of J's singular
values, by bisection in log lam) when lam's own step is longer, and a constrained step that still
exceeds Delta is shortened along itself (feasible: Q_hat is convex and contains q0).

Commands are independent: one's iterations never depend on another's values (a converged command is
frozen), so a batch gives each command its own solution; the bits can differ from those of another batch
of other size by round-off (BLAS kernels), and are the same for the same batch, as determinism needs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

BISECTIONS = 24  # of log lam over [1e-10, 1e4]: lam to 1 part in 1e6
MAX_ITER = 50  # Newton steps at most (CC trials: 0.2 % of the commands need more than 7, < 0.01 % more than 10; early maps far from their targets up to ~100)
LINE_SEARCH = 12  # step lengths 1, 1/2, ..., 1/2^11 of a Newton step, tried in one call


@dataclass
class StepResult:
    """q (N, m): q0 + d; converged (N,): ||F|| <= tol; trust_limited (N,): lam was raised or the step shortened;
    mu (N, 3): the dual solution (the model's residual at q), a start for a following solve."""

    q: NDArray[np.float64]
    converged: NDArray[np.bool_]
    trust_limited: NDArray[np.bool_]
    mu: NDArray[np.float64]


def damped_step(r0: NDArray[np.float64], J: NDArray[np.float64], q0: NDArray[np.float64], lam: float,
                radius: NDArray[np.float64], hulls, mu0: NDArray[np.float64] | None = None, tol: float = 1e-12,
                max_iter: int = MAX_ITER) -> StepResult:
    """Solve (P) for r0 (N, 3), J (N, 3, m), q0 (N, m), lam > 0 and trust radii (N,) [m].

    ``hulls``: Q_hat (bha.learning.hull.SegmentHulls: ``project`` and ``projector``). ``mu0`` (N, 3): a second
    start for the Newton iteration (e.g. the previous step's ``mu``); each command starts from whichever of it
    and the unconstrained solution has the larger dual value.
    """
    lams = np.maximum(float(lam), trust_lam(r0, J, radius))
    q, ok, mu = _solve(r0, J, q0, lams, hulls, mu0, tol, max_iter)
    step = q - q0
    norm = np.linalg.norm(step, axis=1)
    long = norm > radius
    if long.any():  # still outside the trust region: shortened along the step (inside Q_hat by convexity)
        q[long] = q0[long] + step[long] * (radius[long] / norm[long])[:, None]
    return StepResult(q, ok, (lams > lam) | long, mu)


def trust_lam(r0: NDArray[np.float64], J: NDArray[np.float64], radius: NDArray[np.float64]) -> NDArray[np.float64]:
    """(N,) the damping at which the unconstrained step -(J^T J + lam I)^-1 J^T r0 has length ``radius``
    (0 where the undamped step is shorter): ||d(lam)||^2 = sum_i s_i^2 c_i^2 / (s_i^2 + lam)^2 (J J^T = U S^2 U^T,
    c = U^T r0) decreases with lam; bisection in log lam between 1e-10 and 1e4 (the upper end of the bracket)."""
    s2, U = np.linalg.eigh(J @ J.transpose(0, 2, 1))  # J J^T = U S^2 U^T
    s2 = np.maximum(s2, 0.0)
    c2 = (r0[:, None, :] @ U)[:, 0] ** 2
    length2 = lambda lam: np.sum(s2 * c2 / (s2 + lam[:, None]) ** 2, axis=1)  # noqa: E731
    lo, hi = np.full(len(r0), np.log(1e-10)), np.full(len(r0), np.log(1e4))
    for _ in range(BISECTIONS):
        mid = 0.5 * (lo + hi)
        big = length2(np.exp(mid)) > radius**2
        lo, hi = np.where(big, mid, lo), np.where(big, hi, mid)
    hi = np.exp(hi)
    return np.where(length2(np.full(len(r0), 1e-10)) > radius**2, hi, 0.0)


def _dual(mu, r0, J, q0, lams, hulls):
    """F(mu) of (D), the dual function phi(mu) = min_d 2 mu.(r0 + J d) - ||mu||^2 + lam ||d||^2 (concave,
    gradient -2 F), the primal point q and which segments the projection moved: (F (n, 3), phi (n,), q (n, m), moved)."""
    q, moved = hulls.project(q0 - (mu[:, None, :] @ J)[:, 0] / lams[:, None])
    d = q - q0
    u = r0 + (J @ d[:, :, None])[:, :, 0]
    phi = np.sum(mu * (2 * u - mu), axis=1) + lams * np.sum(d * d, axis=1)
    return mu - u, phi, q, moved


def _solve(r0, J, q0, lams, hulls, mu0, tol, max_iter):
    """Semismooth Newton on (D) for every command, Armijo steps on phi; (q (n, m), converged (n,), mu (n, 3))."""
    eye3 = np.eye(3)
    JJt = J @ J.transpose(0, 2, 1)
    mu = lams[:, None] * np.linalg.solve(JJt + lams[:, None, None] * eye3, r0[:, :, None])[:, :, 0]  # unconstrained
    if mu0 is None:
        F, phi, q, moved = _dual(mu, r0, J, q0, lams, hulls)
    else:  # both starts in one call, each command keeps the one with the larger dual value
        n = len(r0)
        two = np.r_[np.arange(n), np.arange(n)]
        F, phi, q, moved = _dual(np.concatenate([mu, mu0]), r0[two], J[two], q0[two], lams[two], hulls)
        pick = np.arange(n) + n * (phi[n:] > phi[:n])
        mu, F, phi, q, moved = np.concatenate([mu, mu0])[pick], F[pick], phi[pick], q[pick], moved[pick]
    goal = tol * (1.0 + np.linalg.norm(r0, axis=1))
    live = np.linalg.norm(F, axis=1) > goal  # still iterating: neither converged nor stuck
    for _ in range(max_iter):
        act = np.flatnonzero(live)
        if not act.size:
            break
        Ja = J[act]
        P = hulls.projector(q[act], moved[act])
        jac = eye3 + (Ja @ P @ Ja.transpose(0, 2, 1)) / lams[act, None, None]
        step = -np.linalg.solve(jac, F[act][:, :, None])[:, :, 0]
        slope = -2 * np.sum(F[act] * step, axis=1)  # d phi / dt at t = 0, > 0 (jac is positive definite)
        todo = np.arange(len(act))  # positions in act still searching: the full step first, then all shorter ones at once
        for t in (np.ones(1), 0.5 ** np.arange(1, LINE_SEARCH)):
            k = len(t)
            rep = np.repeat(act[todo], k)
            m_try = mu[rep] + (step[todo][:, None, :] * t[None, :, None]).reshape(-1, 3)
            F_t, phi_t, q_t, moved_t = _dual(m_try, r0[rep], J[rep], q0[rep], lams[rep], hulls)
            good = (phi_t >= phi[rep] + 1e-4 * np.tile(t, len(todo)) * np.repeat(slope[todo], k)).reshape(len(todo), k)
            found = good.any(axis=1)
            pick = (np.arange(len(todo)) * k + np.argmax(good, axis=1))[found]  # the longest step satisfying Armijo
            acc = act[todo[found]]
            mu[acc], F[acc], phi[acc], q[acc], moved[acc] = m_try[pick], F_t[pick], phi_t[pick], q_t[pick], moved_t[pick]
            todo = todo[~found]
            if not todo.size:
                break
        live[act[todo]] = False  # no ascent along the Newton direction: stuck (round-off)
        live &= np.linalg.norm(F, axis=1) > goal
    return q, np.linalg.norm(F, axis=1) <= goal, mu

"""The parts of range-aware commands on their own (issue 23): shrunk hulls and exact nearest points
(bha.learning.hull), the constrained damped step against scipy's bounded least squares
(bha.learning.constrained_lsq), and the bounded record of what babbling saw (bha.learning.observed)."""

from __future__ import annotations

import numpy as np
from scipy.optimize import lsq_linear, minimize

from bha.learning.constrained_lsq import damped_step
from bha.learning.hull import MAX_SHRINK, Polytope, SegmentHulls
from bha.learning.observed import ObservedRanges, hull_vertices

CUBE = np.array([[i, j, k] for i in (0.0, 1.0) for j in (0.0, 1.0) for k in (0.0, 1.0)])


def _boxes(lo: np.ndarray, hi: np.ndarray) -> SegmentHulls:
    """Q_hat as 3 boxes [lo, hi] per segment (lo, hi: (9,))."""
    return SegmentHulls([Polytope.from_points(lo[s : s + 3] + CUBE * (hi - lo)[s : s + 3]) for s in range(0, 9, 3)])


def test_a_shrunk_cube_is_the_inner_cube_and_the_shrink_is_capped():
    inner = Polytope.from_points(CUBE, 0.1)
    np.testing.assert_allclose(np.sort(inner.vertices, axis=0), np.sort(0.1 + 0.8 * CUBE, axis=0), atol=1e-12)
    assert inner.margin == 0.1
    capped = Polytope.from_points(CUBE, 1.0)  # more than the inradius 0.5: at most MAX_SHRINK of it
    assert capped.margin == MAX_SHRINK * 0.5
    np.testing.assert_allclose(capped.vertices.min(axis=0), 0.25, atol=1e-9)


def test_the_nearest_point_of_boxes_is_the_clip():
    rng = np.random.default_rng(0)
    lo, hi = rng.uniform(0.17, 0.19, 9), rng.uniform(0.24, 0.26, 9)
    hulls = _boxes(lo, hi)
    q = rng.uniform(0.12, 0.31, size=(500, 9))
    p, moved = hulls.project(q)
    np.testing.assert_allclose(p, np.clip(q, lo, hi), atol=1e-12)
    outside = ((q < lo) | (q > hi)).reshape(-1, 3, 3).any(axis=2)
    np.testing.assert_array_equal(moved, outside)
    assert hulls.inside(p, 1e-12).all() and not hulls.inside(q[outside.any(axis=1)]).any()


def test_the_nearest_point_of_a_random_polytope_matches_a_general_solver():
    rng = np.random.default_rng(1)
    poly = Polytope.from_points(rng.normal(size=(40, 3)))
    y = rng.normal(scale=3.0, size=(20, 3))
    p, _ = poly.project(y)
    for yi, pi in zip(y, p):
        ref = minimize(lambda z: np.sum((z - yi) ** 2), pi + 0.1, method="SLSQP",
                       constraints={"type": "ineq", "fun": lambda z: poly.offsets - poly.normals @ z}, options={"ftol": 1e-14})
        assert np.linalg.norm(yi - pi) <= np.linalg.norm(yi - ref.x) + 1e-7
        assert poly.slack(pi[None])[0] <= 1e-10


def test_the_damped_step_is_the_bounded_least_squares_solution():
    """Without a binding trust region (P) is a bounded linear least-squares problem on boxes: lsq_linear's answer."""
    rng = np.random.default_rng(2)
    lo, hi = np.full(9, 0.17), np.full(9, 0.26)
    hulls = _boxes(lo, hi)
    n, lam = 30, 0.03
    J = rng.normal(size=(n, 3, 9))
    q0 = rng.uniform(lo, hi, size=(n, 9))
    r0 = rng.normal(scale=0.05, size=(n, 3))
    res = damped_step(r0, J, q0, lam, np.full(n, 10.0), hulls)
    assert res.converged.all() and not res.trust_limited.any()
    for k in range(n):
        A = np.vstack([J[k], np.sqrt(lam) * np.eye(9)])
        ref = lsq_linear(A, np.r_[-r0[k], np.zeros(9)], bounds=(lo - q0[k], hi - q0[k]), tol=1e-14, lsmr_tol="auto")
        np.testing.assert_allclose(res.q[k] - q0[k], ref.x, atol=1e-7)
    moved = np.linalg.norm(res.q - q0, axis=1)
    assert (moved > 1e-3).mean() > 0.5  # the test is not trivial: most commands move, and many hit a bound
    assert np.isclose(res.q, lo).any() or np.isclose(res.q, hi).any()


def test_the_damped_step_respects_the_trust_radius():
    rng = np.random.default_rng(3)
    hulls = _boxes(np.full(9, 0.17), np.full(9, 0.26))
    n = 30
    J, q0 = rng.normal(size=(n, 3, 9)), np.full((n, 9), 0.215)
    r0 = rng.normal(scale=0.05, size=(n, 3))
    radius = np.full(n, 2e-3)
    res = damped_step(r0, J, q0, 1e-4, radius, hulls)
    step = np.linalg.norm(res.q - q0, axis=1)
    assert (step <= radius * (1 + 1e-9)).all() and res.trust_limited.all()
    assert hulls.inside(res.q, 1e-12).all()
    free = damped_step(r0, J, q0, 1e-4, np.full(n, 10.0), hulls)
    err = lambda q: np.linalg.norm(r0 + np.einsum("nij,nj->ni", J, q - q0), axis=1)  # noqa: E731
    assert (err(res.q) >= err(free.q) - 1e-12).all()  # the trust region only costs effector error


def test_observed_ranges_stay_bounded_keep_the_exact_hull_and_measure_the_path_spread():
    rng = np.random.default_rng(4)
    cap, sigma = 500, 0.5e-3
    obs = ObservedRanges(9, cap, np.random.default_rng(5))
    every = []
    for path in range(60):  # go-home paths: straight lines at constant steps, measured with white noise
        start, step = rng.uniform(0.18, 0.25, 9), rng.normal(scale=2e-3, size=9)
        for i in range(50):
            q = start + i * step + rng.normal(scale=sigma, size=9)
            obs.append(q, q[:3], home=True)
            every.append(q)
    every = np.array(every)
    assert obs.seen == len(every) and obs.q.shape == (cap, 9)  # bounded
    assert {tuple(r) for r in obs.q} <= {tuple(r) for r in every}  # a subset of what was executed
    for s, v in enumerate(obs.hull_points()):
        exact = hull_vertices(every[:, 3 * s : 3 * s + 3])
        assert {tuple(r) for r in v} == {tuple(r) for r in exact}
    np.testing.assert_allclose(obs.spread(), sigma, rtol=0.15)
    assert abs(obs.q[:, 0].mean() - every[:, 0].mean()) < 4 * every[:, 0].std() / np.sqrt(cap)  # uniform over the run

"""Range-aware commands (bha.learning.range_aware): a known forward model recovered with Gaussian weights,
commands moved into the observed ranges onto the target within the trust region, the deployed map's
Jacobian, failures counted, babbler wiring, state and file round trips."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from learning_helpers import StandInPlant

from bha.learning.goal_babbling import BabblingConfig, GoalBabbler
from bha.learning.llm import LocalLinearMap
from bha.learning.observed import hull_vertices
from bha.learning.range_aware import RangeAwareMap, RangeAwareSettings, load_deployed
from bha.learning.state import flatten_state, unflatten_state
from bha.learning.workspace import psi, psi_inverse
from promises import assert_same_bits  # same machine, same bits (tests/promises.py)

LO, HI = 0.17, 0.26  # [m] a box of lengths, the "observed ranges" of the synthetic plant


def _linear_plant(n: int = 4000, seed: int = 0):
    """Samples of a known linear forward model x = x0 + A (q - q0), q uniform in the box."""
    rng = np.random.default_rng(seed)
    A = rng.normal(scale=1.0, size=(3, 9))
    q0, x0 = np.full(9, 0.215), np.array([0.1, 0.2, 0.8])
    q = rng.uniform(LO, HI, size=(n, 9))
    return A, q0, x0, q, x0 + (q - q0) @ A.T


def _map(q, x, base=None, **settings) -> RangeAwareMap:
    base = base or LocalLinearMap(np.zeros(3), np.full(9, 0.215))
    hulls = [hull_vertices(q[:, s : s + 3]) for s in range(0, 9, 3)]
    return RangeAwareMap(base, q, x, hulls, np.zeros(9), RangeAwareSettings(**settings))


def test_forward_fit_recovers_a_known_jacobian():
    A, q0, x0, q, x = _linear_plant()
    m = _map(q, x)
    x_hat, J, d_max = m.forward_fit(np.array([7, 7, 123]))
    np.testing.assert_allclose(J, np.broadcast_to(A, (3, 3, 9)), atol=1e-9)
    np.testing.assert_allclose(x_hat[2], x[123], atol=1e-10)
    assert d_max[0] == d_max[1] > 0


def test_the_fit_weights_each_squared_error_by_a_gaussian_of_the_distance():
    """On a nonlinear plant the fit is the weighted least-squares solution with weights exp(-(d/d_max)^2)."""
    rng = np.random.default_rng(3)
    q = rng.uniform(LO, HI, size=(3000, 9))
    x = np.stack([np.sin(20 * q[:, 0]) + q[:, 1] ** 2, q[:, 2] * q[:, 3], np.cos(9 * q[:, 4:].sum(axis=1))], axis=1)
    m = _map(q, x, neighbours=200)
    x_hat, J, d_max = m.forward_fit(np.array([11]))
    d, nb = m._tree.query(q[11], k=200)
    w = np.exp(-((d / d.max()) ** 2))
    A = np.hstack([q[nb] - q[11], np.ones((200, 1))])
    ref = np.linalg.solve(A.T @ (w[:, None] * A), A.T @ (w[:, None] * x[nb]))  # normal equations of sum w r^2
    np.testing.assert_allclose(np.vstack([J[0].T, x_hat]), ref, rtol=1e-7, atol=1e-9)
    squared = np.linalg.solve(A.T @ (w[:, None] ** 2 * A), A.T @ (w[:, None] ** 2 * x[nb]))
    assert np.abs(ref - squared).max() > 1e-6  # the old, squared weights give another fit


def test_a_segment_that_does_not_move_gets_no_slope():
    """Neighbours with one segment pinned at one posture (the CC plant's projection onto a corner of Q) span no
    direction there: the fit gives it zero slope instead of dividing by zero (minimum-norm least squares)."""
    A, q0, x0, q, x = _linear_plant()
    q[:, 3:6] = 0.2
    x = x0 + (q - q0) @ A.T
    q[:10, 3:6] += np.random.default_rng(4).normal(scale=0.01, size=(10, 3))  # the hull needs volume; far from the probe
    m = _map(q, x)
    J = m.forward_fit(np.array([500]))[1][0]
    assert np.all(np.isfinite(J)) and np.abs(J[:, 3:6]).max() < 1e-6
    np.testing.assert_allclose(J[:, :3], A[:, :3], atol=1e-8)


def test_a_command_outside_the_observed_ranges_is_moved_in_and_onto_the_target():
    A, q0, x0, q, x = _linear_plant()
    m = _map(q, x, damping=1e-4, trust=10.0, iterations=3)
    rng = np.random.default_rng(1)
    q_reach = rng.uniform(LO + 0.015, HI - 0.015, size=(5, 9))
    x_star = x0 + (q_reach - q0) @ A.T  # reachable inside the box
    q_star = q_reach.copy()
    q_star[:, [0, 4, 8]] = HI + 0.02  # g's commands: three lengths beyond the ranges
    assert not m.inside(q_star).any() and m.inside(q_reach).all()
    q_c = m.correct(q_star, x_star)
    assert m.inside(q_c, tol=1e-9).all() and m.stats["fallback"] == 0
    assert np.linalg.norm(x0 + (q_c - q0) @ A.T - x_star, axis=1).max() < 1e-3  # the plain projection misses by cm
    assert np.linalg.norm(x0 + (np.clip(q_star, LO, HI) - q0) @ A.T - x_star, axis=1).min() > 0.01
    assert_same_bits(m.correct(q_reach, x_star), q_reach)  # inside: g's own commands


def test_each_step_stays_within_the_trust_region():
    A, q0, x0, q, x = _linear_plant()
    m = _map(q, x, trust=0.1, iterations=1)
    q_star = np.full((1, 9), HI + 0.03)
    x_star = x0[None] + 0.3  # far: the linear model would take a long step
    q_first = m.hulls.project(q_star)[0]
    q_c = m.correct(q_star, x_star)
    idx = m._tree.query(q_first, eps=0.5)[1]
    radius = m.forward_fit(idx)[2]
    assert np.linalg.norm(q_c - q_first) <= 0.1 * radius[0] * (1 + 1e-9)
    assert m.stats["trust_limited"] == 1


def test_the_deployed_jacobian_is_the_corrected_maps():
    """Where the correction reaches the target exactly (linear plant, small damping), x(q(psi)) = psi^-1(psi):
    A @ dq/dpsi is the Jacobian of psi_inverse; g's own Jacobian is returned where g's command is inside."""
    A, q0, x0, q, x = _linear_plant()
    base = LocalLinearMap(np.array([0.6, 1.2, 1.4]), np.full(9, HI + 0.02))  # every command outside Q_hat
    m = _map(q, x, base=base, damping=1e-6, trust=10.0, iterations=3)
    p = psi(x0 + (np.full(9, 0.22) - q0) @ A.T)
    J = m.jacobian(p)
    e = 1e-6 * np.eye(3)
    dx = ((psi_inverse(p + e) - psi_inverse(p - e)) / 2e-6).T
    np.testing.assert_allclose(A @ J, dx, atol=1e-4)
    assert np.abs(J - base.jacobian(p)).max() > 0.1
    inside = _map(q, x, base=LocalLinearMap(np.array([0.6, 1.2, 1.4]), np.full(9, 0.215)))
    assert_same_bits(inside.jacobian(p), inside.base.jacobian(p))


def test_a_solve_that_fails_falls_back_to_the_nearest_feasible_point_with_a_counted_warning(monkeypatch):
    import bha.learning.range_aware as ra

    A, q0, x0, q, x = _linear_plant()
    m = _map(q, x)
    q_star = np.full((2, 9), HI + 0.01)
    nearest = m.hulls.project(q_star)[0]
    real = ra.damped_step

    def failing(*args, **kw):
        res = real(*args, **kw)
        res.converged[:] = False
        return res

    monkeypatch.setattr(ra, "damped_step", failing)
    with pytest.warns(RuntimeWarning, match="fell back|did not converge"):
        q_c = m.correct(q_star, x0[None].repeat(2, axis=0))
    assert_same_bits(q_c, nearest)
    assert m.stats == {"corrected": 2, "fallback": 2, "trust_limited": 0}


def _babbler(seed: int = 0, **kw) -> GoalBabbler:
    targets = np.array([[0.0, 0.0, 0.8], [0.3, 0.5, 0.75], [0.3, -1.0, 0.78]])
    return GoalBabbler(StandInPlant(), psi(targets), BabblingConfig(range_aware=True, **kw), seed=seed)


def test_babbler_deploys_range_aware_commands_and_round_trips(tmp_path):
    a = _babbler(3, range_reservoir=600)
    for _ in range(800):
        a.step()
    deployed = a.estimate
    assert isinstance(deployed, RangeAwareMap) and deployed.samples_q.shape == (600, 9)  # a bounded reservoir
    assert np.all((deployed.samples_q >= 0.18 - 1e-12) & (deployed.samples_q <= 0.26 + 1e-12))  # what the plant executed
    meta, arrays = flatten_state(a.state_dict())
    b = _babbler(3, range_reservoir=600)
    b.load_state_dict(unflatten_state(meta, arrays))
    for _ in range(200):
        a.step()
        b.step()
    assert_same_bits(a.estimate.samples_x, b.estimate.samples_x)
    psi_q = np.array([[0.8, 1.2, 1.4], [0.78, 1.0, 1.6]])
    assert_same_bits(a.estimate.predict(psi_q), b.estimate.predict(psi_q))
    a.estimate.save(tmp_path / "g.npz")  # the learner file carries the deployment: loaded, it deploys the same commands
    loaded = load_deployed(tmp_path / "g.npz")
    assert_same_bits(loaded.predict(psi_q), a.estimate.predict(psi_q))
    assert isinstance(loaded.base, LocalLinearMap) and loaded.settings == a.estimate.settings


def test_range_aware_babbling_is_the_plain_babbling():
    """The reservoir draws from a stream of its own: the map g is bit-identical with and without range-aware."""
    a, b = _babbler(5), GoalBabbler(StandInPlant(), psi(np.array([[0.0, 0.0, 0.8], [0.3, 0.5, 0.75], [0.3, -1.0, 0.78]])),
                                    BabblingConfig(), seed=5)
    for _ in range(700):
        a.step()
        b.step()
    assert_same_bits(a.llm.state_dict()["blocks"], b.llm.state_dict()["blocks"])


def test_bha_evaluate_deploys_a_range_aware_learner_file(tmp_path):
    from bha.twin.cc_plant import CCPlant
    from bha.experiments.evaluate import evaluate_learner
    from bha.experiments.targets import targets_path
    from bha.learning.evaluation import evaluate
    from bha.learning.targets import load_targets

    X = load_targets(targets_path()).targets[::10]
    b = GoalBabbler(CCPlant(), psi(X), BabblingConfig(range_aware=True), seed=0)
    for _ in range(1500):
        b.step()
    b.estimate.save(tmp_path / "g.npz")
    direct = evaluate(b.estimate, CCPlant(), X)
    plain = evaluate(b.llm, CCPlant(), X)
    got = evaluate_learner(tmp_path / "g.npz", "cc", targets=X)
    assert got["mean_m"] == pytest.approx(float(np.linalg.norm(direct.x - X, axis=1).mean()), rel=1e-9)
    assert got["mean_m"] < float(np.linalg.norm(plain.x - X, axis=1).mean())  # and not g's own commands


def test_a_first_version_learner_file_still_deploys(tmp_path):
    """Files of the first range-aware version carry all samples and nothing else (load_deployed's docstring)."""
    A, q0, x0, q, x = _linear_plant()
    g = LocalLinearMap(np.array([0.6, 1.2, 1.4]), np.full(9, HI + 0.02))
    g.save(tmp_path / "old.npz", range_aware_q=q, range_aware_x=x)
    m = load_deployed(tmp_path / "old.npz")
    assert isinstance(m, RangeAwareMap) and m.settings == RangeAwareSettings()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert m.inside(m.predict(np.array([[0.6, 1.2, 1.4]])), tol=1e-9).all()

"""The trunk's mechanics at closed-form and limiting cases: a uniform straight segment stretched by equal
pressures, one bellow bending it, the disc count converging, each mechanism's switch."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from bha.twin.twin import NoiseParams, TwinPlant
from bha.twin.twin_params import MECHANISMS, ModelConfig

# A uniform segment with no gravity, no sensor offsets, ideal chambers and elastic walls: the CC assumptions.
UNIFORM = ModelConfig(gravity=False, disabled=frozenset({"taper", "stiffness_profile", "cable_path", "hysteresis", "pneumatics", "creep"}))


def _lengths_at(cfg: ModelConfig, pressure: np.ndarray, seconds: float = 30.0) -> np.ndarray:
    plant = TwinPlant(seed=0, noise=NoiseParams(0.0, 0.0), config=cfg)
    lengths, _, _ = plant.hold_many(np.atleast_2d(pressure), seconds)
    return lengths


def _segment2(cfg: ModelConfig):  # noqa: ANN202 - (SegmentParams, SegmentLayout)
    from bha.twin.geometry import BHAGeometry
    from bha.twin.segment_layout import layout

    return cfg.params.segments[1], layout(cfg, BHAGeometry(), 1)


def test_uniform_straight_segment_stretches_by_3Ap_over_k() -> None:
    """Equal small pressures on segment 2 (its chambers are alike): every chamber lengthens by 3 A p / K
    with A the sector's area and K = the three walls + the frame (series links)."""
    seg, lay = _segment2(UNIFORM)
    dp = 0.05  # bar, small: the stops stay in their dead band
    p = np.zeros((2, 9))
    p[1, 3:6] = dp
    l0, l1 = _lengths_at(UNIFORM, p)
    expect = 3.0 * lay.area * dp * 1e5 / (sum(seg.wall_stiffness) + seg.frame_axial)
    np.testing.assert_allclose(l1[3:6] - l0[3:6], expect, rtol=0.01)
    np.testing.assert_allclose(l1[:3], l0[:3], atol=1e-9)  # the segment below does not move (no gravity)


def test_one_chamber_bends_the_segment_as_a_corrugated_tube() -> None:
    """One chamber of segment 2 pushes F = A p at its centroid r_F; the walls (k each, at the wall radius
    r_W) bend the segment with K_b = 3 k r_W^2 / 2. A cable at radius b on that chamber's line changes
    by F/K + 2 F b r_F / (3 k r_W^2), the two others by F/K - F b r_F / (3 k r_W^2) (K = 3k + frame)."""
    seg, lay = _segment2(UNIFORM)
    k, b = seg.wall_stiffness[0], float(lay.cable_radius[0])
    r_f, r_w = float(lay.mid.force_radius), float(lay.mid.wall_radius)
    dp = 0.02
    p = np.zeros((2, 9))
    p[1, 3] = dp
    l0, l1 = _lengths_at(UNIFORM, p)
    f = lay.area * dp * 1e5
    big_k = sum(seg.wall_stiffness) + seg.frame_axial
    d = l1[3:6] - l0[3:6]
    assert d[0] == pytest.approx(f / big_k + 2 * f * b * r_f / (3 * k * r_w**2), rel=0.02)
    np.testing.assert_allclose(d[1:], f / big_k - f * b * r_f / (3 * k * r_w**2), rtol=0.03)


def test_the_walls_creep_as_their_prony_chain() -> None:
    """Equal pressures on segment 2 of the uniform segment with its viscoelastic chain: the extension
    follows the chain's creep compliance, delta(t) / delta(20 s) = J(t) / J(20 s) (a linear viscoelastic
    solid under a constant load), close to polyamide's power law."""
    from bha.twin.viscoelastic import chain, compliance

    cfg = replace(UNIFORM, disabled=UNIFORM.disabled - {"creep"})
    visco = cfg.params.visco
    p = np.zeros((2, 9))
    p[1, 3:6] = 0.05
    times = (10.0, 20.0, 600.0)  # late enough that the folds' viscous damping (0.5 s) has settled
    ext = [np.mean(np.subtract(*_lengths_at(cfg, p, t)[::-1])[3:6]) for t in times]
    elastic, branches = chain(visco)
    want = compliance(np.array(times), elastic, branches, visco.times_s)
    np.testing.assert_allclose(np.array(ext) / ext[1], want / want[1], rtol=0.01)
    # three branches follow the power law within 3.5 % over 0.2 s - 2e5 s (the largest gap is near 600 s)
    assert ext[2] / ext[1] == pytest.approx((600.0 / 20.0) ** visco.exponent, rel=0.035)


def test_disc_count_converges() -> None:
    """The physics converges with the disc count: the palm of 6 discs is closer to 8 than that of 3."""
    rng = np.random.default_rng(0)
    p = rng.uniform(0.1, 0.9, (6, 9)) * np.repeat([0.9, 1.0, 1.2], 3)

    def palms(n: int) -> np.ndarray:
        plant = TwinPlant(seed=0, noise=NoiseParams(0.0, 0.0), config=ModelConfig(n_discs=n))
        return plant.hold_many(p, 20.0)[1]

    ref = palms(8)
    e3, e6 = (np.linalg.norm(palms(n) - ref, axis=1).mean() for n in (3, 6))
    assert e6 < e3


@pytest.mark.parametrize("mechanism", MECHANISMS)
def test_every_mechanism_switches_and_rests(mechanism: str) -> None:
    """Each mechanism off: the model builds, holds home, and comes to rest under constant pressure. Rest
    is a numerical property (step, solver): the viscoelastic chain's slow, physical creep is switched off
    for it and measured on its own (test_the_walls_creep_as_their_prony_chain)."""
    plant = TwinPlant(seed=0, noise=NoiseParams(0.0, 0.0), config=ModelConfig().without(mechanism, "creep"))
    np.testing.assert_allclose(plant.true_lengths, plant.q_home, atol=2e-6)
    p = 0.5 * plant.geometry.pressure_max_per_bellow
    plant.hold_pressure(p, 30.0)
    x0 = plant.effector
    plant.hold_pressure(p, 10.0)
    assert np.abs(plant.effector - x0).max() < 1e-5

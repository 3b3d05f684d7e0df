"""The generated MJCF: freshness, loading, variants, keyframe equilibrium (issue #3 items 1, 2, 8, 10)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from bha_twin.geometry import BHAGeometry
from bha_twin.model_builder import BELLOW_NAMES, BHA_XML, MODELS_DIR, build_spec, default_xml
from bha_twin.twin_params import ModelConfig

VARIANTS = {
    "default": ModelConfig(),
    "discs1": ModelConfig(n_discs=1),
    "discs2": ModelConfig(n_discs=2),
    "discs6": ModelConfig(n_discs=6, timestep=0.01),
    "half_scale": ModelConfig(scale=0.5),
    "soft": ModelConfig(stiffness_scale=0.5),
    "stiff": ModelConfig(stiffness_scale=2.0),
    "no_gravity": ModelConfig(gravity=False),
}


def test_committed_xml_is_fresh() -> None:
    assert BHA_XML.read_text() == default_xml(), "models/bha.xml is stale: run `python -m bha_twin.model_builder`"


def test_committed_files_load_on_their_own() -> None:
    m = mujoco.MjModel.from_xml_path(str(BHA_XML))
    assert m.nu == 9 and m.nkey == 1 and m.key("home") is not None
    scene = mujoco.MjModel.from_xml_path(str(MODELS_DIR / "scene.xml"))
    assert scene.camera("side") is not None and scene.camera("top") is not None
    assert scene.nmocap == 2


def test_total_mass_and_named_elements() -> None:
    m = build_spec().compile()
    assert abs(m.body_subtreemass[0] - 1.8) < 0.01  # [paper] II: ca. 1.8 kg
    for name in BELLOW_NAMES:
        assert m.tendon(name).id >= 0 and m.actuator(name).id >= 0
    np.testing.assert_allclose(m.actuator_ctrlrange[:, 1], BHAGeometry().pressure_max_per_bellow)
    assert np.all(m.actuator_ctrlrange[:, 0] == 0.0)


@pytest.mark.parametrize("name", sorted(VARIANTS))
def test_variant_compiles_and_steps_without_warning(name: str) -> None:
    cfg = VARIANTS[name]
    m = build_spec(cfg).compile()
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    rng = np.random.default_rng(0)
    pmax = m.actuator_ctrlrange[:, 1]
    for _ in range(20):  # bounded random controls incl. the extremes, 0.5 s each
        d.ctrl[:] = rng.choice([0.0, 1.0, rng.uniform()], size=9) * pmax
        mujoco.mj_step(m, d, nstep=int(0.5 / m.opt.timestep))
    assert all(w.number == 0 for w in d.warning), [w.number for w in d.warning]
    assert np.all(np.isfinite(d.qpos))
    assert np.all(d.act >= -1e-12) and np.all(d.act <= pmax + 1e-12)


@pytest.mark.parametrize("cfg", [ModelConfig(), ModelConfig(gravity=False), ModelConfig(scale=0.5)])
def test_home_keyframe_is_an_equilibrium_at_q_home(cfg: ModelConfig) -> None:
    m = build_spec(cfg).compile()
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    mujoco.mj_step(m, d, nstep=int(5.0 / m.opt.timestep))
    lengths = np.array([d.sensor(f"{n}_length").data[0] for n in BELLOW_NAMES])
    np.testing.assert_allclose(lengths, BHAGeometry().scaled(cfg.scale).q_home, atol=1e-5)

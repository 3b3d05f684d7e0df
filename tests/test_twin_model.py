"""The generated MJCF: freshness, loading, variants, keyframe equilibrium."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest

from bha.twin.geometry import BHAGeometry
from bha.twin.model_builder import build_spec, home_error
from bha.twin.model_xml import BHA_XML, MODELS_DIR, default_xml
from bha.twin.potentiometers import BELLOW_NAMES, POT_NAMES, Potentiometers
from bha.twin.twin_params import MECHANISMS, ModelConfig

VARIANTS = {
    "default": ModelConfig(),
    "discs1": ModelConfig(n_discs=1),
    "discs2": ModelConfig(n_discs=2),
    "discs6": ModelConfig(n_discs=6),
    "half_scale": ModelConfig(scale=0.5),
    "soft": ModelConfig(stiffness_scale=0.5),
    "stiff": ModelConfig(stiffness_scale=2.0),
    "no_gravity": ModelConfig(gravity=False),
    "no_mechanisms": ModelConfig(disabled=frozenset(MECHANISMS)),
}


def _xml_tree(text: str) -> ET.Element:
    return ET.fromstring(text, parser=ET.XMLParser(target=ET.TreeBuilder(insert_comments=True)))


def _numbers_or_text(value: str) -> list[float] | str:
    try:
        return [float(t) for t in value.split()]
    except ValueError:
        return value


def _assert_same_model(got: ET.Element, ref: ET.Element, path: str = "") -> None:
    """Same elements, comments and attributes; numbers equal to one unit of MuJoCo's 6th digit."""
    here = f"{path}/{got.tag if isinstance(got.tag, str) else 'comment'}[{got.get('name', '')}]"
    assert got.tag == ref.tag and (got.text or "").strip() == (ref.text or "").strip(), here
    assert sorted(got.attrib) == sorted(ref.attrib), f"{here}: attributes differ"
    for key, value in ref.attrib.items():
        g, r = _numbers_or_text(got.attrib[key]), _numbers_or_text(value)
        if isinstance(r, str) or isinstance(g, str):
            assert g == r, f"{here} {key}: {got.attrib[key]!r} != {value!r}"
        else:
            assert len(g) == len(r), f"{here} {key}: {got.attrib[key]!r} != {value!r}"
            np.testing.assert_allclose(g, r, rtol=1e-5, atol=1e-12, err_msg=f"{here} {key}")
    assert len(got) == len(ref), f"{here}: {len(got)} children != {len(ref)}"
    for g, r in zip(got, ref):
        _assert_same_model(g, r, here)


@pytest.mark.reference
def test_committed_xml_is_fresh() -> None:
    """Cross-machine promise (tests/promises.py): the committed file was written on another CPU.

    MuJoCo writes 6 significant digits, so round-off in the generator's numbers can flip the last one:
    numbers compare to rtol 1e-5 (one unit there), names, comments and structure exactly.
    """
    ref = BHA_XML.read_text()
    if ref == default_xml():
        return
    _assert_same_model(_xml_tree(default_xml()), _xml_tree(ref), "models/bha.xml is stale (run `python -m bha.twin.model_xml`): ")


def test_committed_files_load_on_their_own() -> None:
    m = mujoco.MjModel.from_xml_path(str(BHA_XML))
    assert m.nu == 9 and m.nkey == 2 and m.key("home") is not None and m.key("relaxed") is not None
    scene = mujoco.MjModel.from_xml_path(str(MODELS_DIR / "scene.xml"))
    assert scene.camera("side") is not None and scene.camera("top") is not None
    assert scene.nmocap == 2


def test_total_mass_and_named_elements() -> None:
    m = build_spec().compile()
    assert abs(m.body_subtreemass[0] - 1.8) < 0.01  # [paper] II: ca. 1.8 kg
    for name in BELLOW_NAMES:
        assert m.tendon(name).id >= 0 and m.actuator(name).id >= 0
        assert m.tendon(f"{name}_wall1").id >= 0 and m.tendon(f"{name}_fold1").id >= 0
    for name in POT_NAMES:
        assert m.sensor(name).id >= 0
    # ctrl = chamber gauge pressure: from vented to the supply plus the headroom of a compressed chamber
    np.testing.assert_allclose(m.actuator_ctrlrange[:, 1], 1.5 * BHAGeometry().pressure_max_per_bellow)
    assert np.all(m.actuator_ctrlrange[:, 0] == 0.0)
    assert m.tendon_springyield[[m.tendon(f"{n}_fold1").id for n in BELLOW_NAMES]].min() > 0  # the folds are plastic


@pytest.mark.parametrize("name", sorted(VARIANTS))
def test_variant_compiles_and_steps_without_warning(name: str) -> None:
    cfg = VARIANTS[name]
    m = build_spec(cfg).compile()
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    rng = np.random.default_rng(0)
    pmax = m.actuator_ctrlrange[:, 1]
    for _ in range(20):  # bounded random chamber pressures incl. the extremes (beyond the supply), 0.5 s each
        d.ctrl[:] = rng.choice([0.0, 1.0, rng.uniform()], size=9) * pmax
        mujoco.mj_step(m, d, nstep=int(0.5 / m.opt.timestep))
    assert all(w.number == 0 for w in d.warning), [w.number for w in d.warning]
    assert np.all(np.isfinite(d.qpos))


@pytest.mark.parametrize("cfg", [ModelConfig(), ModelConfig(gravity=False), ModelConfig(scale=0.5), ModelConfig(n_discs=2)])
def test_home_keyframe_is_an_equilibrium_at_q_home(cfg: ModelConfig) -> None:
    """The keyframe's cable readings are q_home, and holding its pressures keeps them there."""
    m = build_spec(cfg).compile()
    assert home_error(m, scale=cfg.scale) < 1e-9
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    mujoco.mj_step(m, d, nstep=int(5.0 / m.opt.timestep))
    np.testing.assert_allclose(Potentiometers(m).measured(d.sensordata), BHAGeometry().scaled(cfg.scale).q_home, atol=1e-6)


def test_potentiometer_hops_are_rigid() -> None:
    """The differencing removes only constants: the hops between two segments' eyelets on one plate."""
    m = build_spec().compile()
    d = mujoco.MjData(m)
    pots = Potentiometers(m)
    rng = np.random.default_rng(0)
    for _ in range(3):  # any posture: pot_1 alone is segment 1's cable length, hops only enter 2 and 3
        d.qpos[:] = m.key("home").qpos + rng.normal(0.0, 0.05, m.nq)
        mujoco.mj_forward(m, d)
        np.testing.assert_allclose(pots.measured(d.sensordata)[:3], [d.sensor(n).data[0] for n in POT_NAMES[:3]], atol=1e-15)
    assert np.all(pots.hops[:3] == 0.0) and np.all(pots.hops[3:] > 0.0)

"""The MJCF model (models/*.xml) and its build from the parameters (quadsim.model)."""

from __future__ import annotations

from dataclasses import replace

import mujoco
import numpy as np
import pytest

from quadsim.model import build_model, hub_inertia, index_model, models_dir
from quadsim.params import QuadParams, SimParams, hover_rotor_speed

XMLS = sorted(models_dir().glob("*.xml"))


@pytest.fixture(scope="session")
def rng() -> np.random.Generator:
    return np.random.default_rng(20240611)


@pytest.fixture(scope="session")
def built() -> tuple[mujoco.MjModel, object]:
    return build_model()


@pytest.fixture(scope="session")
def raw_scene() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(models_dir() / "scene.xml"))


def _warnings(d: mujoco.MjData) -> list[int]:
    return [int(w.number) for w in d.warning]


def test_every_xml_is_found() -> None:
    assert {x.name for x in XMLS} >= {"quadrotor.xml", "platform.xml", "scene.xml"}


@pytest.mark.parametrize("xml", XMLS, ids=[x.name for x in XMLS])
def test_xml_compiles_and_steps_without_warnings(xml, rng) -> None:
    m = mujoco.MjModel.from_xml_path(str(xml))
    d = mujoco.MjData(m)
    if m.nkey:
        mujoco.mj_resetDataKeyframe(m, d, 0)
    hover = QuadParams().mass_kg * QuadParams().g / 4.0
    n = int(round(1.0 / m.opt.timestep))
    for _ in range(n):
        # bounded control: each rotor's thrust in [0.5, 1.5] x hover, redrawn every step
        d.ctrl[:] = hover * rng.uniform(0.5, 1.5, m.nu)
        mujoco.mj_step(m, d)
    assert _warnings(d) == [0] * len(d.warning)
    assert np.all(np.isfinite(d.qpos))


def test_built_model_steps_without_warnings(built, rng) -> None:
    m, idx = built
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, idx.key_hover)
    hover = QuadParams().mass_kg * QuadParams().g / 4.0
    for _ in range(1000):
        d.ctrl[:] = hover * rng.uniform(0.5, 1.5, m.nu)
        mujoco.mj_step(m, d)
    assert _warnings(d) == [0] * len(d.warning)


@pytest.mark.parametrize("which", ["raw", "built"])
def test_named_elements_exist(which, raw_scene, built) -> None:
    m = raw_scene if which == "raw" else built[0]
    idx = index_model(m)  # KeyError naming anything missing
    for j in range(1, 5):
        for kind in (mujoco.mjtObj.mjOBJ_ACTUATOR, mujoco.mjtObj.mjOBJ_JOINT, mujoco.mjtObj.mjOBJ_BODY):
            assert mujoco.mj_name2id(m, kind, f"rotor{j}") >= 0, (kind, j)
        assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"thrust{j}") >= 0
    for site in ("imu", "target"):
        assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, site) >= 0, site
    assert m.body_mocapid[idx.body_platform] >= 0, "platform must be a mocap body"
    root = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "root")
    assert m.jnt_type[root] == mujoco.mjtJoint.mjJNT_FREE
    assert m.jnt_bodyid[root] == idx.body_quad
    assert m.nu == 4
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "hover") == idx.key_hover


@pytest.mark.parametrize("mass", [2.0, 3.1])
def test_subtree_mass_is_m(mass) -> None:
    m, idx = build_model(replace(QuadParams(), mass_kg=mass))
    # a sum of five masses: float rounding only
    np.testing.assert_allclose(m.body_subtreemass[idx.body_quad], mass, rtol=1e-14)


@pytest.mark.parametrize("jx, jy, jz", [(0.2, 0.2, 0.3), (0.25, 0.31, 0.4)])
def test_inertia_from_full_mass_matrix(jx, jy, jz) -> None:
    p = replace(QuadParams(), jx=jx, jy=jy, jz=jz)
    m, idx = build_model(p)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, idx.key_hover)
    mujoco.mj_forward(m, d)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    v0, rot = idx.qvel_root, list(idx.qvel_rotor)
    # The matrix is assembled from the parameters by sums and products: rtol at float rounding.
    np.testing.assert_allclose(M[v0 : v0 + 3, v0 : v0 + 3], p.mass_kg * np.eye(3), rtol=1e-14, atol=1e-15)
    # centre of mass at the free joint's origin: no coupling of translation and rotation
    np.testing.assert_allclose(M[v0 : v0 + 3, v0 + 3 : v0 + 6], 0.0, atol=1e-15)
    ang = M[v0 + 3 : v0 + 6, v0 + 3 : v0 + 6]
    np.testing.assert_allclose(np.diag(ang)[:2], [jx, jy], rtol=1e-14)
    np.testing.assert_allclose(ang - np.diag(np.diag(ang)), 0.0, atol=1e-15)
    # locked yaw inertia is J_z + 4 J_v (the rotors' spin inertia sits in the rotor bodies) ...
    np.testing.assert_allclose(ang[2, 2], jz + 4 * p.jv, rtol=1e-14)
    np.testing.assert_allclose(M[v0 + 5, rot], p.jv, rtol=1e-14)
    np.testing.assert_allclose(M[np.ix_(rot, rot)], p.jv * np.eye(4), rtol=1e-14, atol=1e-18)
    # ... and with the rotors free on their hinges the yaw dof sees J_z: the Schur complement of the
    # rotor block, M55 - M5r Mrr^-1 Mr5 (models/README.md).
    eff = ang[2, 2] - M[v0 + 5, rot] @ np.linalg.solve(M[np.ix_(rot, rot)], M[rot, v0 + 5])
    np.testing.assert_allclose(eff, jz, rtol=1e-12)


def test_hub_inertia_formula() -> None:
    p = QuadParams()
    # models/README.md: hub = J - 4 I_perp - 2 m_r L^2 in x and y, J_z - 4 m_r L^2 in z
    np.testing.assert_allclose(hub_inertia(p), [0.2 - 4 * 6e-4 - 2 * 0.05 * 0.0625] * 2
                               + [0.3 - 4 * 0.05 * 0.0625], rtol=1e-14)


def test_xml_defaults_agree_with_build_model(raw_scene, built) -> None:
    raw, (bm, _) = raw_scene, built
    # The XML prints each number to 16 significant digits or exactly; build_model recomputes them,
    # so they may differ in the last bit: rtol 1e-13.
    tol = dict(rtol=1e-13, atol=1e-15)
    for name in ("body_mass", "body_inertia", "body_pos", "body_ipos", "body_iquat", "site_pos",
                 "actuator_gear", "actuator_ctrlrange", "geom_size", "geom_pos", "jnt_axis",
                 "key_qpos", "key_qvel", "key_ctrl", "key_mpos", "key_mquat"):
        np.testing.assert_allclose(getattr(bm, name), getattr(raw, name), err_msg=name, **tol)
    np.testing.assert_array_equal(bm.actuator_ctrllimited, raw.actuator_ctrllimited)
    np.testing.assert_allclose(bm.opt.timestep, raw.opt.timestep, rtol=0)
    np.testing.assert_allclose(bm.opt.gravity, raw.opt.gravity, rtol=0)
    assert bm.opt.integrator == raw.opt.integrator
    # the keyframe's rotor speeds are hover_rotor_speed (Eq. 12) with the coherent spin signs
    p = QuadParams()
    np.testing.assert_allclose(raw.key_qvel[0, 6:], np.multiply(p.spin_sign, hover_rotor_speed(p)),
                               rtol=1e-15)


def test_changing_params_changes_the_engine() -> None:
    p0 = QuadParams()
    p = replace(p0, mass_kg=2.5, jx=0.3)
    m, idx = build_model(p)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, idx.key_hover)
    # the 2-kg vehicle's hover thrust on the 2.5-kg one, plus 0.1 N on rotor 2 (roll, Eq. 14)
    d.ctrl[:] = p0.mass_kg * p0.g / 4.0
    d.ctrl[idx.actuator[1]] += 0.1
    mujoco.mj_forward(m, d)
    az = (p0.mass_kg * p0.g + 0.1 - p.mass_kg * p.g) / p.mass_kg
    dp = p.arm_m * 0.1 / p.jx
    # one forward pass of a linear map: float rounding
    np.testing.assert_allclose(d.qacc[idx.qvel_root + 2], az, rtol=1e-12)
    np.testing.assert_allclose(d.qacc[idx.qvel_root + 3], dp, rtol=1e-12)


@pytest.mark.parametrize("which", ["raw", "built"])
def test_hover_keyframe_holds_position(which, raw_scene, built) -> None:
    m = raw_scene if which == "raw" else built[0]
    idx = index_model(m)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, idx.key_hover)
    q0 = d.qpos[idx.qpos_root : idx.qpos_root + 7].copy()
    for _ in range(int(round(1.0 / m.opt.timestep))):
        mujoco.mj_step(m, d)
    # thrust m g balances gravity up to float rounding (qacc ~ 2e-15 m/s^2): drift << 1e-9 m in 1 s
    np.testing.assert_allclose(d.qpos[idx.qpos_root : idx.qpos_root + 3], q0[:3], rtol=0, atol=1e-9)
    np.testing.assert_allclose(d.qpos[idx.qpos_root + 3 : idx.qpos_root + 7], q0[3:], rtol=0, atol=1e-12)
    assert _warnings(d) == [0] * len(d.warning)


def test_raw_scene_has_no_damping_and_built_has_per_dof_damping(raw_scene, built) -> None:
    p = QuadParams()
    m, idx = built
    v0 = idx.qvel_root
    np.testing.assert_allclose(raw_scene.dof_damping, 0.0, atol=0)
    # copied numbers: exact
    np.testing.assert_allclose(m.dof_damping[v0 : v0 + 3], p.lin_damping, rtol=0)
    np.testing.assert_allclose(m.dof_damping[v0 + 3 : v0 + 6], p.rot_damping, rtol=0)
    np.testing.assert_allclose(m.dof_damping[list(idx.qvel_rotor)], 0.0, atol=0)


def test_integrator_and_timestep_follow_sim_params() -> None:
    m, _ = build_model(sp=SimParams(integrator="euler", dt_s=5e-4, control_dt_s=1e-3))
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER
    np.testing.assert_allclose(m.opt.timestep, 5e-4, rtol=0)

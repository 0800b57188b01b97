"""The engine against the analytic models (quadsim.crosscheck and ``quadsim crosscheck``)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from quadsim import config
from quadsim.cli import main
from quadsim.config import Config, ConfigError
from quadsim.crosscheck import (
    BOUND_ATT_RAD,
    BOUND_POS_M,
    attitude_error_rad,
    doublet_schedule,
    doublet_wrench,
    parse_perturb,
    run_crosscheck,
)
from quadsim.frames import quat_from_euler321
from quadsim.mixer import wrench_from_speeds
from quadsim.params import QuadParams

KEYS = ["duration_s", "max_tilt_deg", "engine_vs_newton_euler_pos_m", "engine_vs_newton_euler_att_rad",
        "engine_vs_paper_eqs_pos_m", "engine_vs_paper_eqs_att_rad", "pass", "bound_pos_m", "bound_att_rad",
        "integrator", "dp5_vs_solve_ivp_pos_m", "dp5_vs_solve_ivp_att_rad", "perturbed"]


@pytest.fixture(scope="module")
def nominal() -> dict:
    return run_crosscheck(Config(), with_solve_ivp=False)


def test_schedule_is_what_docs_say() -> None:
    p = QuadParams()
    thrust, torque = doublet_wrench(p)
    omega = doublet_schedule(p)
    assert omega.shape == (2000, 4)
    # the mixer inverts the wrench exactly (ideal mode, all speeds positive here)
    w = wrench_from_speeds(omega, p)
    np.testing.assert_allclose(w[:, 0], thrust, rtol=1e-12)
    np.testing.assert_allclose(w[:, 1:], torque, rtol=1e-9, atol=1e-12)
    # hover for the first 0.1 s, and the last 0.1 s after the yaw doublet (0.7 + 4 x 0.3 = 1.9 s)
    np.testing.assert_allclose(torque[:100], 0.0, atol=0)
    np.testing.assert_allclose(torque[1900:], 0.0, atol=0)
    # each 1-2-1 sequence integrates to zero torque-time (ends at rest)
    np.testing.assert_allclose(torque.sum(axis=0), 0.0, atol=1e-9)
    assert omega.min() > 0  # physically realisable at the default amplitude


def test_engine_agrees_with_exact_model(nominal) -> None:
    assert nominal["pass"] is True
    assert nominal["max_tilt_deg"] >= 30.0
    assert nominal["mujoco_warnings"] == 0
    # the stated rk4 bound (measured 5.5e-12 m, 1.7e-13 rad at 1 ms over 2 s)
    np.testing.assert_allclose(nominal["engine_vs_newton_euler_pos_m"], 0.0, atol=BOUND_POS_M["rk4"])
    np.testing.assert_allclose(nominal["engine_vs_newton_euler_att_rad"], 0.0, atol=BOUND_ATT_RAD["rk4"])
    # the paper's equations are far off at 37 deg (docs/crosscheck.md: 0.26 m and 0.28 rad from the
    # small-angle reading alone); pinned to 1 % so a change in either model shows up
    np.testing.assert_allclose(nominal["engine_paper_gyro_vs_paper_eqs_pos_m"], 0.2608, rtol=1e-2)
    np.testing.assert_allclose(nominal["engine_paper_gyro_vs_paper_eqs_att_rad"], 0.2777, rtol=1e-2)


@pytest.mark.parametrize("integrator", ["euler", "implicitfast"])
def test_first_order_integrators_meet_their_bound(integrator) -> None:
    cfg = config.replace(Config(), **{"sim.integrator": integrator})
    r = run_crosscheck(cfg, with_solve_ivp=False)
    assert r["pass"] is True
    # the measured first-order error stated in crosscheck.BOUND_POS_M's comment: 4.27e-3 m and
    # 1.70e-3 rad; 2 % pins it without depending on the last digits of MuJoCo's arithmetic
    np.testing.assert_allclose(r["engine_vs_newton_euler_pos_m"], 4.27e-3, rtol=2e-2)
    np.testing.assert_allclose(r["engine_vs_newton_euler_att_rad"], 1.70e-3, rtol=2e-2)


def test_fails_when_mass_is_perturbed_by_5_percent(nominal) -> None:
    r = run_crosscheck(Config(), perturb={"quad.mass_kg": 2.1}, with_solve_ivp=False)
    assert r["pass"] is False
    assert r["engine_vs_newton_euler_pos_m"] > 1e6 * BOUND_POS_M["rk4"]  # 0.9 m
    # mass does not enter the rotational dynamics: attitude still agrees to the rk4 bound
    np.testing.assert_allclose(r["engine_vs_newton_euler_att_rad"], 0.0, atol=BOUND_ATT_RAD["rk4"])
    # the engine side is unchanged by --perturb
    np.testing.assert_allclose(r["final_pos_m"], nominal["final_pos_m"], rtol=0, atol=0)


def test_attitude_error_resolves_small_angles() -> None:
    e = np.array([0.3, -0.2, 1.1])
    q1 = quat_from_euler321(e)
    for a in (1e-3, 1e-11):
        q2 = quat_from_euler321(e + [a, 0.0, 0.0])
        # a roll increment about body x is a rotation of exactly |a|: float rounding of the products
        np.testing.assert_allclose(attitude_error_rad(q1, q2), a, rtol=1e-4)
        np.testing.assert_allclose(attitude_error_rad(q1, -q2), a, rtol=1e-4)  # q and -q


def test_parse_perturb_rejects_other_sections_and_unknown_keys() -> None:
    assert parse_perturb(["quad.mass_kg=2.1", "quad.gyro=off"]) == {"quad.mass_kg": 2.1, "quad.gyro": "off"}
    with pytest.raises(ConfigError, match="only quad"):
        parse_perturb(["sim.dt_s=0.002"])
    with pytest.raises(ConfigError, match="quad.mas: unknown key"):
        parse_perturb(["quad.mas=2"])
    with pytest.raises(ConfigError, match="must be quad.KEY=VALUE"):
        parse_perturb(["quad.mass_kg"])


def test_cli_json_and_exit_codes(capsys) -> None:
    assert main(["crosscheck", "--json"]) == 0
    out = capsys.readouterr().out
    assert out.count("\n") == 1  # exactly one JSON object
    r = json.loads(out)
    assert [k for k in KEYS if k not in r] == []
    assert r["pass"] is True and r["duration_s"] == 2.0
    np.testing.assert_allclose(r["dp5_vs_solve_ivp_pos_m"], 0.0, atol=1e-10)  # measured 1e-14 m

    assert main(["crosscheck", "--json", "--perturb", "quad.mass_kg=2.1"]) == 1
    r = json.loads(capsys.readouterr().out)  # JSON printed on failure too
    assert r["pass"] is False and r["perturbed"] == {"quad.mass_kg": 2.1}

    for bad, msg in ((["--perturb", "quad.mass_kg=-1"], "quad.mass_kg = -1.0"),
                     (["--perturb", "quad.nope=1"], "quad.nope: unknown key"),
                     (["--perturb", "sim.dt_s=1"], "only quad"),
                     (["--set", "quad.jx=oops"], "quad.jx")):
        assert main(["crosscheck", "--json", *bad]) == 2
        cap = capsys.readouterr()
        assert cap.out == ""
        assert cap.err.count("\n") == 1 and msg in cap.err, cap.err


def test_cli_readable_report(capsys) -> None:
    assert main(["crosscheck", "--integrator", "euler"]) == 0
    out = capsys.readouterr().out
    assert "MuJoCo euler" in out and "PASS" in out

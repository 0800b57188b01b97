"""Platform paths against their closed forms (Eqs. 23-24)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quadsim import scenario
from quadsim.params import PlatformParams
from quadsim.scenario import platform_state, racetrack_times, tabulate

SPEEDS = [10.0, 20.0, 30.0, 72.0]


@pytest.mark.parametrize("kmh", SPEEDS, ids=lambda v: f"{v:g}kmh")
def test_racetrack_speed_continuity_and_radius(kmh: float) -> None:
    pp = PlatformParams(speed_kmh=kmh, start_m=(50.0, 10.0, 2.0))
    v = pp.speed_mps
    t1, t2 = racetrack_times(pp)
    period = (2 * (pp.track_h_m - 2 * pp.track_rho_m) + 2 * math.pi * pp.track_rho_m) / v
    t = np.linspace(0.0, 1.5 * period, 200_001)
    pos, vel, yaw = platform_state(t, pp)
    # |v| = v_T everywhere: the speed is assembled from unit vectors, so only rounding remains.
    np.testing.assert_allclose(np.linalg.norm(vel, axis=1), v, rtol=1e-12)
    # Continuity: no step is longer than the distance v dt travelled in it (plus rounding).
    step = np.linalg.norm(np.diff(pos, axis=0), axis=1)
    assert step.max() <= v * (t[1] - t[0]) * (1 + 1e-9)
    # Position is continuous at t1 and t2 (evaluate just before and after), atol 1e-9 m.
    for tk in (t1, t2):
        a, _, _ = platform_state(np.array([tk - 1e-12, tk + 1e-12]), pp)
        np.testing.assert_allclose(a[0], a[1], atol=1e-9)
    # Eq. 23: T1 = (D, rho - H/2) + shift, T2 = T1 + (2 rho, 0); the first straight runs along -y.
    p1, _, _ = platform_state(np.array([t1, t2]), pp)
    np.testing.assert_allclose(p1[0], [50.0, 10.0 - (pp.track_h_m - 2 * pp.track_rho_m), 2.0], atol=1e-9)
    np.testing.assert_allclose(p1[1], p1[0] + [2 * pp.track_rho_m, 0.0, 0.0], atol=1e-9)
    # Turn radius on the first semicircle: all points at distance rho from the centre T1 + (rho, 0).
    mid = (t > t1) & (t < t2)
    centre = p1[0] + [pp.track_rho_m, 0.0, 0.0]
    np.testing.assert_allclose(np.linalg.norm(pos[mid] - centre, axis=1), pp.track_rho_m, rtol=1e-12)
    # Eq. 2: gamma_t = -pi/2 on the first straight, pi/2 on the second.
    np.testing.assert_allclose(yaw[t < t1 * 0.99], -math.pi / 2, atol=1e-12)
    sel = (t > t2 * 1.001) & (t < t2 + 0.99 * (t1 - 0.0))
    np.testing.assert_allclose(yaw[sel], math.pi / 2, atol=1e-12)
    # Velocity is the derivative of position. Central differences err by O(v^3 dt^2 / rho^2) on the
    # arcs, and by up to v^2 dt / rho in the one sample that straddles a curvature jump (straight to arc).
    dt = t[1] - t[0]
    fd = (pos[2:] - pos[:-2]) / (2 * dt)
    np.testing.assert_allclose(fd, vel[1:-1], atol=v * v * dt / pp.track_rho_m)


def test_paper_pi_opens_the_turn() -> None:
    # With pi = 3.14 (after Eq. 3) the semicircle starts at psi = 3.14, not pi: T jumps by
    # rho * sin(3.14) ~ 0.0239 m at t1, the measurable cost of the paper's rounding.
    pp = PlatformParams(speed_kmh=30, pi=3.14, start_m=(50.0, 10.0, 2.0))
    t1, _ = racetrack_times(pp)
    a, _, _ = platform_state(np.array([t1 - 1e-9, t1 + 1e-9]), pp)
    jump = np.linalg.norm(a[1] - a[0])
    np.testing.assert_allclose(jump, pp.track_rho_m * math.sqrt(math.sin(3.14) ** 2 + (1 + math.cos(3.14)) ** 2),
                               rtol=1e-6)


def test_line_circle_static() -> None:
    t = np.linspace(0, 20, 2001)
    pos, vel, _ = platform_state(t, PlatformParams(path="line", speed_kmh=36, heading_deg=30, start_m=(1, 2, 3)))
    h = np.array([math.cos(math.radians(30)), math.sin(math.radians(30)), 0.0])
    np.testing.assert_allclose(pos, np.array([1, 2, 3]) + 10.0 * t[:, None] * h, atol=1e-12)
    np.testing.assert_allclose(vel, np.broadcast_to(10.0 * h, vel.shape), atol=1e-12)
    pp = PlatformParams(path="circle", speed_kmh=36, heading_deg=0, start_m=(0, 0, 2), track_rho_m=15)
    pos, vel, _ = platform_state(t, pp)
    np.testing.assert_allclose(np.linalg.norm(pos - [0.0, 15.0, 2.0], axis=1), 15.0, rtol=1e-12)
    np.testing.assert_allclose(vel[0], [10.0, 0.0, 0.0], atol=1e-12)
    pos, vel, _ = platform_state(t, PlatformParams(path="static", start_m=(5, 6, 7)))
    np.testing.assert_array_equal(pos, np.broadcast_to([5.0, 6.0, 7.0], pos.shape))
    np.testing.assert_array_equal(vel, 0.0)


def test_tabulate_user_path() -> None:
    t = np.linspace(0, 1, 11)
    def path(tt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return np.column_stack([tt, 2 * tt, 0 * tt]), np.column_stack([1 + 0 * tt, 2 + 0 * tt, 0 * tt])

    rows = tabulate(path, t)
    np.testing.assert_allclose(rows[:, 1], 2 * t)
    np.testing.assert_allclose(rows[:, 6], math.atan2(2, 1))
    with pytest.raises(ValueError, match="non-finite"):
        tabulate(lambda tt: (np.full((len(tt), 3), np.nan), np.zeros((len(tt), 3))), t)


def _write_table(path, t, pos) -> None:
    np.savetxt(path, np.column_stack([t, pos]), delimiter=",", header="t,x,y,z", comments="")


def test_a_table_path_is_flown_as_the_path_it_samples(tmp_path) -> None:
    # a line at 5 m/s sampled every 50 ms: the table's T and v_T equal the line's (exact for a line:
    # linear interpolation and central differences of a linear function), so the runs are the same
    from quadsim import config, sim

    t = np.arange(0.0, 40.0, 0.05)
    line = config.build({"platform.path": "line", "platform.speed_kmh": 18.0, "platform.heading_deg": 0.0,
                         "platform.start_m": [20.0, 5.0, 2.0], "sim.t_max_s": 8.0, "disturbance.enabled": False})
    pos, vel, _ = scenario.platform_state(t, line.platform)
    _write_table(tmp_path / "p.csv", t, pos)
    table = config.replace(line, **{"platform.path": "table", "platform.table_csv": str(tmp_path / "p.csv")})
    p2, v2, _ = scenario.platform_state(t[:-1] + 0.025, table.platform)
    p1, v1, _ = scenario.platform_state(t[:-1] + 0.025, line.platform)
    np.testing.assert_allclose(p2, p1, atol=1e-9)
    np.testing.assert_allclose(v2, v1, atol=1e-9)
    a, b = sim.run(line, log=False).metrics, sim.run(table, log=False).metrics
    assert a["status"] == b["status"] == "captured"
    assert abs(a["t_final_s"] - b["t_final_s"]) <= line.sim.control_dt_s


def test_a_bad_table_is_the_users_mistake(tmp_path) -> None:
    from quadsim import config
    from quadsim.errors import ConfigError

    (tmp_path / "bad.csv").write_text("t,x,y\n0,1,2\n1,2,3\n")
    (tmp_path / "back.csv").write_text("t,x,y,z\n0,0,0,0\n1,1,1,1\n0.5,2,2,2\n")
    for csv, words in (("", "needs platform.table_csv"), (str(tmp_path / "none.csv"), "No such file"),
                       (str(tmp_path / "bad.csv"), "no column 'z'"), (str(tmp_path / "back.csv"), "increase")):
        with pytest.raises(ConfigError, match=words):
            config.build({"platform.path": "table", "platform.table_csv": csv})

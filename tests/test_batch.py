"""Batched backends: the engine on mujoco.batch.Batch against single runs (bitwise), the disturbance
ring against the whole stream, and the analytic Newton-Euler backend against the engine."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from quadsim import analytic_batch as ab
from quadsim import batch, config, disturbance, engine, kernel, loop, sim
from quadsim.layout import P

# Short engagements (~0.05 s each): a static platform 3.7 m away, captured in about 0.9 s.
SHORT = {"platform.path": "static", "platform.start_m": [3.0, 2.0, 1.0], "sim.t_max_s": 1.5}


def _cfg(**over: object) -> config.Config:
    return config.build({**SHORT, **{k.replace("__", "."): v for k, v in over.items()}})


# Runs that exercise every per-run difference a batch must keep apart: laws, seeds, the three
# disturbance distributions, a hold of 3 control steps, no disturbance, a timeout, a t_max that is not
# a multiple of the control period (sim.run's loop then stops at kmax with the run still RUNNING),
# a moving platform, another vehicle (another model: its own Batch) and two substeps per control step.
MIXED = [
    _cfg(sim__seed=0),
    _cfg(sim__seed=1, guidance__law="bpg"),
    _cfg(sim__seed=2, guidance__law="pn"),
    _cfg(sim__seed=3, disturbance__distribution="normal"),
    _cfg(sim__seed=4, disturbance__distribution="bang", disturbance__hold_s=0.003),
    _cfg(sim__seed=5, disturbance__enabled=False),
    _cfg(sim__seed=6, sim__t_max_s=0.3),
    _cfg(sim__seed=7, sim__t_max_s=0.3005),
    _cfg(sim__seed=8, platform__path="line", platform__speed_kmh=5.0),
    _cfg(sim__seed=9, quad__mass_kg=2.2),
    _cfg(sim__seed=10, sim__control_dt_s=0.002),
    _cfg(sim__seed=11, quad__mass_kg=2.2, guidance__law="bpg"),
]


def _same(a: dict, b: dict) -> list[str]:
    """Keys whose values differ (bitwise: == on floats), wall time aside."""
    return [k for k in a if k != "wall_s" and a[k] != b[k]]


@pytest.fixture(scope="module")
def singles() -> list[dict]:
    return [sim.run(c, log=False).metrics for c in MIXED]


def test_mixed_runs_cover_what_they_claim(singles) -> None:
    status = [m["status"] for m in singles]
    assert "captured" in status and status[6] == "timeout"
    # t_max = 0.3005 s: sim.run's loop stops after kernel.log_rows_needed decisions, before the kernel's
    # own timeout test fires (t_final None); batches must stop at the same step, whichever ends it
    assert status[7] == "timeout"
    assert len({batch.model_key(c) for c in MIXED}) == 3  # Table 1's vehicle, m = 2.2 kg, two substeps


@pytest.mark.parametrize("slots, chunk", [(3, 5), (64, None)], ids=["refill-ringwrap", "one-batch"])
def test_batched_engine_equals_single_runs_bitwise(singles, slots, chunk) -> None:
    # 3 slots for 12 runs: slots are refilled many times; a 5-step top-up makes every ring wrap.
    many = batch.run_many(MIXED, "engine", batch=slots, chunk=chunk)
    for i, (a, b) in enumerate(zip(singles, many, strict=True)):
        assert _same(a, b) == [], f"run {i}: {a} != {b}"


def test_batch_calls_back_each_run_once_in_any_order() -> None:
    seen: list[int] = []
    out = batch.run_many(MIXED[:5], "engine", batch=2, on_result=lambda i, rec: seen.append(i))
    assert sorted(seen) == list(range(5)) and all(r is not None for r in out)


@pytest.mark.parametrize("seed", [42, 2**40 + 5, 2**63 - 1])
def test_the_kernel_draws_the_documented_disturbance(seed) -> None:
    # the force the kernel applies at decision k is sample k // hold of quadsim.disturbance.samples, the
    # torque that sample rotated to the world frame; seeds above 2^32 travel in the P row's two halves
    cfg = _cfg(sim__seed=seed, disturbance__hold_s=0.003, disturbance__distribution="normal")
    m, idx = engine.model_for(cfg.quad, cfg.sim)
    backend = engine.SingleEngine(m, idx, cfg.sim.n_substeps)
    runs = loop.Runs(P=kernel.pack(cfg)[None], S=kernel.initial_state(1))
    want = disturbance.samples(cfg.disturbance, seed, 20)
    b = idx.body_quad
    for k in range(12):
        loop.advance(backend, runs, 1)
        np.testing.assert_array_equal(backend.d.xfrc_applied[b, :3], want[k // 3, :3])
        # R(q) t_b with q the attitude the kernel read at decision k (one period before the current one)
    np.testing.assert_allclose(np.linalg.norm(backend.d.xfrc_applied[b, 3:]), np.linalg.norm(want[11 // 3, 3:]),
                               rtol=1e-14)


def test_failing_run_is_an_error_record_and_the_others_go_on(singles) -> None:
    # J_z = 0.01 kg m^2 is refused by QuadParams (the rotors' own inertia exceeds it): a dict that does not build
    cfgs = [MIXED[0], {**SHORT, "quad.jz": 0.01}, MIXED[1], {"platform.speeed_kmh": 3.0}]
    for backend in ("engine", "analytic"):
        out = batch.run_many(cfgs, backend, batch=2)
        assert [r["status"] for r in out][1:] == ["error", singles[1]["status"], "error"]
        assert "too small" in out[1]["error"] and "platform.speeed_kmh" in out[3]["error"]
        assert out[1]["t_final_s"] is None
    eng = batch.run_many(cfgs, "engine", batch=2)
    assert _same(eng[0], singles[0]) == [] and _same(eng[2], singles[1]) == []


# ---- analytic backend --------------------------------------------------------------------------
@pytest.fixture(scope="module")
def scene() -> tuple:
    cfg = config.build({})
    m, idx = engine.model_for(cfg.quad, cfg.sim)
    return cfg, m, idx


def test_analytic_arrays_have_the_engine_layout(scene) -> None:
    _, m, idx = scene
    from quadsim.layout import I

    mine, eng = ab.model_indices(), kernel.model_indices(idx)
    assert mine[I.MOCAP] == -1 and eng[I.MOCAP] == 0  # the analytic backend keeps no mocap pose
    mine[I.MOCAP] = eng[I.MOCAP]
    np.testing.assert_array_equal(mine, eng)
    assert (ab.NQ, ab.NV, ab.NU, ab.NMOCAP) == (m.nq, m.nv, m.nu, m.nmocap)
    assert ab.BODY == idx.body_quad and ab.NBODY == idx.body_quad + 1
    np.testing.assert_array_equal(ab.QPOS0, engine.initial_qpos_qvel(m, idx)[0])


def _tumbling(cfg: config.Config) -> tuple:
    """A state far from hover: tilted, moving, rotating, rotors at uneven speeds, pushed and twisted."""
    qpos = np.zeros(11)
    q = np.array([0.9, 0.1, -0.2, 0.3])
    qpos[:7] = [0.1, 0.2, 0.3, *(q / np.linalg.norm(q))]
    om = np.array([300.0, 310.0, 320.0, 290.0])  # signed as the kernel's: sign(Omega^2) sqrt|Omega^2|
    qvel = np.zeros(10)
    qvel[:6] = [1.0, -2.0, 0.5, 0.3, -0.4, 0.7]
    qvel[6:] = np.array(cfg.quad.spin_sign) * om - qvel[5]  # what the kernel writes
    ctrl = cfg.quad.b * om * np.abs(om)  # thrust F_j = b Omega_j^2, as the kernel writes it
    xf = np.array([10.0, -20.0, 5.0, 3.0, -2.0, 1.0])
    return qpos, qvel, ctrl, om, xf


def _both(cfg, m, idx, steps: int, p_row: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    qpos, qvel, ctrl, om, xf = _tumbling(cfg)
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:], d.ctrl[:] = qpos, qvel, ctrl
    d.xfrc_applied[idx.body_quad] = xf
    I = ab.model_indices()
    for _ in range(steps):
        mujoco.mj_step(m, d)
        assert ab.rk4_step_row(p_row, om, qpos, qvel, ctrl, xf, I, cfg.sim.dt_s) == 0
    return np.concatenate([d.qpos, d.qvel]), np.concatenate([qpos, qvel])


def test_analytic_step_is_mujocos_rk4_step(scene) -> None:
    cfg, m, idx = scene
    p = kernel.pack(cfg)
    eng, ana = _both(cfg, m, idx, 1, p)
    # one step: the same RK4 scheme on the same dynamics, so only round-off differs (measured 4e-16)
    np.testing.assert_allclose(ana, eng, rtol=0, atol=1e-13)
    eng, ana = _both(cfg, m, idx, 1000, p)
    # 1 s of tumbling: round-off accumulates through the rotation (measured 2e-10)
    np.testing.assert_allclose(ana, eng, rtol=0, atol=1e-8)
    heavy = p.copy()
    heavy[P.M] *= 1.05  # a 5 % heavier vehicle must be seen at that tolerance
    eng, ana = _both(cfg, m, idx, 1000, heavy)
    assert np.abs(ana - eng).max() > 1e-3


@pytest.fixture(scope="module")
def table2_pair() -> tuple[list, list, list]:
    from quadsim.table2 import table2_configs

    cfgs = MIXED + [c for label, c in table2_configs() if label.startswith(("conf2", "conf6"))]
    return cfgs, batch.run_many(cfgs, "engine", batch=64), batch.run_many(cfgs, "analytic", batch=5, chunk=7)


def test_analytic_backend_agrees_with_the_engine(table2_pair) -> None:
    cfgs, eng, ana = table2_pair
    for c, a, b in zip(cfgs, eng, ana, strict=True):
        assert a["status"] == b["status"]
        dt = c.sim.control_dt_s
        if a["t_final_s"] is not None:
            # the ending is decided on the 0.1 m threshold: a round-off difference can move it by a
            # step where the miss crosses 0.1 m slowly (measured here: never). BPG runs that orbit
            # the platform just outside the radius can differ by whole orbits (docs/sweeps.md), so
            # these runs are LHG, PN, or BPG against a static or slow platform.
            assert abs(a["t_final_s"] - b["t_final_s"]) <= 1.01 * dt
        # round-off (1e-16 per step) grows through the disturbed closed loop: 4.5e-5 m, 5e-7 relative
        # speed and 1.0e-4 relative energy were the largest differences measured here (LHG at 30 km/h,
        # seed 0); allow about 5x
        np.testing.assert_allclose(b["min_miss_m"], a["min_miss_m"], rtol=0, atol=2.5e-4)
        np.testing.assert_allclose(b["max_speed_mps"], a["max_speed_mps"], rtol=2.5e-6)
        np.testing.assert_allclose(b["energy_j"], a["energy_j"], rtol=5e-4)


def test_analytic_results_do_not_depend_on_the_batching(table2_pair) -> None:
    cfgs, _, ana = table2_pair
    # 64 slots: the parallel kernel over blocks; above, 5 slots refilled on one thread
    again = batch.run_many(cfgs, "analytic", batch=64)
    for a, b in zip(ana, again, strict=True):
        assert _same(a, b) == []


def test_analytic_backend_rejects_what_it_does_not_model() -> None:
    out = batch.run_many([_cfg(sim__integrator="euler")], "analytic")
    assert out[0]["status"] == "error" and "rk4" in out[0]["error"]


def _traj_equal(a, b) -> bool:
    ta, tb = a.table(), b.table()
    return ta.shape == tb.shape and np.array_equal(ta, tb, equal_nan=True)


def test_batched_trajectories_equal_single_runs_bitwise() -> None:
    # 2 slots for 5 runs of different lengths: logs are refilled and grown while runs are live
    cfgs = [MIXED[0], MIXED[6], MIXED[8], MIXED[7], MIXED[1]]
    many = batch.run_many(cfgs, "engine", batch=2, trajectories=True)
    for c, r in zip(cfgs, many, strict=True):
        single = sim.run(c, log=True)
        assert r.status == single.status and _same(r.metrics, single.metrics) == []
        assert _traj_equal(r.traj, single.traj)
    ana = batch.run_many(cfgs, "analytic", batch=2, trajectories=True)
    for r, e in zip(ana, many, strict=True):
        # the analytic model is the engine's to round-off (test_analytic_backend_agrees_with_the_engine)
        assert len(r.traj) == len(e.traj)
        np.testing.assert_allclose(r.traj.pos, e.traj.pos, rtol=0, atol=1e-4)


def test_a_python_path_in_run_many_equals_sim_run() -> None:
    def weave(t):  # a platform that weaves along x: pos (T, 3), vel (T, 3)
        pos = np.column_stack([3.0 + 0.5 * t, np.sin(t), np.full_like(t, 1.0)])
        vel = np.column_stack([np.full_like(t, 0.5), np.cos(t), np.zeros_like(t)])
        return pos, vel

    cfgs = [_cfg(sim__seed=s) for s in range(3)]
    many = batch.run_many(cfgs, "engine", batch=2, platform_fn=weave)
    for c, r in zip(cfgs, many, strict=True):
        assert _same(r, sim.run(c, log=False, platform_fn=weave).metrics) == []
    ana = batch.run_many(cfgs, "analytic", platform_fn=weave)
    assert [r["status"] for r in ana] == [r["status"] for r in many]
    # the path is really used: a static platform at the same start ends differently
    assert _same(many[0], batch.run_many(cfgs[:1], "engine")[0]) != []


def test_batched_rows_are_never_another_configs() -> None:
    # configs that differ only in a section packed late (wind) must not share a cached P row
    calm = _cfg(sim__seed=1)
    windy = config.replace(calm, **{"wind.mean_mps": [6.0, 0.0, 0.0], "wind.turbulence": "light"})
    a = batch.run_many([windy, calm], "engine", batch=1)
    assert _same(a[1], sim.run(calm, log=False).metrics) == []
    assert _same(a[0], sim.run(windy, log=False).metrics) == []
    assert _same(a[0], a[1]) != []

"""The Gymnasium environments (quadsim.envs): the checker, the inner loops against quadsim run's, seeding,
episode ends, and the batched vector environment against single ones. Skipped without gymnasium."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium", reason="gymnasium is not installed (pip install 'quadsim[rl]')")

from gymnasium.utils.env_checker import check_env  # noqa: E402

import quadsim.envs  # noqa: E402
from quadsim.cli import main  # noqa: E402
from quadsim.envs import INTERCEPT_ID, InterceptEnv, InterceptVecEnv  # noqa: E402

LINE = {"platform.path": "line", "platform.speed_kmh": 10.0}
# BPG at a constant 15 m/s from t = 0: the command is 15 m/s along the line of sight, which a policy
# can compute from the observation (T - C is its first three entries)
BPG_CONST = {**LINE, "guidance.speed_mode": "constant", "guidance.startup": "none", "guidance.speed_mps": 15.0,
             "disturbance.enabled": False}


def _los(obs: np.ndarray, speed: float = 15.0) -> np.ndarray:
    return speed * obs[:3] / np.linalg.norm(obs[:3])


def _approach(obs: np.ndarray, gain: float = 2.0) -> np.ndarray:
    """The platform's velocity plus gain * (T - C): exponential approach with time constant 1/gain."""
    return obs[3:6] + obs[6:9] + gain * obs[:3]


def _fly(env: InterceptEnv, policy, seed: int = 0, max_steps: int = 100_000) -> tuple[list, dict, float]:  # noqa: ANN001
    obs, info = env.reset(seed=seed)
    seen, total = [obs], 0.0
    for _ in range(max_steps):
        obs, r, term, trunc, info = env.step(policy(obs))
        seen.append(obs)
        total += r
        if term or trunc:
            return seen, info, total
    raise AssertionError("the episode did not end")


def _quadsim_run(capsys, sets: dict) -> dict:  # noqa: ANN001
    args = ["run", "--json"]
    for k, v in sets.items():
        args += ["--set", f"{k}={json.dumps(v)}"]
    assert main(args) == 0
    return json.loads(capsys.readouterr().out)


def test_check_env_passes() -> None:
    env = gym.make(INTERCEPT_ID).unwrapped  # through make: the checker then also sees the spec
    with warnings.catch_warnings():
        # the one recommendation the checker makes: actions are m/s within the command limit, by design,
        # not a [-1, 1] box (docs/envs.md); every other warning still fails the test
        warnings.filterwarnings("ignore", message=".*we recommend using a symmetric and normalized space")
        check_env(env)
    assert env.observation_space.shape == (16,) and env.action_space.high.tolist() == [15.0] * 3


def test_los_policy_flies_the_inner_loops_of_quadsim_run(capsys) -> None:
    # Commands every control period (decision_dt_s = control_dt_s): the env's command and the kernel's
    # BPG command are the same vector up to rounding (r / |r| here, atan2 angles there), flown by the same
    # compiled inner loops, so the engagement ends at the same control step. Tolerance: t_final equal to
    # within one control period (it is equal here); the metrics to 1e-6 relative (rounding of the command
    # direction, ~1e-16, grown over 4.5 s of closed loop: measured 1e-9 m on the miss distance).
    env = InterceptEnv(BPG_CONST, decision_dt_s=BPG_CONST.get("sim.control_dt_s", 1e-3))
    _, info, total = _fly(env, _los)
    ref = _quadsim_run(capsys, {**BPG_CONST, "guidance.law": "bpg"})
    assert ref["status"] == info["status"] == "captured"
    assert abs(info["t_s"] - ref["t_final_s"]) <= 1e-3 + 1e-12
    rec = info["record"]
    for key in ("miss_m", "min_miss_m", "max_speed_mps", "max_rate_radps", "energy_j"):
        assert rec[key] == pytest.approx(ref[key], rel=1e-6), key
    assert rec["control_steps"] == ref["control_steps"]
    # reward: the distance closed (|T0 - C0| - final miss) plus the capture bonus, less the effort term
    # (0.1 * (|a| / 15)^2 * 1 ms per step: |a| = 15, so 0.1 * t_final)
    closed = np.linalg.norm([50.0, 50.0, 2.0]) - rec["miss_m"]
    assert total == pytest.approx(closed + 100.0 - 0.1 * info["t_s"], abs=1e-6)


def test_approach_policy_captures_at_the_default_decision_rate() -> None:
    # 20 ms decisions (the default): pursuit at full speed overshoots the 0.1 m capture sphere (docs/envs.md),
    # a policy that slows down as it closes captures, disturbances on (seed 0), well within t_max = 30 s
    env = InterceptEnv(LINE)
    _, info, total = _fly(env, _approach)
    assert info["status"] == "captured" and info["t_s"] < 10.0 and info["miss_m"] < 0.1
    assert total > 100.0


def test_same_seed_same_bits_other_seed_other_bits() -> None:
    cfg = {**LINE, "sim.t_max_s": 0.5}  # 25 decisions, disturbances on

    def episode(seed: int) -> np.ndarray:
        env = InterceptEnv(cfg)
        env.action_space.seed(99)
        obs, _ = env.reset(seed=seed)
        out = [obs]
        while True:
            obs, _, term, trunc, _ = env.step(env.action_space.sample())
            out.append(obs)
            if term or trunc:
                out.append(env.reset()[0])  # the next run's seed comes from np_random, seeded by `seed`
                return np.array(out)

    a, b, c = episode(7), episode(7), episode(8)
    assert a.shape == b.shape and np.array_equal(a, b)
    assert a.shape != c.shape or not np.array_equal(a, c)


def test_seed_is_the_run_seed_of_quadsim_run(capsys) -> None:
    # reset(seed=s) draws the disturbances of `quadsim run --set sim.seed=s`: flying BPG's commands for 1 s
    # gives its metrics (to 1e-6 relative, as above); another seed does not
    cfg = {**BPG_CONST, "disturbance.enabled": True, "sim.t_max_s": 1.0}
    env = InterceptEnv(cfg, decision_dt_s=1e-3)
    _, info, _ = _fly(env, _los, seed=5)
    ref = _quadsim_run(capsys, {**cfg, "guidance.law": "bpg", "sim.seed": 5})
    other = _quadsim_run(capsys, {**cfg, "guidance.law": "bpg", "sim.seed": 6})
    assert info["status"] == ref["status"] == "timeout"
    assert info["record"]["energy_j"] == pytest.approx(ref["energy_j"], rel=1e-6)
    assert info["record"]["miss_m"] == pytest.approx(ref["miss_m"], rel=1e-6)
    assert info["record"]["miss_m"] != pytest.approx(other["miss_m"], rel=1e-6)


def test_episode_ends() -> None:
    # timeout: truncated, status timeout, at t_max
    env = InterceptEnv({**LINE, "sim.t_max_s": 0.2})
    _, info, _ = _fly(env, lambda o: np.zeros(3))
    assert info["status"] == "timeout" and info["t_s"] == pytest.approx(0.2)
    # beyond the speed bound: terminated as diverged, with the failure penalty
    env = InterceptEnv(LINE, speed_bound_mps=2.0)
    obs, _ = env.reset(seed=0)
    for _ in range(200):
        obs, r, term, trunc, info = env.step(_los(obs))
        if term or trunc:
            break
    assert term and not trunc and info["status"] == "diverged" and r < -90.0
    assert env.observation_space.contains(obs)  # clipped into the box
    # stepping past the end changes nothing
    obs2, r2, term2, _, _ = env.step(_los(obs))
    assert np.array_equal(obs, obs2) and r2 == 0.0 and term2


@pytest.mark.parametrize("n", [3])
def test_vector_env_equals_single_envs_bitwise(n: int) -> None:
    # N runs on one mujoco.batch.Batch against N single-MjData envs seeded s + i: the same kernel per row
    # and MuJoCo's Batch steps each simulation as mj_step does, so every observation, reward and flag is
    # equal to the bit, across two autoresets (t_max = 0.3 s: 15 decisions an episode, 40 steps)
    cfg = {**LINE, "sim.t_max_s": 0.3}
    vec = InterceptVecEnv(n, cfg, nthread=1)
    singles = [InterceptEnv(cfg) for _ in range(n)]
    obs, _ = vec.reset(seed=11)
    sobs = [e.reset(seed=11 + i)[0] for i, e in enumerate(singles)]
    assert np.array_equal(obs, np.array(sobs))
    rng = np.random.Generator(np.random.PCG64(0))
    pending = [False] * n
    for _ in range(40):
        acts = rng.uniform(-15.0, 15.0, size=(n, 3))
        obs, rew, term, trunc, _ = vec.step(acts)
        for i, e in enumerate(singles):
            if pending[i]:  # next-step autoreset: this step starts the next episode
                o, r, te, tr = e.reset()[0], 0.0, False, False
            else:
                o, r, te, tr, _ = e.step(acts[i])
            pending[i] = te or tr
            assert np.array_equal(obs[i], o) and rew[i] == r and term[i] == te and trunc[i] == tr
    assert vec.observation_space.shape == (n, 16)


def test_make_and_make_vec() -> None:
    env = gym.make(INTERCEPT_ID, cfg=LINE)
    obs, info = env.reset(seed=0)
    assert obs.shape == (16,) and info["status"] == "running"
    vec = gym.make_vec(INTERCEPT_ID, num_envs=2, vectorization_mode="vector_entry_point", cfg=LINE, nthread=1)
    obs, _ = vec.reset(seed=0)
    assert obs.shape == (2, 16)
    assert np.array_equal(obs[0], env.reset(seed=0)[0])


def test_bad_arguments_name_the_value() -> None:
    with pytest.raises(ValueError, match="decision_dt_s = 0.0015"):
        InterceptEnv(decision_dt_s=0.0015)
    with pytest.raises(ValueError, match="platform.speed_kmh"):
        InterceptEnv({"platform.speed_kmh": -1})
    with pytest.raises(ValueError, match="num_envs"):
        InterceptVecEnv(0)


def test_registered_once() -> None:
    import importlib

    importlib.reload(quadsim.envs)  # a second import does not register again (gymnasium would warn)
    assert INTERCEPT_ID in gym.registry

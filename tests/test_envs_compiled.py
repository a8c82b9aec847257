"""The vector env's compiled period (sim.envs.compiled_period) against its Python period: the same
observations, rewards, terminations, truncations and infos bit for bit, through autoresets, a masked reset
and a diverging copy, on every vehicle."""

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium", reason="the rl extra (gymnasium) is not installed")

import sim.envs  # noqa: E402  (registers the ids)
from gymnasium.vector import AutoresetMode  # noqa: E402
from sim.envs import compiled_period  # noqa: E402

pytestmark = pytest.mark.skipif(compiled_period.mujoco_functions() is None,
                                reason="compiled code cannot call this MuJoCo library (the Python period runs)")
SPEC = {"m1": {"uniform": [-0.2, 0.3]}, "k1": {"normal": [0.0, 0.1]}, "c2": {"uniform": [-0.3, 0.3]}}


def _rollout(env_id, compiled, steps, mode=AutoresetMode.NEXT_STEP, **options):
    """Every array the env returns over ``steps`` steps (a masked reset halfway when autoreset is DISABLED)."""
    venv = gym.make_vec(env_id, num_envs=3, vectorization_mode="vector_entry_point", episode_s=0.2,
                        autoreset_mode=mode, **options)
    venv.unwrapped.compiled_period = compiled
    # beyond the box too (clipped), with its bounds and both zeros exactly
    actions = np.random.default_rng(4).uniform(-1.5, 1.5, (steps, *venv.action_space.shape)).astype(np.float32)
    actions.reshape(-1)[::7], actions.reshape(-1)[3::7], actions.reshape(-1)[5::11] = -0.0, 1.0, -1.0
    observation, _ = venv.reset(seed=7)
    arrays = [observation]
    for k, action in enumerate(actions):
        if mode == AutoresetMode.DISABLED and k == steps // 2:  # copy 1 restarts alone: the road entries part
            arrays.append(venv.reset(seed=30, options={"reset_mask": np.array([False, True, False])})[0])
        observation, reward, terminated, truncated, info = venv.step(action)
        arrays += [observation, reward, terminated, truncated] + [np.asarray(v) for v in info.values()
                                                                   if isinstance(v, np.ndarray) and v.dtype != object]
    return arrays


@pytest.mark.parametrize("env_id, mode, options", [
    ("quarter_bus/Random-v0", AutoresetMode.NEXT_STEP, {"randomise": SPEC}),
    ("quarter_bus/Iso-v0", AutoresetMode.DISABLED, {}),
    ("half_bus/Random-v0", AutoresetMode.NEXT_STEP, {}),
    ("full_bus/Random-v0", AutoresetMode.DISABLED, {}),
    ("quarter_bus/Random-v0", AutoresetMode.SAME_STEP, {"randomise": SPEC, "history": 3}),
    ("half_bus/Iso-v0", AutoresetMode.SAME_STEP, {"action": "body"}),
    ("full_bus/Step-v0", AutoresetMode.NEXT_STEP, {"action": "body", "history": 1}),
])
def test_the_compiled_step_is_the_python_step_bit_for_bit(env_id, mode, options):
    # 45 steps of 20-step episodes: two autoresets (or, DISABLED, one masked reset) in each copy.
    compiled, python = (_rollout(env_id, flag, 45, mode, **options) for flag in (True, False))
    assert len(compiled) == len(python)
    for a, b in zip(compiled, python):
        assert a.dtype == b.dtype and a.tobytes() == b.tobytes()  # -0.0 against 0.0 counts
    observations = np.array([a for a in compiled if a.shape == compiled[0].shape])
    assert np.ptp(observations, axis=0).min() > 0  # every entry moves: the comparison compares something


def test_a_diverging_copy_is_the_same_under_both_periods():
    options = {"plant": {"m2": 1e-3}}  # RK4 at 1 ms unstable on the first step: a MuJoCo warning resets the state
    compiled, python = (_rollout("quarter_bus/Step-v0", flag, 4, **options) for flag in (True, False))
    for a, b in zip(compiled, python):
        assert a.tobytes() == b.tobytes()
    assert compiled[2].tolist() == [-1000.0] * 3  # the first step's reward: minus the divergence penalty


def test_a_mutated_period_is_seen():
    # The comparison can fail: one plate's tyre stiffness in the compiled period's own arguments doubled (its
    # drive then no longer cancels the tyre's reaction on the plate) moves that copy's rollout away.
    venvs = [gym.make_vec("quarter_bus/Iso-v0", num_envs=2, vectorization_mode="vector_entry_point", episode_s=0.2)
             for _ in range(2)]
    venvs[1].unwrapped.compiled_period = False
    venvs[0].unwrapped._period_tyres[1][1] *= 2.0  # noqa: SLF001 - the fault injected
    observations = []
    for venv in venvs:
        venv.reset(seed=1)
        for _ in range(20):
            observation = venv.step(np.zeros(venv.action_space.shape, np.float32))[0]
        observations.append(observation)
    assert observations[0][0].tobytes() == observations[1][0].tobytes()
    assert observations[0][1].tobytes() != observations[1][1].tobytes()


@pytest.mark.parametrize("vehicle", ["quarter_bus", "full_bus"])
def test_a_non_finite_action_is_refused_before_anything_moves(vehicle):
    # compiled_step checks the whole action before it writes a force: the refused step leaves no trace.
    venvs = [gym.make_vec(f"{vehicle}/Iso-v0", num_envs=2, vectorization_mode="vector_entry_point", episode_s=0.2)
             for _ in range(2)]
    good = np.full(venvs[0].action_space.shape, 0.5, np.float32)
    bad = good.copy()
    bad[1, -1] = np.nan
    results = []
    for k, venv in enumerate(venvs):
        venv.reset(seed=3)
        venv.step(good)
        if k == 0:
            with pytest.raises(ValueError, match="must be finite"):
                venv.step(bad)
        results.append(venv.step(good))
    for a, b in zip(results[0][:4], results[1][:4]):
        assert a.tobytes() == b.tobytes()
    assert results[0][4]["time_s"].tobytes() == results[1][4]["time_s"].tobytes()
    assert np.allclose(results[0][4]["time_s"], 0.02, rtol=1e-12, atol=0)  # two steps of 10 ms, not three


def test_the_disable_flags_view_is_the_model_s():
    from sim.envs import compiled_step

    venv = gym.make_vec("quarter_bus/Step-v0", num_envs=2, vectorization_mode="vector_entry_point")
    model = venv.unwrapped.model
    flags = compiled_step.disable_flags(model)
    assert flags.dtype == np.int32 and flags.shape == (1,) and int(flags[0]) == int(model.opt.disableflags)
    before = int(model.opt.disableflags)
    flags[0] = before ^ 4
    assert int(model.opt.disableflags) == before ^ 4  # the model's own memory
    flags[0] = before
    assert int(model.opt.disableflags) == before

"""Real clients of the Gymnasium environments: a headless import, Stable-Baselines3, rendering, RecordVideo."""

import os
import subprocess
import sys

import pytest


@pytest.mark.parametrize("module", ["sim.envs", "sim.suite.roads", "sim.suite.tasks"])
@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_import_on_a_headless_machine_prints_nothing(module):
    # No display and no MUJOCO_GL: dm_control then probes GLFW at import, which warned on stderr.
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "MUJOCO_GL")}
    result = subprocess.run([sys.executable, "-c", f"import {module}"], capture_output=True, text=True, env=env,
                            timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stderr == ""


# -- Stable-Baselines3 and rendering: every registered id --------------------------------------------

gym = pytest.importorskip("gymnasium")
sb3 = pytest.importorskip("stable_baselines3")

import numpy as np  # noqa: E402

import sim.envs  # noqa: E402  (registers the ids)
from sim.errors import UserError  # noqa: E402

IDS = list(sim.envs.ENV_IDS.values())
# 25 policy steps of 10 ms: the bump, the first of the bumps and the pothole start at 0.2 s, and so does
# the kerb brought to 0.6 m ahead (its default, 1 m at 3 m/s, is met at 0.33 s)
SHORT = {"episode_s": 0.25, "overrides": ("roads.kerb.start_m=0.6",)}
STEPS = 25


class _ConstantPolicy:
    """The trivial model evaluate_policy needs: the same force fraction for every bus."""

    def __init__(self, fraction: float):
        self.fraction = fraction

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return np.full((len(observation), 1), self.fraction, dtype=np.float32), None


@pytest.mark.parametrize("env_id", IDS)
def test_sb3_make_vec_env_and_evaluate_policy_run_every_id(env_id):
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.evaluation import evaluate_policy

    venv = make_vec_env(env_id, n_envs=2, env_kwargs=SHORT)  # asks for render_mode="rgb_array"
    assert venv.render_mode == "rgb_array"
    rewards, lengths = evaluate_policy(_ConstantPolicy(0.5), venv, n_eval_episodes=2, return_episode_rewards=True)
    assert lengths == [STEPS, STEPS]
    # Half the 20 kN limit against the 5 kN reference: the force term alone is -(10/5)^2 = -4 a step,
    # and every other term is <= 0.
    assert all(np.isfinite(rewards)) and max(rewards) <= -4.0 * STEPS
    venv.close()


@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_ppo_given_an_id_learns_a_rollout():
    from stable_baselines3 import PPO

    model = PPO("MlpPolicy", "quarter_bus/Bump-v0", n_steps=16, batch_size=16, n_epochs=1, device="cpu", seed=0)
    model.learn(total_timesteps=32)
    assert model.num_timesteps == 32


@pytest.fixture(scope="module")
def rendered():
    """Each id's frames at rest, after 8 steps and of an identical second episode (one env per id)."""
    frames = {}
    for env_id in IDS:
        env = gym.make(env_id, render_mode="rgb_array", **SHORT)
        env.reset(seed=3)
        rest = env.render()
        for _ in range(8):
            env.step(np.array([1.0], dtype=np.float32))
        moved = env.render()
        env.reset(seed=3)
        again = env.render()
        frames[env_id] = (rest, moved, again, env.metadata)
        env.close()
    return frames


@pytest.mark.render
@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_render_returns_a_frame_of_the_scene(rendered, env_id):
    rest, moved, again, metadata = rendered[env_id]
    assert rest.shape == (270, 480, 3) and rest.dtype == np.uint8
    assert rest.std() > 20  # sky, ground, road and bus: not a blank or uniform image
    assert len(np.unique(rest.reshape(-1, 3), axis=0)) > 50
    assert np.array_equal(rest, again)  # the same state of a new episode draws the same frame
    assert np.abs(moved.astype(int) - rest).mean() > 1.0  # the full force and the road moved the bus
    assert metadata["render_modes"] == ["rgb_array"] and metadata["render_fps"] == pytest.approx(100.0)


@pytest.mark.render
def test_render_size_and_the_period_set_the_frame_and_the_fps():
    env = gym.make("quarter_bus/Step-v0", render_mode="rgb_array", render_size=(64, 48), control_period_s=0.02,
                   episode_s=0.2)
    env.reset(seed=0)
    assert env.render().shape == (48, 64, 3)
    assert env.metadata["render_fps"] == pytest.approx(50.0)
    env.close()


@pytest.mark.parametrize("options, message", [
    ({"render_mode": "ansi"}, r"render_mode 'ansi': allowed: None, 'rgb_array' \(frames of height x width x 3"),
    ({"render_mode": "depth_array"}, r"render_mode 'depth_array': allowed: None, 'rgb_array'"),
    ({"render_size": (64, 48)}, r"render_size \(64, 48\): given with render_mode=None, it would do nothing"),
    ({"render_mode": "rgb_array", "render_size": (63, 48)}, r"render_size \(63, 48\): width must be 32..3840 .* even"),
    ({"render_mode": "rgb_array", "render_size": "640x360"}, r"render_size '640x360': must be \(width, height\)"),
])
def test_other_render_modes_and_sizes_are_one_clear_error(options, message):
    with pytest.raises(UserError, match=message):
        gym.make("quarter_bus/Step-v0", **options)


def test_the_env_itself_refuses_human_which_gymnasium_wraps():
    from sim.envs.quarter import QuarterBusEnv

    # gym.make turns "human" into HumanRendering (pygame) over rgb_array, and "rgb_array_list" into
    # RenderCollection: Gymnasium's wrappers over our rgb_array. Asked directly, the env refuses both.
    for mode in ("human", "rgb_array_list"):
        with pytest.raises(UserError, match=rf"render_mode '{mode}': allowed: None, 'rgb_array'"):
            QuarterBusEnv("step", render_mode=mode)
    env = gym.make("quarter_bus/Step-v0", render_mode="rgb_array_list", render_size=(64, 48), **SHORT)
    env.reset(seed=0)
    env.step(np.zeros(1))
    frames = env.render()
    assert len(frames) == 2 and all(f.shape == (48, 64, 3) for f in frames)
    env.close()


def test_render_before_reset_and_without_a_mode():
    env = gym.make("quarter_bus/Step-v0", render_mode="rgb_array", **SHORT)
    with pytest.raises(UserError, match=r"render\(\): there is no episode to draw yet: call reset\(\) first"):
        env.unwrapped.render()
    plain = gym.make("quarter_bus/Step-v0", **SHORT).unwrapped
    plain.reset(seed=0)
    assert plain.render() is None and plain._renderer is None  # Gymnasium's convention; no GL context made


def test_the_batched_env_refuses_rgb_array_and_names_the_sync_mode():
    with pytest.raises(UserError, match=r"render_mode 'rgb_array': the batched environment does not render; "
                                        r"allowed: None \(.*vectorization_mode='sync'"):
        gym.make_vec("quarter_bus/Step-v0", num_envs=2, vectorization_mode="vector_entry_point",
                     render_mode="rgb_array")


def test_the_renderer_is_lazy():
    env = gym.make("quarter_bus/Step-v0", render_mode="rgb_array", **SHORT).unwrapped
    env.reset(seed=0)
    env.step(np.zeros(1))
    assert env._renderer is None  # no OpenGL context until render() is called
    env.render()
    assert env._renderer is not None
    env.close()
    assert env._renderer is None


@pytest.mark.render
def test_record_video_writes_the_episode(tmp_path):
    pytest.importorskip("moviepy", reason="Gymnasium's RecordVideo writes with moviepy (the rl extra installs it)")
    import imageio_ffmpeg
    from gymnasium.wrappers import RecordVideo

    from render.video import read_video

    env = RecordVideo(gym.make("quarter_bus/Bump-v0", render_mode="rgb_array", **SHORT), str(tmp_path),
                      episode_trigger=lambda episode: True)
    env.reset(seed=0)
    first = env.env.render()
    done = False
    while not done:
        _, _, terminated, truncated, _ = env.step(np.array([0.5], dtype=np.float32))
        done = terminated or truncated
    assert len(env.recorded_frames) == STEPS + 1  # the reset's frame and one per step
    env.close()
    videos = sorted(tmp_path.glob("*.mp4"))
    assert [v.name for v in videos] == ["rl-video-episode-0.mp4"]
    video = read_video(videos[0])
    # moviepy 2 rounds the clip's duration down and may drop the last frame
    assert video.shape[1:] == (270, 480, 3) and video.shape[0] in (STEPS, STEPS + 1)
    assert next(imageio_ffmpeg.read_frames(str(videos[0])))["fps"] == pytest.approx(100.0)
    assert np.abs(video[0].astype(int) - first).mean() < 6  # our frame, through H.264's losses


@pytest.mark.render
def test_check_env_passes_with_rendering_and_sync_vectors_render_each_copy():
    import warnings

    from gymnasium.utils.env_checker import check_env

    env = gym.make("quarter_bus/Step-v0", render_mode="rgb_array", render_size=(64, 48), **SHORT)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", message=".*Box observation space (minimum|maximum) value is")
        check_env(env.unwrapped)  # its render check included
    env.close()
    venv = gym.make_vec("quarter_bus/Step-v0", num_envs=2, vectorization_mode="sync", render_mode="rgb_array",
                        render_size=(64, 48), **SHORT)
    venv.reset(seed=0)
    frames = venv.render()
    assert len(frames) == 2 and all(f.shape == (48, 64, 3) for f in frames)
    venv.close()


@pytest.mark.render
@pytest.mark.parametrize("env_id", ["quarter_bus/Step-v0", "full_bus/Step-v0"])
def test_a_state_that_is_not_finite_draws_the_last_finite_one(env_id):
    env = gym.make(env_id, render_mode="rgb_array", render_size=(64, 48), **SHORT).unwrapped
    env.reset(seed=0)
    before = env.render()
    env.stepper.data.qpos[:] = np.nan  # what a diverged episode leaves
    after = env.render()
    assert np.array_equal(before, after)
    env.close()


def test_each_episode_draws_its_own_road():
    env = gym.make("quarter_bus/Iso-v0", render_mode="rgb_array", render_size=(160, 90), **SHORT)
    frames = []
    for seed in (3, 4, 3):
        env.reset(seed=seed)
        frames.append(env.render())
    assert not np.array_equal(frames[0], frames[1])  # another ISO road ahead of the wheel
    assert np.array_equal(frames[0], frames[2])
    env.close()

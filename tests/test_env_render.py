"""Rendering: rgb_array frames, blitting, video in simulated time, human mode without a display."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from envs_common import RANDOM

import usv_envs
from usv_envs import USVStackelbergEnv, USVStackelbergVectorEnv, parallel_env

pytestmark = pytest.mark.filterwarnings("ignore:.*(symmetric and normalized|infinity).*")


# ---------------------------------------------------------------- rendering and state
def test_rgb_array_rendering_draws_the_vessel():
    env = USVStackelbergEnv("waves", render_mode="rgb_array")
    env.reset(seed=0)
    f0 = env.render()
    for _ in range(20):
        env.step(np.array([5.0, 0.0, 0.0]))
    f1 = env.render()
    assert f0.shape == f1.shape and f0.shape[2] == 3 and f0.dtype == np.uint8
    assert not np.array_equal(f0, f1)
    env.close()
    p = parallel_env("paper", render_mode="rgb_array")
    p.reset(seed=0)
    assert p.render().ndim == 3
    v = USVStackelbergVectorEnv(2, "paper", render_mode="rgb_array")
    v.reset(seed=[0, 1])
    frames = v.render()  # one frame per run, as Gymnasium's vector envs return them
    assert len(frames) == 2 and all(f.shape == f0.shape for f in frames) and not np.array_equal(*frames)


def test_a_blitted_frame_equals_a_full_redraw():
    # the renderer draws the static background only when the view re-centres; a frame must be the one a
    # full redraw of the same state gives
    env = USVStackelbergEnv("waves", render_mode="rgb_array")
    env.reset(seed=0)
    env.render()
    for _ in range(150):
        env.step(np.array([20.0, 5.0, 0.0]))
        blitted = env.render()
    trail = env._renderer.trail.copy()
    fresh = usv_envs.render.Renderer(env.scenario, "rgb_array")
    fresh.reset(env.sim.time_offset(0))
    fresh._xy[: len(trail)], fresh._n = trail, len(trail)
    fresh._center = env._renderer._center  # the same view
    fresh.ax.set_xlim(*env._renderer.ax.get_xlim())
    fresh.ax.set_ylim(*env._renderer.ax.get_ylim())
    for a in fresh._dynamic:
        a.set_animated(False)
    fresh._blit = False
    full = fresh.render(env.sim_state)
    assert np.mean(blitted != full) < 0.002  # anti-aliasing of a few edge pixels at most


def test_record_video_plays_in_simulated_time(tmp_path):
    pytest.importorskip("moviepy")
    from gymnasium.wrappers import RecordVideo

    short = {**RANDOM, "horizon": 2.0}
    env = RecordVideo(
        gym.make("USVStackelbergRL-v0", scenario=short, render_mode="rgb_array"),
        str(tmp_path),
        episode_trigger=lambda e: True,
        disable_logger=True,
    )
    assert env.metadata["render_fps"] == 10  # one frame per 0.1 s control period
    env.reset(seed=0)
    done = False
    while not done:
        _, _, te, tr, _ = env.step(np.zeros(3, dtype=np.float32))
        done = te or tr
    env.close()
    (video,) = tmp_path.glob("*.mp4")
    from moviepy import VideoFileClip

    with VideoFileClip(str(video)) as clip:
        assert clip.duration == pytest.approx(2.1, abs=0.15)  # 2 s of simulation (+ the reset frame)
    assert gym.make("USVStackelberg-v0").metadata["render_fps"] == 100


def test_human_rendering_draws_without_a_display():
    env = USVStackelbergEnv("paper", render_mode="human")  # matplotlib's Agg backend in the tests
    env.reset(seed=0)
    env.step(np.zeros(3))
    assert env.render() is None and env._renderer is not None
    env.close()
    assert env._renderer is None

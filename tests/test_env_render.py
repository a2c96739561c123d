"""multilane-v0 rendering: rgb frames from highway-env's viewer, overlays, RecordVideo."""

import gymnasium as gym
import numpy as np
import pytest

import sb3_dsach  # noqa: F401
from sb3_dsach.envs.rendering import EGO_COLOR, TRAFFIC_COLOR


def _count(frame, color):
    return int(np.all(frame == np.array(color, dtype=np.uint8), axis=-1).sum())


def test_rgb_frame_shows_road_and_vehicles():
    env = gym.make("multilane-v0", render_mode="rgb_array")
    env.reset(seed=3)
    for _ in range(5):
        env.step(np.zeros(2, dtype=np.float32))
    frame = env.render()
    cfg = env.unwrapped.config
    assert frame.shape == (cfg["screen_height"], cfg["screen_width"], 3) and frame.dtype == np.uint8
    assert frame.mean() > 50  # not black
    assert _count(frame, (100, 100, 100)) > 0.2 * frame.shape[0] * frame.shape[1]  # road background
    assert _count(frame, (255, 255, 255)) > 500  # lane markings
    assert _count(frame, EGO_COLOR) > 50  # the ego
    assert _count(frame, TRAFFIC_COLOR) > 200  # traffic
    # preference bars appear bottom-right only when set
    corner = frame[-100:, -110:]
    env.unwrapped.set_action_preferences({"left": 0.2, "keep": 1.0, "right": -0.5})
    with_bars = env.render()[-100:, -110:]
    assert not np.array_equal(corner, with_bars)
    env.unwrapped.set_action_preferences(None)
    assert np.array_equal(env.render()[-100:, -110:], corner)
    with pytest.raises(ValueError):
        env.unwrapped.set_action_preferences({"up": 1.0})
    env.close()


def test_record_video_writes_mp4(tmp_path):
    from gymnasium.wrappers import RecordVideo

    env = gym.make("multilane-v0", render_mode="rgb_array", config={"duration": 2.0})
    env = RecordVideo(env, video_folder=str(tmp_path), episode_trigger=lambda k: True, disable_logger=True)
    assert env.metadata["render_fps"] == 10  # one frame per 0.1 s step: real time
    env.reset(seed=0)
    done = False
    while not done:
        _, _, terminated, truncated, _ = env.step(np.zeros(2, dtype=np.float32))
        done = terminated or truncated
    env.close()
    videos = list(tmp_path.glob("*.mp4"))
    assert videos and videos[0].stat().st_size > 1000

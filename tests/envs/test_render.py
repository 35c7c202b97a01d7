"""``rgb_array`` frames follow the state, and Gymnasium's ``RecordVideo`` (the ``video`` extra,
moviepy) records an episode of them."""

import numpy as np

import excavator_env  # noqa: F401  (registers the env id)
from excavator_env.envs.core import with_references
from excavator_env.envs.gym_env import ExcavatorEnv

SHORT = 25  # [control steps] episodes cut to this (one compiled step for both tests)
# [-] share of pixels a moved front and its pressure bars change: they cover a few percent of
# the frame; a frame that ignores the state changes none
MOVED_PIXEL_SHARE = 1e-3
# [B] a video with frames in it: an mp4 container without any is a few hundred bytes
MIN_VIDEO_BYTES = 1000


def _short_env() -> ExcavatorEnv:
    env = ExcavatorEnv(render_mode="rgb_array")
    p = env.params
    env.set_params(with_references(p, p.x_ref[:SHORT], p.v_ref[:SHORT]))
    return env


def test_frames_follow_the_front():
    """A moving front changes the frame; the same state draws the same frame."""
    env = _short_env()
    env.reset(seed=0)
    first = env.render()
    assert first.dtype == np.uint8 and first.shape == (400, 640, 3)
    np.testing.assert_array_equal(env.render(), first)
    for _ in range(SHORT - 1):
        env.step(np.ones(3, np.float32))
    assert np.mean(env.render() != first) > MOVED_PIXEL_SHARE  # the front and the bars moved


def test_record_video_writes_an_episode(tmp_path):
    from gymnasium.wrappers import RecordVideo  # needs moviepy: the video extra, in dev

    recorder = RecordVideo(_short_env(), str(tmp_path / "videos"), episode_trigger=lambda _: True)
    recorder.reset(seed=0)
    truncated = False
    while not truncated:
        _, _, _, truncated, _ = recorder.step(np.zeros(3, np.float32))
    recorder.close()
    videos = list((tmp_path / "videos").glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > MIN_VIDEO_BYTES

"""``record``: mp4 files with frames, PNG frames with the preference bars drawn."""

from __future__ import annotations

import matplotlib.image
import numpy as np

from sb3_dsach import DSACH
from sb3_dsach.workflow.cli import main


def test_record_writes_mp4_with_frames_and_png_frames(tmp_path):
    model = DSACH("MlpPolicy", "multilane-v0", policy_kwargs={"net_arch": [16, 16]}, buffer_size=100, seed=0)
    model.save(tmp_path / "model.zip")
    out = tmp_path / "video"
    assert main(["record", str(tmp_path / "model.zip"), "--episodes", "2", "--out", str(out), "--max-steps", "25",
                 "--frame-every", "10"]) == 0  # fmt: skip
    from moviepy import VideoFileClip

    for episode in range(2):
        clip = VideoFileClip(str(out / f"multilane-episode-{episode}.mp4"))
        try:
            frames = list(clip.iter_frames())
        finally:
            clip.close()
        assert 5 <= len(frames) <= 26  # the reset frame + one per step (fewer if the episode ended early)
        assert frames[-1].shape[2] == 3 and frames[-1].std() > 5.0
    pngs = sorted((out / "frames").glob("*.png"))
    assert len(pngs) >= 4
    image = matplotlib.image.imread(pngs[0])[..., :3]
    # the preference panel (light background) sits in the bottom-right corner of the frame
    h, w = image.shape[:2]
    corner, centre = image[int(0.7 * h) :, int(0.85 * w) :], image[: int(0.3 * h), : int(0.3 * w)]
    assert corner.mean() > centre.mean() + 0.1
    assert np.abs(np.diff(corner, axis=1)).max() > 0.2  # bars and labels, not a flat patch

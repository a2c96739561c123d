"""Render the frame shown in docs/environment.md: ``python docs/make_env_frame.py``.

Drives the ego with a simple lane-keeping controller towards the first junction, sets
example action-preference values and saves ``docs/images/multilane_frame.png``.
"""

from pathlib import Path

import gymnasium as gym
import numpy as np
from PIL import Image

import sb3_dsach  # noqa: F401

OUT = Path(__file__).resolve().parent / "images" / "multilane_frame.png"


def lane_keeping(env) -> np.ndarray:
    """Proportional steering to the reference lane, hold the acceleration at 0."""
    x, y, phi, u, v, w = env.state
    y_ref = env.geometry.lane_centre(env.ref_lane)
    delta = -0.04 * (y - y_ref) - 0.6 * phi - 0.1 * w
    return np.array([np.clip(-env.a_x / 0.25, -1, 1), np.clip((delta - env.delta) / 0.0065, -1, 1)])


def main() -> None:
    env = gym.make(
        "multilane-v0", render_mode="rgb_array", config={"reference_redraw_rate": 0.0, "junctions": 1}
    )
    env.reset(seed=11)
    u = env.unwrapped
    for _ in range(400):
        junction = u.geometry.junctions[0]
        if u.state[0] > junction.box_lo - 35.0:
            break
        _, _, terminated, truncated, _ = env.step(lane_keeping(u))
        if terminated or truncated:
            env.reset()
    u.set_action_preferences({"left": 41.3, "keep": 57.9, "right": 50.2})
    Image.fromarray(env.render()).save(OUT)
    print(
        f"saved {OUT} (ego at x = {u.state[0]:.1f} m, junction at {junction.x:.1f} m, "
        f"{np.degrees(junction.theta):.0f} deg, {u.n_vehicles} vehicles)"
    )


if __name__ == "__main__":
    main()

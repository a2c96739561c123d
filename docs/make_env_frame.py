"""Render the frame shown in README.md and docs/environment.md: ``python docs/make_env_frame.py``.

Drives the ego with the scripted driver (``sb3_dsach.envs.scripted``) towards the first
junction and saves the first frame in which a moving crossing vehicle is inside the
conflict area ahead of the ego, with example action-preference values, as
``docs/images/multilane_frame.png``.
"""

from pathlib import Path

import gymnasium as gym
import numpy as np
from PIL import Image

import sb3_dsach  # noqa: F401
from sb3_dsach.envs.scripted import make_scripted_driver
from sb3_dsach.envs.traffic import CV

OUT = Path(__file__).resolve().parent / "images" / "multilane_frame.png"
SEED = 20


def crossing_inside(u) -> bool:
    """Is a moving crossing vehicle on the main road (inside the conflict area), ahead of the ego?"""
    tr, jn = u.traffic, u.geometry.junctions[0]
    if not tr.n_cross or not jn.box_lo - 45.0 < u.state[0] < jn.box_lo - 10.0:
        return False
    c = tr.cross
    y = tr.vehicles()[1][tr.n_main :]
    inside = np.abs(y) < 0.5 * u.geometry.half_width
    return bool(np.any(inside & (c[CV] > 1.0)))


def main() -> None:
    env = gym.make(
        "multilane-v0", render_mode="rgb_array", config={"reference_redraw_rate": 0.0, "junctions": 1}
    )
    obs, _ = env.reset(seed=SEED)
    u = env.unwrapped
    driver = make_scripted_driver("idm", u)
    for _ in range(600):
        if crossing_inside(u):
            break
        obs, _, terminated, truncated, _ = env.step(driver(obs))
        if terminated or truncated:
            raise RuntimeError(f"seed {SEED}: the episode ended before a crossing vehicle was inside the junction")
    else:
        raise RuntimeError(f"seed {SEED}: no crossing vehicle inside the junction")
    junction = u.geometry.junctions[0]
    u.set_action_preferences({"left": 41.3, "keep": 57.9, "right": 50.2})
    Image.fromarray(env.render()).save(OUT)
    print(
        f"saved {OUT} (ego at x = {u.state[0]:.1f} m, junction at {junction.x:.1f} m, "
        f"{np.degrees(junction.theta):.0f} deg, {u.n_vehicles} vehicles)"
    )


if __name__ == "__main__":
    main()

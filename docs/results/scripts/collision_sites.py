"""Where the collisions of an evaluation happen: at a junction or on the open main road.

    python docs/results/scripts/collision_sites.py EVAL_DIR [EVAL_DIR ...]

EVAL_DIR is the output of ``python -m sb3_dsach evaluate`` (metrics.json + steps.csv). For each
episode that ended in a collision the scenario is rebuilt from its seed and the env config of
metrics.json, and the ego's x at the crash is compared with each junction's conflict area
(``Junction.box_lo .. box_hi``, widened by one ego length either side).
"""

import json
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np

import sb3_dsach  # noqa: F401  (registers multilane-v0)
from sb3_dsach.workflow.evaluation.results import read_steps


def collision_sites(eval_dir: Path) -> dict:
    metrics = json.loads((eval_dir / "metrics.json").read_text())
    steps = read_steps(eval_dir / "steps.csv")
    env = gym.make("multilane-v0", config=metrics.get("env_config", {}))
    sites = {"junction": 0, "main_road": 0}
    speeds = {"junction": [], "main_road": []}
    crashed = np.flatnonzero(steps["crashed"] == "True")
    for i in crashed:
        env.reset(seed=int(steps["seed"][i]))
        margin = float(env.unwrapped.config["ego_length"])
        x = float(steps["x"][i])
        at = any(j.box_lo - margin <= x <= j.box_hi + margin for j in env.unwrapped.geometry.junctions)
        site = "junction" if at else "main_road"
        sites[site] += 1
        speeds[site].append(float(steps["speed"][i]))
    env.close()
    return {
        "eval_dir": str(eval_dir),
        "episodes": int(metrics.get("episodes", len(np.unique(steps["episode"])))),
        "collisions": int(crashed.size),
        **sites,
        "mean_speed_at_crash": {k: (float(np.mean(v)) if v else None) for k, v in speeds.items()},
    }


if __name__ == "__main__":
    for arg in sys.argv[1:]:
        print(json.dumps(collision_sites(Path(arg))))

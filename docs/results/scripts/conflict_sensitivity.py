"""How much a 98-float model's action depends on its conflict block.

    python docs/results/scripts/conflict_sensitivity.py MODEL.zip [--episodes 6] [--seed-base 11000000]

Drives the model (deterministic, no reference selection) on the validation scenarios, keeps every
observation, and asks the policy again with the block set to its "nothing" reading (``0, 80, 80,
10, 10``, docs/environment.md). Prints one JSON line: the actor's first-layer column norms (the
93 old inputs' mean, the 5 new ones), and the mean |change of a[0]| where a conflict area is in
reach, where a committed crossing vehicle is predicted (t_in < 10 s) and where no area is in
reach, with the mean a[0] with and without the block in the crossing states.
"""

import argparse
import json

import numpy as np

from sb3_dsach.envs.conflicts import CONFLICT_HORIZON
from sb3_dsach.envs.observation import OBS_SIZE
from sb3_dsach.workflow.evaluation.scenarios import evaluation_config, held_out_seeds, make_env
from sb3_dsach.workflow.models import load_model


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("model")
    parser.add_argument("--episodes", type=int, default=6)
    parser.add_argument("--seed-base", type=int, default=11_000_000)
    parser.add_argument("--max-steps", type=int, default=400)
    args = parser.parse_args()
    model = load_model(args.model, device="cpu")
    if model.observation_space.shape[0] <= OBS_SIZE:
        raise SystemExit(f"{args.model!r} reads {model.observation_space.shape[0]} floats: no conflict block")
    env = make_env("multilane-v0", evaluation_config(), agent=model)
    scale = env.unwrapped.observation_scale
    seen = []
    for seed in held_out_seeds(args.episodes, args.seed_base):
        obs, _ = env.reset(seed=seed)
        for _ in range(args.max_steps):
            action, _ = model.predict(obs, deterministic=True)
            seen.append(obs)
            obs, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                break
    real = np.array(seen)
    none = real.copy()
    reach = float(env.unwrapped.config["perception_distance"])
    none[:, OBS_SIZE:] = np.array([0.0, reach, reach, CONFLICT_HORIZON, CONFLICT_HORIZON]) * scale[OBS_SIZE:]
    a_real, _ = model.predict(real, deterministic=True)
    a_none, _ = model.predict(none, deterministic=True)
    present = real[:, OBS_SIZE] > 0.5
    crossing = present & (real[:, OBS_SIZE + 3] / scale[OBS_SIZE + 3] < CONFLICT_HORIZON)
    change = np.abs(a_real[:, 0] - a_none[:, 0])
    weight = model.policy.actor.latent_pi[0].weight.detach().cpu().numpy()
    norms = np.linalg.norm(weight, axis=0)

    def mean(x):
        return round(float(x.mean()), 4) if x.size else None

    print(json.dumps({
        "model": args.model,
        "steps": int(real.shape[0]),
        "first_layer_column_norm": {"old_mean": round(float(norms[:OBS_SIZE].mean()), 3),
                                    "new": [round(float(v), 3) for v in norms[OBS_SIZE:]]},
        "mean_abs_change_a0": {"area_in_reach": mean(change[present]), "crossing_vehicle_predicted": mean(change[crossing]),
                               "no_area": mean(change[~present])},
        "steps_area_in_reach": int(present.sum()),
        "steps_crossing_vehicle_predicted": int(crossing.sum()),
        "mean_a0_crossing": {"with_block": mean(a_real[crossing, 0]), "nothing_reading": mean(a_none[crossing, 0])},
    }))  # fmt: skip


if __name__ == "__main__":
    main()

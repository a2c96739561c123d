"""Does the actor learn the driver's labels in states it has not seen? (the DAgger labels' diagnostic)

    python docs/results/scripts/label_generalization.py MODEL.zip [--episodes 800] [--seed-base 30000000]
        [--fit-steps 10000] [--labels FILE.npz] [--out FILE.json]

Drives the model (deterministic, no reference selection) on ``--episodes`` short scenarios from
``--seed-base`` (not the validation or held-out seeds) and has the scripted driver
(``follow_reference=True``, as ``train --driver-labels``) label every state with its action: the
pairs ``train --driver-labels`` adds to the cloning set. ``--labels`` keeps them in (or reads
them from) an .npz file. Every fifth episode is a test episode. From the model's own actor, plain
behaviour cloning (Adam 3e-4, batch 256) is fitted to the first quarter and to all of the other
episodes, and the test episodes' squared error per action dimension (a0 on the driver's braking
labels too, deceleration >= 0.5 m/s^2) is printed as one JSON line per checkpoint. A label that
is a learnable function of the observation has its test error fall as the fit and the data grow.

``--gain G`` (default 1: the driver's own action) labels a0 with the increment that closes 1/G
of the gap between the ego's acceleration and the driver's desired one in a step,
``clip((a_des - a_x) / (G * DELTA_AX_MAX), -1, 1)``: a smoother target for the same driver. Each
row also gives ``r2_a0``, 1 - (test error / test label variance), so that gains compare.
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import os
import time
from typing import Any

import numpy as np
import torch as th

from sb3_dsach.envs.dynamics import DELTA_AX_MAX
from sb3_dsach.envs.scripted import make_scripted_driver
from sb3_dsach.workflow.evaluation.scenarios import evaluation_config, held_out_seeds, make_env
from sb3_dsach.workflow.models import load_model

BRAKING = 0.5  # m/s^2, DriverLabelCallback's default brake_threshold
CHECKPOINTS = (0, 1000, 3000, 10000, 30000)


def label_states(model: Any, episodes: int, seed_base: int, max_steps: int = 400) -> dict[str, np.ndarray]:
    """The model's states on ``episodes`` scenarios with the driver's (scaled) action in each:
    ``obs``, ``action``, ``braking`` (the driver decelerates >= BRAKING), ``episode``, and the
    driver's desired acceleration ``desired`` and the ego's ``a_x`` [m/s^2] (for :func:`relabel`)."""
    env = make_env("multilane-v0", evaluation_config(), agent=model)
    driver = make_scripted_driver("idm", env, follow_reference=True)
    out: dict[str, list] = {"obs": [], "action": [], "braking": [], "episode": [], "desired": [], "a_x": []}
    for k, seed in enumerate(held_out_seeds(episodes, seed_base)):
        obs, _ = env.reset(seed=seed)
        for _ in range(max_steps):
            label = driver()
            desired = float(driver.last["acceleration"])
            out["obs"].append(obs)
            out["action"].append(model.policy.scale_action(np.asarray(label, dtype=np.float32)))
            out["braking"].append(desired <= -BRAKING)
            out["episode"].append(k)
            out["desired"].append(desired)
            out["a_x"].append(float(env.unwrapped.a_x))
            action, _ = model.predict(obs, deterministic=True)
            obs, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                break
    return {
        "obs": np.asarray(out["obs"], dtype=np.float32),
        "action": np.asarray(out["action"], dtype=np.float32),
        "braking": np.asarray(out["braking"], dtype=bool),
        "episode": np.asarray(out["episode"], dtype=np.int64),
        "desired": np.asarray(out["desired"], dtype=np.float32),
        "a_x": np.asarray(out["a_x"], dtype=np.float32),
    }


def relabel(data: dict[str, np.ndarray], gain: float) -> dict[str, np.ndarray]:
    """``data`` with a0 = clip((desired - a_x) / (gain * DELTA_AX_MAX), -1, 1); gain 1 keeps the
    driver's own action (it is that increment)."""
    if not (math.isfinite(gain) and gain >= 1.0):
        raise ValueError(f"gain must be a finite number >= 1, got {gain!r}")
    if gain == 1.0:
        return data
    action = data["action"].copy()
    action[:, 0] = np.clip((data["desired"] - data["a_x"]) / (gain * DELTA_AX_MAX), -1.0, 1.0)
    return {**data, "action": action}


def test_errors(actor: Any, obs: th.Tensor, action: th.Tensor, braking: np.ndarray) -> dict[str, float | None]:
    """Mean squared error of the actor's mean action per dimension (a0 also on braking labels)."""
    with th.no_grad():
        err = (actor(obs, deterministic=True) - action).pow(2).cpu().numpy()
    var = float(action[:, 0].var())
    return {
        "a0": round(float(err[:, 0].mean()), 4),
        "r2_a0": round(1.0 - float(err[:, 0].mean()) / var, 4) if var > 0 else None,
        "a1": round(float(err[:, 1].mean()), 4),
        "a0_braking": round(float(err[braking, 0].mean()), 4) if braking.any() else None,
    }


def fit(
    actor: Any, train: dict[str, np.ndarray], test: dict[str, np.ndarray], steps: int, seed: int = 0
) -> list[dict[str, Any]]:
    """Plain behaviour cloning of ``actor`` (a copy) on ``train``; the test errors at each checkpoint."""
    actor = copy.deepcopy(actor)
    gen = th.Generator().manual_seed(seed)
    opt = th.optim.Adam(actor.parameters(), lr=3e-4)
    x, y = th.as_tensor(train["obs"]), th.as_tensor(train["action"])
    tx, ty = th.as_tensor(test["obs"]), th.as_tensor(test["action"])
    rows = []
    for k in range(steps + 1):
        if k in CHECKPOINTS or k == steps:
            rows.append({"step": k, "test": test_errors(actor, tx, ty, test["braking"])})
        if k == steps:
            break
        idx = th.randint(len(x), (256,), generator=gen)
        loss = (actor(x[idx], deterministic=True) - y[idx]).pow(2).sum(dim=-1).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    return rows


def split(data: dict[str, np.ndarray]) -> tuple[dict[str, dict[str, np.ndarray]], dict[str, np.ndarray]]:
    """Train sets (the first quarter of the train episodes, all of them) and the test set (every
    fifth episode)."""
    ep = data["episode"]
    test = ep % 5 == 0
    train_eps = np.unique(ep[~test])
    quarter = np.isin(ep, train_eps[: max(1, len(train_eps) // 4)])
    pick = lambda m: {k: v[m] for k, v in data.items()}  # noqa: E731
    return {"quarter": pick(quarter), "all": pick(~test)}, pick(test)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("model")
    parser.add_argument("--episodes", type=int, default=800)
    parser.add_argument("--seed-base", type=int, default=30_000_000)
    parser.add_argument("--max-steps", type=int, default=400)
    parser.add_argument("--fit-steps", type=int, default=10000)
    parser.add_argument("--labels", help=".npz with the labelled states: read if it exists, else written")
    parser.add_argument("--out", help="also write the JSON lines' content to this file")
    parser.add_argument("--gain", type=float, default=1.0, help="a0 labels close 1/GAIN of the acceleration gap per step")
    args = parser.parse_args()
    if args.episodes < 5:
        raise SystemExit(f"--episodes must be >= 5 (every fifth episode is a test one), got {args.episodes}")
    th.set_num_threads(1)
    model = load_model(args.model, device="cpu")
    t0 = time.time()
    if args.labels and os.path.exists(args.labels):
        with np.load(args.labels) as f:
            data = {k: f[k] for k in f.files}
    else:
        data = label_states(model, args.episodes, args.seed_base, args.max_steps)
        if args.labels:
            np.savez_compressed(args.labels, **data)
    if data["obs"].shape[1] != model.observation_space.shape[0]:
        raise SystemExit(f"the labels hold {data['obs'].shape[1]}-float states, the model reads {model.observation_space.shape[0]}")
    if args.gain != 1.0 and "desired" not in data:
        raise SystemExit(f"--gain {args.gain} needs labels with the desired acceleration: {args.labels} has none")
    try:
        data = relabel(data, args.gain)
    except ValueError as exc:
        raise SystemExit(f"--gain: {exc}") from None
    trains, test = split(data)
    head = {
        "model": args.model,
        "pairs": int(len(data["obs"])),
        "episodes": int(len(np.unique(data["episode"]))),
        "test_pairs": int(len(test["obs"])),
        "braking_share": round(float(data["braking"].mean()), 4),
        "gain": args.gain,
        "labelled_in_s": round(time.time() - t0),
    }
    print(json.dumps(head), flush=True)
    result: dict[str, Any] = {**head, "fits": {}}
    for name, train in trains.items():
        rows = fit(model.policy.actor, train, test, args.fit_steps)
        result["fits"][name] = {"train_pairs": int(len(train["obs"])), "curve": rows}
        for row in rows:
            print(json.dumps({"train_set": name, "train_pairs": int(len(train["obs"])), **row}), flush=True)
    if args.out:
        with open(args.out, "w") as f:
            json.dump(result, f, indent=1)


if __name__ == "__main__":
    main()

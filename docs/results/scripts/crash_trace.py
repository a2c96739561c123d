"""Step by step, the last seconds of one evaluation episode: the model's action, the driver's, and
the crossing vehicles the model observes.

    python docs/results/scripts/crash_trace.py MODEL.zip --seed 11000011 [--long-route] [--last 62] [--every 2]

Replays the episode as ``evaluate`` does (deterministic policy, reference selection) and, for the
last ``--last`` steps, prints: step, ego x [m] and speed [m/s], the model's ``a[0]`` (increment of
a_x) and the scripted driver's (asked in the model's state; it changes nothing), the driver's
reason and desired acceleration, the step's cost, and every observed vehicle whose heading crosses
the road (|sin| > 0.5 of the relative heading): its slot, x and y in the ego frame [m] and speed.
A model that reads the conflict observation (98 floats) also gets its block: ``conf`` d_in, d_out
[m], t_in, t_out [s] (``-`` when no conflict area is in reach).
"""

import argparse

import numpy as np

from sb3_dsach.envs.observation import BLOCKS, N_SURROUNDING, OBS_SIZE, SUR_FEATURES
from sb3_dsach.envs.scripted import make_scripted_driver
from sb3_dsach.workflow.evaluation.metrics import episode_outcome
from sb3_dsach.workflow.evaluation.rollout import rollout_episode
from sb3_dsach.workflow.evaluation.scenarios import evaluation_config, make_env
from sb3_dsach.workflow.models import load_model
from sb3_dsach.workflow.reference_selection import ReferenceSelector


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("model")
    parser.add_argument("--seed", type=int, required=True)
    parser.add_argument("--long-route", action="store_true")
    parser.add_argument("--last", type=int, default=62)
    parser.add_argument("--every", type=int, default=2)
    args = parser.parse_args()
    model = load_model(args.model)
    env = make_env("multilane-v0", evaluation_config(long_route=args.long_route), agent=model)
    driver = make_scripted_driver("idm", env, follow_reference=True)
    selector = ReferenceSelector(model, 10, 0.01, None)
    rows = []

    def agent(obs):
        mu, _ = model.predict(obs, deterministic=True)
        a_d = driver(obs)
        u = env.unwrapped
        o = np.asarray(obs, dtype=np.float64).ravel() / u.observation_scale
        rows.append((u.state[0], u.state[3], float(np.ravel(mu)[0]), float(a_d[0]), dict(driver.last), o))
        return mu

    records = rollout_episode(env, agent, args.seed, episode=0, selector=selector)
    print(f"seed {args.seed}: {episode_outcome(records[-1])} after {len(records)} steps")
    head = "step  x[m]  u[m/s]  mu_a0  driver_a0  driver(reason, acc)  cost  crossing vehicles observed [slot x y v]"
    print(head + ("  conf d_in d_out t_in t_out" if rows and rows[0][5].size > OBS_SIZE else ""))
    for t in range(max(len(rows) - args.last, 0), len(rows), args.every):
        x, u, mu0, d0, last, o = rows[t]
        slots = o[BLOCKS["o_sur"] : OBS_SIZE].reshape(N_SURROUNDING, SUR_FEATURES)  # x, y, cos, sin, v, length, width, mask
        seen = " ".join(
            f"[{k}] {s[0]:5.1f} {s[1]:5.1f} {s[4]:4.1f}" for k, s in enumerate(slots) if s[7] > 0.5 and abs(s[3]) > 0.5
        )
        print(
            f"{t:4d} {x:7.1f} {u:5.2f} {mu0:6.2f} {d0:6.2f}  {last['reason']:>7s} {last['acceleration']:5.2f}"
            f"  {records[t]['cost']:6.2f}  {seen}" + _conflict(o)
        )


def _conflict(o: np.ndarray) -> str:
    if o.size <= OBS_SIZE:
        return ""
    present, d_in, d_out, t_in, t_out = o[OBS_SIZE:]
    return f"  conf {d_in:5.1f} {d_out:5.1f} {t_in:4.1f} {t_out:4.1f}" if present > 0.5 else "  conf -"


if __name__ == "__main__":
    main()

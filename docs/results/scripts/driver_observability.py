"""Which of the driver's braking labels can its own rules reproduce from the observation?

    python docs/results/scripts/driver_observability.py LABELS.npz [--brake 0.5] [--out FILE.json]

``LABELS.npz``: the labelled states of ``label_generalization.py --labels`` (a model's states on
short scenarios, the driver's desired acceleration ``desired`` in each; 98 floats for the
conflict block's rows). The driver (``IDMDriver``, ``follow_reference=True`` as in
``train --driver-labels``) reads the env's state; this script applies its rules, with its own
parameters, to what the observation holds, and says in how many of the states where the driver
brakes (desired <= -``--brake`` m/s^2) the rules from the observation brake too:

- ``follow``: rules 1-3 (free road, IDM and the braking-distance check behind the nearest vehicle
  of the slots in the ego's lane band ahead, the junction speed cap from the conflict block's
  d_in);
- ``+ crossing``: crossing vehicles of the slots that are, or within 1 + ``time_margin`` s at
  their speed and heading will be, in the ego's lane band ahead count as standing obstacles (the
  driver does this for *committed* crossing vehicles, which the observation does not mark);
- ``+ yield``: rule 4 from the conflict block (its first committed crossing vehicle's t_in,
  t_out against the ego's own window at the driver's accelerations).

The states where none of them brakes are split by what is in the observation there: a junction
in the conflict block, and a reference lane other than the ego's lane (the driver then holds the
reference lane once it is clear and brakes for that lane's leader; ``reference_band_reproduces``:
the share of those the same rules reproduce with the reference lane's band in place of the
ego's). ``either_band``: the rules with the leaders of both bands, which lane the driver holds
being its own state. Prints one JSON object.
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np

from sb3_dsach.envs.config import MULTILANE_DEFAULTS as DEFAULT_CONFIG
from sb3_dsach.envs.conflicts import travel_time
from sb3_dsach.envs.dynamics import AX_MAX, AX_MIN
from sb3_dsach.envs.observation import BLOCKS, N_SURROUNDING, OBS_SIZE, SUR_FEATURES, observation_scale_vector
from sb3_dsach.envs.scripted import IDMDriver


def observed(obs: np.ndarray, config: dict = DEFAULT_CONFIG) -> dict[str, np.ndarray]:
    """SI quantities of a batch of observations (93 or 98 floats)."""
    conflict = obs.shape[1] > OBS_SIZE
    raw = obs.astype(np.float64) / observation_scale_vector(config["observation_scales"], conflict)
    lane_width = float(config["lane_width"])
    sur = raw[:, BLOCKS["o_sur"] : BLOCKS["o_sur"] + N_SURROUNDING * SUR_FEATURES].reshape(-1, N_SURROUNDING, SUR_FEATURES)
    u = raw[:, BLOCKS["o_ego"]]
    ref = BLOCKS["o_ref"]
    out = {
        "u": u,
        "v_ref": u - raw[:, ref + 4],  # preview 0: e_v = u - v_ref
        "e_y": raw[:, ref + 1],  # ego minus the reference lane's centre
        # the ego's offset from its own lane's centre, from the distance to the right road edge
        "offset": np.mod(raw[:, 1], lane_width) - 0.5 * lane_width,
        "x": sur[:, :, 0], "y": sur[:, :, 1], "cos": sur[:, :, 2], "sin": sur[:, :, 3], "v": sur[:, :, 4],
        "length": sur[:, :, 5], "width": sur[:, :, 6], "mask": sur[:, :, 7] > 0.5,
    }  # fmt: skip
    if conflict:
        c = raw[:, OBS_SIZE:]
        out.update(present=c[:, 0] > 0.5, d_in=c[:, 1], d_out=c[:, 2], t_in=c[:, 3], t_out=c[:, 4])
    return out


def _follow(f: dict, driver: IDMDriver, gap: np.ndarray, v_lead: np.ndarray, v0: np.ndarray) -> np.ndarray:
    """The driver's own car-following law (``IDMDriver._follow``: IDM + braking-distance check) per
    state; gap inf: free road."""
    return np.array([
        driver._follow(u, v00, g if math.isfinite(g) else None, vl)
        for u, g, vl, v00 in zip(f["u"], gap, v_lead, v0)
    ])  # fmt: skip


_travel_time = np.vectorize(travel_time, otypes=[float])  # the driver's travel_time, per state


def rules_from_observation(f: dict, driver: IDMDriver, ego_length: float, lane_width: float) -> dict[str, np.ndarray]:
    """Desired acceleration per state by the driver's rules applied to the observation:
    ``follow``, ``crossing`` (follow + crossing vehicles in the band soon) and ``yield``
    (crossing + rule 4 from the conflict block; equal to ``crossing`` without the block)."""
    u = f["u"]
    lane_c = -f["offset"][:, None]  # the ego's lane centre in the ego frame
    half_front = 0.5 * ego_length
    v0 = f["v_ref"].copy()
    if "present" in f:
        ahead = f["present"] & (f["d_in"] > 0.0)
        cap = np.sqrt(driver.v_junction**2 + 2.0 * driver.approach_braking * np.maximum(f["d_in"], 0.0))
        v0 = np.where(ahead, np.minimum(v0, cap), v0)
    same = f["mask"] & (np.abs(f["cos"]) >= 0.7)
    gap = f["x"] - 0.5 * f["length"] - half_front
    band = np.abs(f["y"] - lane_c) < 0.5 * lane_width + 0.5 * f["width"]
    leader = same & band & (gap > -0.5 * f["length"])
    g_lead = np.where(leader, gap, np.inf)
    k = np.argmin(g_lead, axis=1)
    rows = np.arange(len(u))
    g1, v1 = g_lead[rows, k], (f["v"] * f["cos"])[rows, k]
    out = {"follow": np.clip(_follow(f, driver, g1, v1, v0), AX_MIN, AX_MAX)}
    # crossing vehicles that are, or within 1 + time_margin s will be, in the band ahead: standing
    crossing = f["mask"] & (np.abs(f["cos"]) < 0.7) & (f["x"] > 0.0)
    g_cross = np.full(len(u), np.inf)
    for tau in np.linspace(0.0, 1.0 + driver.time_margin, 11):
        y_tau = f["y"] + f["v"] * f["sin"] * tau
        inside = crossing & (np.abs(y_tau - lane_c) < 0.5 * lane_width + 0.5 * f["length"])
        g_cross = np.minimum(g_cross, np.where(inside, f["x"] - 0.5 * f["width"] - half_front, np.inf).min(axis=1))
    nearer = g_cross < g1
    g2, v2 = np.where(nearer, g_cross, g1), np.where(nearer, 0.0, v1)
    out["crossing"] = np.clip(_follow(f, driver, g2, v2, v0), AX_MIN, AX_MAX)
    acc = out["crossing"].copy()
    if "present" in f:
        v_cruise = np.maximum(f["v_ref"], 1.0)  # the driver's v_cruise
        t_e_in = _travel_time(f["d_in"], u, AX_MAX, v_cruise)
        t_e_out = _travel_time(f["d_out"], u, 0.5 * AX_MAX, v_cruise)
        committed = f["t_in"] < 0.999 * 10.0  # the block reads its horizon when no vehicle comes
        clash = f["present"] & committed & (f["t_in"] < t_e_out + driver.time_margin) & (f["t_out"] > t_e_in - driver.time_margin)
        d_stop = f["d_in"] - driver.stop_margin
        can_stop = (d_stop > 0.0) & (u * u / (2.0 * driver.max_braking) <= d_stop + 0.5)
        need = u * u / (2.0 * np.maximum(d_stop - 0.3, 0.1))
        acc = np.where(clash & can_stop & (need > 0.4), np.minimum(acc, -need), acc)
    out["yield"] = np.clip(acc, AX_MIN, AX_MAX)
    return out


def breakdown(
    desired: np.ndarray,
    rules: dict[str, np.ndarray],
    f: dict,
    brake: float,
    lane_width: float,
    reference_rules: dict[str, np.ndarray] | None = None,
) -> dict:
    """Shares of the driver's braking states (desired <= -brake) each rule set reproduces, the
    false brakes, and what the observation shows where none reproduces it."""
    brakes = desired <= -brake
    if not brakes.any():
        raise ValueError(f"no state where the driver brakes by {brake} m/s^2 or more")
    res: dict = {"states": int(len(desired)), "driver_braking_share": round(float(brakes.mean()), 4)}
    for name, acc in rules.items():
        hit = acc <= -brake
        res[name] = {
            "braking_reproduced": round(float(hit[brakes].mean()), 3),
            "false_brakes": round(float(hit[~brakes].mean()), 4),
            "median_abs_error_elsewhere": round(float(np.median(np.abs(acc - desired)[~brakes])), 3),
        }
    missed = brakes & (rules["yield"] > -brake)
    junction = f["present"] & (f["d_in"] > -2.0 * lane_width) if "present" in f else np.zeros(len(desired), bool)
    other_ref = np.abs(f["e_y"] - f["offset"]) > 0.5 * lane_width
    n = max(int(missed.sum()), 1)
    res["not_reproduced"] = {
        "share_of_braking": round(float(missed.sum() / brakes.sum()), 3),
        "junction_in_block": round(float((missed & junction).sum() / n), 3),
        "reference_lane_elsewhere": round(float((missed & other_ref).sum() / n), 3),
        "neither": round(float((missed & ~junction & ~other_ref).sum() / n), 3),
    }
    if reference_rules is not None:
        sel = missed & other_ref
        share = float((reference_rules["yield"][sel] <= -brake).mean()) if sel.any() else 0.0
        res["not_reproduced"]["reference_band_reproduces"] = round(share, 3)
        either = np.minimum(rules["yield"], reference_rules["yield"]) <= -brake  # leaders of both bands
        res["either_band"] = {
            "braking_reproduced": round(float(either[brakes].mean()), 3),
            "false_brakes": round(float(either[~brakes].mean()), 4),
        }
    return res


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("labels")
    parser.add_argument("--brake", type=float, default=0.5, help="braking label: desired <= -BRAKE m/s^2")
    parser.add_argument("--out")
    args = parser.parse_args()
    if not (math.isfinite(args.brake) and args.brake > 0.0):
        raise SystemExit(f"--brake must be a finite number > 0, got {args.brake}")
    with np.load(args.labels) as data:
        if "desired" not in data.files:
            raise SystemExit(f"{args.labels} has no 'desired' (label it with label_generalization.py --labels)")
        obs, desired = data["obs"], data["desired"].astype(np.float64)
    f = observed(obs)
    cfg = DEFAULT_CONFIG
    driver = IDMDriver(None, follow_reference=True)
    length, width = float(cfg["ego_length"]), float(cfg["lane_width"])
    rules = rules_from_observation(f, driver, length, width)
    reference = rules_from_observation({**f, "offset": f["e_y"]}, driver, length, width)  # the reference lane's band
    try:
        res = {"labels": args.labels, **breakdown(desired, rules, f, args.brake, width, reference)}
    except ValueError as exc:
        raise SystemExit(str(exc)) from None
    print(json.dumps(res))
    if args.out:
        with open(args.out, "w") as fh:
            json.dump(res, fh, indent=1)


if __name__ == "__main__":
    main()

"""What a hierarchical-PER batch is made of, against the buffer's share (from a run's checkpoint).

    python docs/results/scripts/per_composition.py <checkpoint>_replay_buffer.pkl
    python docs/results/scripts/per_composition.py <...>.pkl --settings squared_td:1.0:0.5 abs_td:0.6:0.5 abs_td:0.6:1.0

Without ``--settings`` the buffer is sampled as stored. Each ``indicator:alpha:kappa`` setting
recomputes every stored transition's priority from its last TD error (the stored leaves of a
``squared_td`` buffer with alpha 1 are ``delta^2 + eps``) and samples with that rule: the
batch composition the same TD errors give under another priority rule.
"""

from __future__ import annotations

import argparse
import json
import pickle

import numpy as np
import torch

from sb3_dsach.replay.prioritized import EVENT_TYPES
from sb3_dsach.workflow.checkpoint import _expand_buffer

torch.set_num_threads(1)


def composition(buf, batches: int, seed: int) -> dict:
    np.random.seed(seed)
    n = buf.size() * buf.n_envs
    ev = buf.event_types.reshape(-1)[:n]
    dones = buf.dones.reshape(-1)[:n]
    timeouts = buf.timeouts.reshape(-1)[:n] if hasattr(buf, "timeouts") else np.zeros(n)
    terminal = (dones > 0) & (timeouts == 0)
    cnt = np.zeros(len(EVENT_TYPES))
    term, wmean = 0.0, []
    for _ in range(batches):
        s = buf.sample(256)
        cnt += np.bincount(buf.event_types.reshape(-1)[s.indices], minlength=len(EVENT_TYPES))
        term += float(s.dones.reshape(-1).cpu().numpy().mean())
        wmean.append(float(s.weights.reshape(-1).cpu().numpy().mean()))
    share = {t: float((ev == i).mean()) for i, t in enumerate(EVENT_TYPES)}
    batch = {t: float(c / cnt.sum()) for t, c in zip(EVENT_TYPES, cnt)}
    return {
        "transitions": int(n),
        "buffer_share": share,
        "batch_share": batch,
        "batch_over_buffer": {t: (batch[t] / share[t] if share[t] > 0 else None) for t in EVENT_TYPES},
        "buffer_terminal_share": float(terminal.mean()),
        "batch_terminal_share": term / batches,
        "mean_is_weight": float(np.mean(wmean)),
    }


def reprioritize(buf, indicator: str, alpha: float, kappa: float) -> None:
    """Replace every leaf by ``(pri + eps)^alpha`` from the stored ``delta^2 = leaf - eps`` (alpha-1 delta^2 buffers)."""
    if getattr(buf, "priority_indicator", "squared_td") != "squared_td" or buf.priority_exponent != 1.0:
        raise SystemExit("--settings needs a buffer stored with priority_indicator squared_td and alpha 1")
    n = buf.size() * buf.n_envs
    slots = np.arange(n)
    types = buf.event_types.reshape(-1)[:n]
    td_squared = np.zeros(n)
    for k, tree in enumerate(buf.trees):
        mine = slots[types == k]
        td_squared[mine] = np.maximum(tree[mine] - buf.priority_eps, 0.0)
    pri = np.sqrt(td_squared) if indicator == "abs_td" else td_squared
    leaves = (pri + buf.priority_eps) ** alpha
    for k, tree in enumerate(buf.trees):
        mine = slots[types == k]
        tree.update(mine, leaves[mine])
    buf.priority_indicator, buf.priority_exponent, buf.type_share_exponent = indicator, alpha, kappa
    buf.max_priority = float(leaves.max())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("buffer")
    parser.add_argument("--settings", nargs="*", default=None, help="indicator:alpha:kappa, e.g. abs_td:0.6:1.0")
    parser.add_argument("--batches", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    with open(args.buffer, "rb") as fh:
        stored = pickle.load(fh)
    stored = _expand_buffer(stored) if type(stored).__name__ == "_CompactReplayBuffer" else stored
    if not args.settings:
        print(json.dumps(composition(stored, args.batches, args.seed), indent=1))
        return
    out = {}
    for setting in args.settings:
        indicator, alpha, kappa = setting.split(":")
        buf = pickle.loads(pickle.dumps(stored))
        reprioritize(buf, indicator, float(alpha), float(kappa))
        out[setting] = composition(buf, args.batches, args.seed)
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()

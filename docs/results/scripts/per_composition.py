"""What a hierarchical-PER batch is made of, against the buffer's share (from a grid checkpoint)."""
import json
import pickle
import sys

import numpy as np
import torch

torch.set_num_threads(1)
from sb3_dsach.replay.prioritized import EVENT_TYPES

path = sys.argv[1]
with open(path, "rb") as fh:
    buf = pickle.load(fh)
from sb3_dsach.workflow.checkpoint import _expand_buffer

buf = _expand_buffer(buf) if type(buf).__name__ == "_CompactReplayBuffer" else buf
n = buf.size() * buf.n_envs
ev = buf.event_types.reshape(-1)[:n]
dones = buf.dones.reshape(-1)[:n]
timeouts = buf.timeouts.reshape(-1)[:n] if hasattr(buf, "timeouts") else np.zeros(n)
terminal = (dones > 0) & (timeouts == 0)
share = {t: float((ev == i).mean()) for i, t in enumerate(EVENT_TYPES)}
rng_batches = 200
cnt = np.zeros(len(EVENT_TYPES)); term = 0; wsum = []; wt = {t: [] for t in EVENT_TYPES}
for _ in range(rng_batches):
    s = buf.sample(256)
    types = buf.event_types.reshape(-1)[s.indices]
    cnt += np.bincount(types, minlength=len(EVENT_TYPES))
    d = s.dones.reshape(-1).cpu().numpy()
    term += float(d.mean())
    w = s.weights.reshape(-1).cpu().numpy()
    wsum.append(w.mean())
out = {"transitions": int(n), "buffer_share": share, "buffer_terminal_share": float(terminal.mean()),
       "batch_terminal_share": term / rng_batches, "mean_is_weight": float(np.mean(wsum)),
       "batch_share": {t: float(c / cnt.sum()) for t, c in zip(EVENT_TYPES, cnt)}}
print(json.dumps(out, indent=1))

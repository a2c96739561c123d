"""Actor gradients on PER batches vs uniform batches of the same replay buffer (grid checkpoint)."""
import json
import pickle
import sys

import numpy as np
import torch

torch.set_num_threads(1)
from sb3_dsach.workflow.checkpoint import _expand_buffer
from sb3_dsach.workflow.gradient_balance import gradient_balance
from sb3_dsach.workflow.models import load_model

model = load_model(sys.argv[1], "dsach")
with open(sys.argv[2], "rb") as fh:
    buf = _expand_buffer(pickle.load(fh))
n = buf.size()
rng = np.random.default_rng(0)
per_obs = np.concatenate([buf.sample(256).observations.cpu().numpy() for _ in range(8)])
uni_obs = buf.observations[rng.integers(0, n, 256 * 8), 0]
torch.manual_seed(0)
out = {"per_batches": gradient_balance(model, per_obs), "uniform_batches": gradient_balance(model, uni_obs)}
print(json.dumps(out, indent=1))

"""Cost of the hierarchical prioritized replay against the plain cost replay buffer.

Two measurements, each interleaved over rounds (median reported) so machine noise hits
both buffers alike:

1. buffer only: one batch of 256 = ``sample`` (+ ``update_priorities`` for the prioritized
   buffer), at 1e5 and 1e6 stored transitions of multilane-v0's shape (93-float
   observations); the 1e6 row shows the cost does not grow with the buffer (sum trees);
2. a whole DSACH gradient step (``train(1, 256)``, networks [256, 256, 256]) with each
   buffer, as the ratio the user pays per update.

Buffers are filled by writing their arrays directly (and, for the prioritized buffer,
one batched tree update) with random data and a realistic event mix (1 % collision,
0.2 % out-of-area, 5 % braking): filling through ``add`` would only make the benchmark slow.

Usage::

    python benchmarks/replay_speed.py [--rounds 7] [--threads 2]

Writes ``benchmarks/results/replay_speed.json``.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch as th

from sb3_dsach import DSACH
from sb3_dsach.replay.cost_buffers import CostReplayBuffer
from sb3_dsach.replay.prioritized import EVENT_TYPES, HierarchicalPrioritizedReplayBuffer

RESULTS = Path(__file__).resolve().parent / "results" / "replay_speed.json"
EVENT_MIX = {"normal": 0.938, "braking": 0.05, "collision": 0.01, "out_of_area": 0.002}


def filled(buffer_class, size: int, obs_space, act_space, seed: int = 0):
    rng = np.random.default_rng(seed)
    buf = buffer_class(size, obs_space, act_space, device="cpu")
    buf.observations[:] = rng.standard_normal(buf.observations.shape, dtype=np.float32)
    buf.next_observations[:] = rng.standard_normal(buf.next_observations.shape, dtype=np.float32)
    buf.actions[:] = rng.uniform(-1, 1, buf.actions.shape).astype(np.float32)
    buf.rewards[:] = rng.standard_normal(buf.rewards.shape, dtype=np.float32)
    buf.costs[:] = rng.exponential(1.0, buf.costs.shape).astype(np.float32)
    buf.full, buf.pos = True, 0
    if isinstance(buf, HierarchicalPrioritizedReplayBuffer):
        events = rng.choice(len(EVENT_TYPES), size=size, p=[EVENT_MIX[e] for e in EVENT_TYPES]).astype(np.int8)
        buf.event_types[:, 0] = events
        priorities = rng.exponential(1.0, size)
        for k in range(len(EVENT_TYPES)):
            slots = np.flatnonzero(events == k)
            buf.trees[k].update(slots, priorities[slots])
            buf.type_counts[k] = slots.size
    return buf


def time_batches(buf, n: int, batch_size: int = 256) -> float:
    rng = np.random.default_rng(1)
    start = time.perf_counter()
    for _ in range(n):
        batch = buf.sample(batch_size)
        if isinstance(buf, HierarchicalPrioritizedReplayBuffer):
            buf.update_priorities(batch.indices, rng.exponential(1.0, batch_size))
    return (time.perf_counter() - start) / n


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--batches", type=int, default=200, help="batches per round (buffer-only timing)")
    parser.add_argument("--steps", type=int, default=30, help="gradient steps per round")
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    th.set_num_threads(args.threads)

    env = gym.make("multilane-v0")
    obs_space, act_space = env.observation_space, env.action_space
    results: dict = {"args": vars(args), "machine": platform.processor() or platform.machine(), "buffer_only_ms": {}}
    for size in (100_000, 1_000_000):
        buffers = {name: filled(cls, size, obs_space, act_space) for name, cls in
                   (("CostReplayBuffer", CostReplayBuffer), ("HierarchicalPrioritized", HierarchicalPrioritizedReplayBuffer))}  # fmt: skip
        samples = {name: [] for name in buffers}
        for _ in range(args.rounds):
            for name, buf in buffers.items():
                samples[name].append(1e3 * time_batches(buf, args.batches))
        results["buffer_only_ms"][size] = {name: statistics.median(v) for name, v in samples.items()}
        del buffers

    models = {}
    for name, cls in (("CostReplayBuffer", CostReplayBuffer), ("HierarchicalPrioritized", HierarchicalPrioritizedReplayBuffer)):
        model = DSACH(  # the paper's actor schedule (policy_delay 2), as when the docs' table was measured
            "MlpPolicy", env, buffer_size=100_000, replay_buffer_class=cls, policy_delay=2, seed=0, device="cpu"
        )
        model.replay_buffer = filled(cls, 100_000, obs_space, act_space)
        model._setup_learn(1)
        model.train(2, 256)  # warm-up
        models[name] = model
    step_samples = {name: [] for name in models}
    for _ in range(args.rounds):
        for name, model in models.items():
            start = time.perf_counter()
            model.train(args.steps, 256)
            step_samples[name].append(1e3 * (time.perf_counter() - start) / args.steps)
    results["dsach_step_ms"] = {name: statistics.median(v) for name, v in step_samples.items()}
    step = results["dsach_step_ms"]
    results["dsach_step_ratio"] = step["HierarchicalPrioritized"] / step["CostReplayBuffer"]

    print("buffer only, ms per batch of 256 (sample + priority update):")
    print(f"{'stored':>10} {'CostReplayBuffer':>18} {'Hierarchical PER':>18} {'ratio':>7}")
    for size, row in results["buffer_only_ms"].items():
        plain, per = row["CostReplayBuffer"], row["HierarchicalPrioritized"]
        print(f"{size:>10,} {plain:>18.3f} {per:>18.3f} {per / plain:>7.2f}")
    print(f"\nDSACH gradient step ([256]*3, batch 256, 100k buffer): plain {step['CostReplayBuffer']:.2f} ms, "
          f"hierarchical PER {step['HierarchicalPrioritized']:.2f} ms, ratio {results['dsach_step_ratio']:.3f}")  # fmt: skip
    RESULTS.parent.mkdir(exist_ok=True)
    RESULTS.write_text(json.dumps(results, indent=1, default=str) + "\n")
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()

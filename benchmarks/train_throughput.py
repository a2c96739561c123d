"""End-to-end training throughput of DSAC-H on multilane-v0 against its gradient steps alone.

The paper trains 2e5 iterations; one iteration = a sample batch of 20 env steps + one
gradient step (batch 256, ``[256]*3`` GELU networks, the hierarchical prioritized replay).
This script times, in one run and per torch thread count:

* ``e2e``: ``DSACH.learn`` for K iterations at the paper's config from the bundled
  ``zoo_configs/dsach.yml`` (its ``multilane-v0`` entry) on a buffer filled past
  ``learning_starts``; collection path per arm (below);
* ``bare``: the same K gradient steps alone, ``model.train(K, 256)`` on the same filled buffer
  (the compute every path must pay).

The two alternate in rounds (``--rounds``), so background load hits both alike; the
overhead ratio is e2e / bare of each round, the median over rounds is reported, and the
paper's budget is extrapolated as 2e5 x (e2e seconds per iteration).

Arms: ``batched`` = ``MultiLaneVecEnv`` with 20 scenes, ``train_freq 1`` (the configs'
default path); ``single`` = one ``gym.make`` env with ``train_freq 20`` (the path before
``MultiLaneVecEnv``; ``--arms batched single``).

Memory (``--memory``): the resident memory of a process holding a DSAC-H model with a
full 1e6-transition hierarchical prioritized buffer (arrays written to, so that every page is
resident), measured in a fresh subprocess.

    python benchmarks/train_throughput.py                       # 1 and 2 threads, batched and single
    python benchmarks/train_throughput.py --update-docs         # also rewrites docs/benchmarks.md's section

Writes ``benchmarks/results/train_throughput.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAPER_ITERATIONS = 200_000
SECTION = "## Training throughput"


def paper_setup(buffer_size: int):
    from sb3_dsach.workflow.training import prepare_hyperparams, read_hyperparams
    from sb3_dsach.zoo_configs import conf_file

    hyperparams = read_hyperparams(conf_file("dsach"), "multilane-v0")
    setup = prepare_hyperparams(hyperparams)
    kwargs = dict(setup.algo_kwargs)
    kwargs["buffer_size"] = buffer_size
    return setup, kwargs


def build(arm: str, seed: int, buffer_size: int):
    import gymnasium as gym
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    from sb3_dsach import DSACH, make_multilane_vec_env

    setup, kwargs = paper_setup(buffer_size)
    if arm == "batched":
        env = make_multilane_vec_env(setup.n_envs, seed=seed)
        kwargs["train_freq"] = 1
        per_iteration = setup.n_envs
    elif arm == "single":
        env = DummyVecEnv([lambda: Monitor(gym.make("multilane-v0"))])
        env.seed(seed)
        kwargs["train_freq"] = setup.n_envs  # 20 env steps, one gradient step
        per_iteration = setup.n_envs
    else:
        raise ValueError(f"unknown arm {arm!r}")
    model = DSACH(env=env, seed=seed, device="cpu", verbose=0, **kwargs)
    return model, per_iteration


def time_arm(arm: str, threads: int, iterations: int, rounds: int, seed: int) -> dict:
    import torch as th

    th.set_num_threads(threads)
    model, per_iteration = build(arm, seed, buffer_size=200_000)
    warm = model.learning_starts + 50 * per_iteration  # fill past learning_starts, a few updates
    model.learn(warm)
    per_round = max(iterations // rounds, 1)
    e2e, bare = [], []
    for _ in range(rounds):
        start = time.perf_counter()
        model.learn(per_round * per_iteration, reset_num_timesteps=False)
        e2e.append((time.perf_counter() - start) / per_round)
        start = time.perf_counter()
        model.train(per_round, model.batch_size)
        bare.append((time.perf_counter() - start) / per_round)
    ratios = [a / b for a, b in zip(e2e, bare)]
    e2e_s = statistics.median(e2e)
    return {
        "arm": arm,
        "threads": threads,
        "iterations": per_round * rounds,
        "e2e_ms_per_iteration": 1e3 * e2e_s,
        "bare_ms_per_gradient_step": 1e3 * statistics.median(bare),
        "overhead_ratio": statistics.median(ratios),
        "env_steps_per_s": per_iteration / e2e_s,
        "iterations_per_s": 1.0 / e2e_s,
        "paper_budget_minutes": PAPER_ITERATIONS * e2e_s / 60.0,
    }


def memory_probe() -> dict:
    """RSS of a DSAC-H model with a full 1e6-transition prioritized buffer (run in a fresh process)."""
    import numpy as np
    import torch as th

    th.set_num_threads(1)
    model, _ = build("batched", 0, buffer_size=1_000_000)
    buf = model.replay_buffer
    for name in ("observations", "next_observations", "actions", "rewards", "costs", "dones", "timeouts"):
        array = getattr(buf, name, None)
        if array is not None:
            array[...] = 1  # touch every page
    buf.event_types[...] = 0
    for tree in buf.trees:
        tree.tree[...] = 1.0
    rss_kib = next(
        int(line.split()[1]) for line in Path("/proc/self/status").read_text().splitlines() if line.startswith("VmRSS")
    )
    arrays = sum(a.nbytes for a in vars(buf).values() if isinstance(a, np.ndarray))
    arrays += sum(tree.tree.nbytes for tree in buf.trees)
    return {
        "buffer_transitions": int(buf.buffer_size * buf.n_envs),
        "buffer_arrays_gib": arrays / 2**30,
        "process_rss_gib": rss_kib / 2**20,
    }


def update_docs(results: dict, path: Path) -> None:
    lines = [
        SECTION,
        "",
        "`python benchmarks/train_throughput.py --update-docs` (rewrites this section). DSAC-H at the",
        "paper's config (bundled `zoo_configs/dsach.yml`, hierarchical prioritized replay, batch 256,",
        "`[256]*3` GELU), one iteration = 20 env steps + 1 gradient step; `bare` = the same gradient steps",
        "alone on the same buffer, timed in alternating rounds; paper budget = 2e5 x e2e per iteration.",
        f"Machine: {results['machine']}.",
        "",
        "| path | torch threads | e2e ms / iteration | bare ms / step | overhead ratio | env steps/s | paper budget (min) |",
        "|---|---|---|---|---|---|---|",
    ]
    names = {"batched": "MultiLaneVecEnv(20), train_freq 1", "single": "1 env, train_freq 20"}
    for row in results["timings"]:
        lines.append(
            f"| {names[row['arm']]} | {row['threads']} | {row['e2e_ms_per_iteration']:.1f} | "
            f"{row['bare_ms_per_gradient_step']:.1f} | {row['overhead_ratio']:.2f} | "
            f"{row['env_steps_per_s']:.0f} | {row['paper_budget_minutes']:.0f} |"
        )
    if results.get("memory"):
        mem = results["memory"]
        lines += [
            "",
            f"Memory: a process with a DSAC-H model and a full {mem['buffer_transitions']:.0e}-transition "
            f"hierarchical prioritized buffer holds {mem['process_rss_gib']:.2f} GiB "
            f"({mem['buffer_arrays_gib']:.2f} GiB of it the buffer's arrays): two runs fit in 24 GiB many times over.",
        ]
    text = path.read_text() if path.exists() else "# Benchmarks\n"
    block = "\n".join(lines) + "\n"
    pattern = re.compile(rf"^{re.escape(SECTION)}\n.*?(?=^## |\Z)", re.S | re.M)
    text = pattern.sub(block + "\n", text) if pattern.search(text) else text.rstrip() + "\n\n" + block
    path.write_text(text)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--iterations", type=int, default=600, help="timed iterations per arm and thread count")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--arms", nargs="+", default=["batched", "single"], choices=["batched", "single"])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--memory", action=argparse.BooleanOptionalAction, default=True)
    parser.add_argument("--memory-probe", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "train_throughput.json")
    parser.add_argument("--update-docs", action="store_true")
    args = parser.parse_args()
    if args.memory_probe:
        print(json.dumps(memory_probe()))
        return
    timings = []
    for threads in args.threads:
        for arm in args.arms:
            row = time_arm(arm, threads, args.iterations, args.rounds, args.seed)
            timings.append(row)
            print(
                f"{arm:8s} threads {threads}: e2e {row['e2e_ms_per_iteration']:.1f} ms/iter, bare "
                f"{row['bare_ms_per_gradient_step']:.1f} ms, ratio {row['overhead_ratio']:.2f}, "
                f"{row['env_steps_per_s']:.0f} env steps/s, paper budget {row['paper_budget_minutes']:.0f} min",
                flush=True,
            )
    memory = None
    if args.memory:
        out = subprocess.run(
            [sys.executable, __file__, "--memory-probe"],
            capture_output=True,
            text=True,
            check=True,
            env={**os.environ, "OMP_NUM_THREADS": "1"},
        )
        memory = json.loads(out.stdout.strip().splitlines()[-1])
        print(f"memory: {memory}")
    results = {
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, {platform.python_version()}",
        "timings": timings,
        "memory": memory,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(results, indent=2) + "\n")
    if args.update_docs:
        update_docs(results, ROOT / "docs" / "benchmarks.md")


if __name__ == "__main__":
    main()

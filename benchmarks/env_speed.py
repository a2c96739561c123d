"""Steps per second of multilane-v0 against highway-env's highway-v0, measured in the same run.

Yardstick: ``highway-v0`` with ``ContinuousAction``, ``simulation_frequency =
policy_frequency = 10`` and ``vehicles_count`` = the mean number of traffic vehicles
multilane-v0 simulated in the same scene (``env.unwrapped.n_vehicles``). Both run random
actions (uniform, drawn beforehand) from a fixed seed, single process, resets included.

Batched scenes: ``MultiLaneVecEnv`` with ``--vec-envs`` (20) default scenes, random actions,
auto-resets included, with the compiled backend (numba, the default) and the numpy reference,
against the single env's steps/s of the default scene in the same run (bars: >= 20,000 env
steps/s and >= 5x the single env).

Scenes: the default config (training scene), a dense one (``traffic_density_scale`` 1.4,
flows U[1000, 1200] veh/h), and the default traffic on a 500 m and a 12 km route (20
junctions) to show that the cost per step does not grow with the route length.

    python benchmarks/env_speed.py                 # prints a table, writes benchmarks/results/env_speed.json
    python benchmarks/env_speed.py --update-docs   # also rewrites the "## Environment" section of docs/benchmarks.md
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import sb3_dsach  # noqa: F401  (registers multilane-v0)

ROOT = Path(__file__).resolve().parents[1]
SCENES = {
    "default": {},
    "dense": {"traffic_density_scale": 1.4, "flow_range": [1000.0, 1200.0]},
    "route_500m": {"route_length": 500.0, "junctions": 1, "duration": 1000.0},
    "route_12km": {"route_length": 12000.0, "junctions": 20, "duration": 1000.0},
}


def run(env: gym.Env, steps: int, seed: int) -> dict:
    """Steps/s over ``steps`` random-action steps (resets included) and the mean vehicle count.

    The actions are drawn beforehand (uniform in the action box), so that the sampler's own
    cost is not measured.
    """
    low, high = env.action_space.low, env.action_space.high
    actions = np.random.default_rng(seed).uniform(low, high, size=(steps, *low.shape)).astype(np.float32)
    env.reset(seed=seed)
    counts, resets = [], 0
    count = getattr(env.unwrapped, "n_vehicles", None)
    start, cpu_start = time.perf_counter(), time.process_time()
    for k in range(steps):
        _, _, terminated, truncated, _ = env.step(actions[k])
        if count is not None:
            counts.append(env.unwrapped.n_vehicles)
        if terminated or truncated:
            env.reset()
            resets += 1
    elapsed = time.perf_counter() - start
    cpu = time.process_time() - cpu_start
    return {
        "steps": steps,
        "seconds": elapsed,
        "steps_per_s": steps / elapsed,
        "cpu_seconds": cpu,
        "cpu_steps_per_s": steps / cpu,
        "resets": resets,
        "mean_vehicles": float(np.mean(counts)) if counts else None,
    }


def run_batched(n_envs: int, vec_steps: int, seed: int, backend: str = "numba", warmup: int = 20) -> dict:
    """Env steps/s of ``MultiLaneVecEnv(n_envs, backend=backend)`` over ``vec_steps`` random-action
    steps (auto-resets included), after ``warmup`` untimed steps (numba loads its compiled kernels
    from the cache, or compiles them, at the first call)."""
    from sb3_dsach.envs.vec_env import MultiLaneVecEnv

    env = MultiLaneVecEnv(n_envs, backend=backend)
    env.seed(seed)
    env.reset()
    low, high = env.action_space.low, env.action_space.high
    rng = np.random.default_rng(seed)
    for _ in range(warmup):
        env.step(rng.uniform(low, high, size=(n_envs, *low.shape)))
    actions = rng.uniform(low, high, size=(vec_steps, n_envs, *low.shape))
    resets = 0
    start, cpu_start = time.perf_counter(), time.process_time()
    for k in range(vec_steps):
        _, _, dones, _ = env.step(actions[k])
        resets += int(dones.sum())
    elapsed = time.perf_counter() - start
    cpu = time.process_time() - cpu_start
    env.close()
    steps = vec_steps * n_envs
    return {
        "n_envs": n_envs,
        "backend": backend,
        "steps": steps,
        "seconds": elapsed,
        "steps_per_s": steps / elapsed,
        "cpu_seconds": cpu,
        "cpu_steps_per_s": steps / cpu,
        "resets": resets,
    }


def highway_yardstick(vehicles: int, steps: int, seed: int) -> dict:
    import highway_env  # noqa: F401  (registers highway-v0)

    env = gym.make(
        "highway-v0",
        config={
            "action": {"type": "ContinuousAction"},
            "vehicles_count": vehicles,
            "simulation_frequency": 10,
            "policy_frequency": 10,
            "duration": 1000,
        },
    )
    out = run(env, steps, seed)
    out["vehicles_count"] = vehicles
    env.close()
    return out


def update_docs(results: dict, path: Path) -> None:
    """Replace the "## Environment" section of docs/benchmarks.md (other sections untouched)."""
    rows = results["scenes"]
    lines = [
        "## Environment",
        "",
        "`benchmarks/env_speed.py` (random actions, single process, resets included; "
        "yardstick: `highway-v0`, ContinuousAction, simulation = policy frequency = 10 Hz, "
        "`vehicles_count` = the mean traffic count of the multilane-v0 scene, measured in the same run).",
        f"Machine: {results['machine']}, 1-min load average {results['load_average_start']:.1f} at the start and "
        f"{results['load_average_end']:.1f} at the end (other jobs share the cores); command: `{results['command']}`.",
        "",
        "Wall-clock steps/s depend on the load of the shared machine; the CPU-time columns "
        "(`time.process_time`) are the steadier measure.",
        "",
        "| scene | mean vehicles | multilane-v0 steps/s (wall / CPU) | highway-v0 steps/s, same count (wall / CPU) "
        "| ratio (wall / CPU) |",
        "|---|---|---|---|---|",
    ]
    for name, r in rows.items():
        hw = r.get("highway_v0")
        ml = r["multilane"]
        hw_s = f"{hw['steps_per_s']:.1f} / {hw['cpu_steps_per_s']:.1f}" if hw else "-"
        ratio = f"{r['ratio']:.0f}x / {r['cpu_ratio']:.0f}x" if hw else "-"
        lines.append(
            f"| {name} | {ml['mean_vehicles']:.0f} | {ml['steps_per_s']:.0f} / {ml['cpu_steps_per_s']:.0f} "
            f"| {hw_s} | {ratio} |"
        )
    flat = results["route_length_ratio"]
    lines += [
        "",
        f"Route length: CPU-time steps/s on the 12 km route / on the 500 m route = {flat:.2f} "
        "(traffic exists only in the streaming window, so the cost per step is flat).",
        "",
    ]
    text = path.read_text() if path.exists() else "# Benchmarks\n\n## Algorithms\n\n## Environment\n"
    text = _replace_section(text, "## Environment", "\n".join(lines))
    vec = results.get("batched")
    if vec:
        single = rows["default"]["multilane"]
        vec_np = results.get("batched_numpy")
        vec_lines = [
            "## Batched scenes",
            "",
            f"`MultiLaneVecEnv({vec['n_envs']})` (`sb3_dsach.make_multilane_vec_env`): all scenes' traffic in one set "
            'of arrays; the per-vehicle loops compiled (`backend="numba"`, the default) or vectorised numpy '
            '(`backend="numpy"`, the reference); random actions, auto-resets included, measured in the same run '
            f"as the single env above (`{results['command']}`).",
            "",
            "| env | env steps/s (wall / CPU) | x single env (wall / CPU) |",
            "|---|---|---|",
            f"| single `multilane-v0`, default scene | {single['steps_per_s']:.0f} / {single['cpu_steps_per_s']:.0f} "
            "| 1.0x / 1.0x |",
            f"| `MultiLaneVecEnv({vec['n_envs']})`, numba | {vec['steps_per_s']:.0f} / {vec['cpu_steps_per_s']:.0f} "
            f"| {vec['ratio']:.1f}x / {vec['cpu_ratio']:.1f}x |",
        ]
        if vec_np:
            vec_lines.append(
                f"| `MultiLaneVecEnv({vec_np['n_envs']})`, numpy | {vec_np['steps_per_s']:.0f} / "
                f"{vec_np['cpu_steps_per_s']:.0f} | {vec_np['ratio']:.1f}x / {vec_np['cpu_ratio']:.1f}x |"
            )
        vec_lines += [
            "",
            "Bars (issue 10): >= 20,000 env steps/s with 20 scenes and >= 5x the single env.",
            "",
        ]
        text = _replace_section(text, "## Batched scenes", "\n".join(vec_lines), after="## Environment")
    path.write_text(text)


def _replace_section(text: str, header: str, section: str, after: str | None = None) -> str:
    """Replace the section ``header`` (up to the next ``## ``); a missing one goes after ``after`` (or at the end)."""
    pattern = re.compile(rf"^{re.escape(header)}\n.*?(?=^## |\Z)", re.S | re.M)
    if pattern.search(text):
        return pattern.sub(lambda _: section + "\n", text)
    if after is not None:
        anchor = re.compile(rf"^{re.escape(after)}\n.*?(?=^## |\Z)", re.S | re.M)
        match = anchor.search(text)
        if match:
            return text[: match.end()] + section + "\n" + text[match.end() :]
    return text.rstrip("\n") + "\n\n" + section + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--steps", type=int, default=5000, help="multilane-v0 steps per scene")
    parser.add_argument("--yardstick-steps", type=int, default=300, help="highway-v0 steps per scene")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--vec-envs", type=int, default=20, help="scenes of the MultiLaneVecEnv run (0: skip it)"
    )
    parser.add_argument(
        "--vec-steps", type=int, default=1000, help="MultiLaneVecEnv steps (x vec-envs env steps)"
    )
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "env_speed.json")
    parser.add_argument(
        "--update-docs", action="store_true", help="rewrite the Environment section of docs/benchmarks.md"
    )
    args = parser.parse_args()

    results: dict = {
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}",
        "command": "python benchmarks/env_speed.py" + (" --update-docs" if args.update_docs else ""),
        "load_average_start": os.getloadavg()[0],
        "scenes": {},
    }
    for name, cfg in SCENES.items():
        env = gym.make("multilane-v0", config=cfg)
        ml = run(env, args.steps, args.seed)
        env.close()
        entry = {"config": cfg, "multilane": ml}
        if name in ("default", "dense"):
            hw = highway_yardstick(round(ml["mean_vehicles"]), args.yardstick_steps, args.seed)
            entry["highway_v0"] = hw
            entry["ratio"] = ml["steps_per_s"] / hw["steps_per_s"]
            entry["cpu_ratio"] = ml["cpu_steps_per_s"] / hw["cpu_steps_per_s"]
        results["scenes"][name] = entry
        hw_txt = (
            f"  highway-v0 ({entry['highway_v0']['vehicles_count']} vehicles): "
            f"{entry['highway_v0']['steps_per_s']:7.1f} steps/s  ratio {entry['ratio']:6.1f}x "
            f"(CPU time: {entry['highway_v0']['cpu_steps_per_s']:.1f}, ratio {entry['cpu_ratio']:.1f}x)"
            if "ratio" in entry
            else ""
        )
        print(
            f"{name:11s} multilane-v0: {ml['steps_per_s']:7.0f} steps/s (CPU time {ml['cpu_steps_per_s']:.0f}; "
            f"{ml['mean_vehicles']:.0f} vehicles, "
            f"{ml['resets']} resets){hw_txt}",
            flush=True,
        )
    if args.vec_envs > 0:
        single = results["scenes"]["default"]["multilane"]
        for key, backend in (("batched", "numba"), ("batched_numpy", "numpy")):
            vec = run_batched(args.vec_envs, args.vec_steps, args.seed, backend=backend)
            vec["ratio"] = vec["steps_per_s"] / single["steps_per_s"]
            vec["cpu_ratio"] = vec["cpu_steps_per_s"] / single["cpu_steps_per_s"]
            results[key] = vec
            print(
                f"MultiLaneVecEnv({vec['n_envs']}, backend={backend!r}): {vec['steps_per_s']:7.0f} env steps/s "
                f"(CPU time {vec['cpu_steps_per_s']:.0f}; {vec['resets']} resets): {vec['ratio']:.1f}x the "
                f"single env (CPU time {vec['cpu_ratio']:.1f}x)",
                flush=True,
            )
        results["numba_over_numpy"] = (
            results["batched"]["cpu_steps_per_s"] / results["batched_numpy"]["cpu_steps_per_s"]
        )
        print(f"numba / numpy backend (CPU time): {results['numba_over_numpy']:.2f}x")
    results["route_length_ratio"] = (
        results["scenes"]["route_12km"]["multilane"]["cpu_steps_per_s"]
        / results["scenes"]["route_500m"]["multilane"]["cpu_steps_per_s"]
    )
    print(f"12 km / 500 m steps/s ratio (CPU time): {results['route_length_ratio']:.2f}")
    results["load_average_end"] = os.getloadavg()[0]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(results, indent=2))
    if args.update_docs:
        update_docs(results, ROOT / "docs" / "benchmarks.md")


if __name__ == "__main__":
    main()

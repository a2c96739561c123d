"""Which long routes end in a collision, across evaluations of the same routes.

    python docs/results/scripts/route_crashes.py [--min-share S] METRICS.json [METRICS.json ...]

Reads the ``per_episode`` rows of each ``evaluate --long-route`` metrics file (the same seed
base for all) and prints, for each route, in how many of the evaluations it ends in a collision,
then, for each evaluation, its collisions and km with and without the routes that end in a
collision in at least a share S of the evaluations (default 1.0: in every one). A route that
every model crashes on sets a floor under every model's count; the rest shows how far apart the
models really are.
"""

import argparse
import json
from collections import Counter
from pathlib import Path

from shield_table import collisions_and_km


def crashed_routes(metrics: dict) -> list[int]:
    """The seeds of the routes that end in a collision."""
    return [int(e["seed"]) for e in metrics["per_episode"] if e["outcome"] == "collision"]


def route_counts(runs: dict[str, dict]) -> Counter:
    """Route seed -> number of the evaluations in which it ends in a collision."""
    seeds = {name: [int(e["seed"]) for e in m["per_episode"]] for name, m in runs.items()}
    first = next(iter(seeds.values()))
    for name, s in seeds.items():
        if s != first:
            raise SystemExit(f"route_crashes: {name} drove other routes than the first file (seeds differ)")
    return Counter(seed for m in runs.values() for seed in crashed_routes(m))


def without(metrics: dict, routes: set[int]) -> tuple[int, float]:
    """Collisions and km of an evaluation with ``routes`` left out."""
    return collisions_and_km([e for e in metrics["per_episode"] if int(e["seed"]) not in routes])


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("metrics", nargs="+", type=Path, help="evaluate --long-route metrics.json files")
    parser.add_argument("--min-share", type=float, default=1.0, help="share of evaluations a route must crash in to be set aside")
    args = parser.parse_args(argv)
    if not 0.0 < args.min_share <= 1.0:
        raise SystemExit(f"route_crashes: --min-share must be in (0, 1], got {args.min_share}")
    runs = {str(p): json.loads(p.read_text()) for p in args.metrics}
    counts = route_counts(runs)
    n = len(runs)
    print(f"{n} evaluations; routes that end in a collision (route: evaluations):")
    print("  " + ", ".join(f"{seed}: {k}" for seed, k in sorted(counts.items(), key=lambda x: (-x[1], x[0]))))
    common = {seed for seed, k in counts.items() if k >= args.min_share * n}
    print(f"set aside (a collision in >= {args.min_share:.0%} of them): {sorted(common)}")
    for name, m in runs.items():
        c_all, km_all = without(m, set())
        c, km = without(m, common)
        print(f"{name}: {c_all} in {km_all:.0f} km; without those routes {c} in {km:.0f} km")


if __name__ == "__main__":
    main()

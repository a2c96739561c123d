"""Collisions per km on the first N long routes of evaluations that drove more (or as many).

    python docs/results/scripts/first_routes.py N METRICS.json [METRICS.json ...]

Reads the ``per_episode`` rows of each ``evaluate --long-route`` metrics file and prints, for
its first N routes, the collisions, the km driven, the rate per 1000 km and the out-of-area
ends, so that a shorter evaluation can be set beside longer ones on the same routes.
"""

import json
import sys
from pathlib import Path

from shield_table import collisions_and_km, first_episodes


def first_routes(path: Path, n: int) -> dict[str, float]:
    m = json.loads(path.read_text())
    try:
        episodes = first_episodes(m, n)
    except ValueError:
        raise SystemExit(f"first_routes: {path} has {len(m['per_episode'])} routes, fewer than {n}") from None
    collisions, km = collisions_and_km(episodes)
    return {
        "routes": n,
        "collisions": collisions,
        "km": km,
        "per_1000km": 1000.0 * collisions / km if km > 0 else float("nan"),
        "out_of_area": sum(e["outcome"] == "out_of_area" for e in episodes),
    }


def main(argv: list[str]) -> None:
    if len(argv) < 2 or not argv[0].isdigit() or int(argv[0]) < 1:
        raise SystemExit("usage: first_routes.py N METRICS.json [METRICS.json ...] (N a positive integer)")
    n = int(argv[0])
    for name in argv[1:]:
        s = first_routes(Path(name), n)
        print(
            f"{name}: {s['collisions']} in {s['km']:.0f} km ({s['per_1000km']:.0f} per 1000 km), "
            f"{s['out_of_area']} out of area"
        )


if __name__ == "__main__":
    main(sys.argv[1:])

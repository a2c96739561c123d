"""The cost-shield table of docs/results.md, from the committed metrics files.

    python docs/results/scripts/shield_table.py

For each of the two seventh-session models (us60 seed 0, and seed 1 = the shipped agent), and
for this session's sw07 seed 0 (the state-wise cost fine-tune of seed 1), the
unshielded and the shielded (``evaluate --cost-shield 0.7``) results on the same scenarios:
validation 50 short scenarios, the first 20 validation long routes, held-out 50 short scenarios
and the first 20 held-out long routes. The unshielded long-route cells are the first 20
episodes of the seventh session's 50-route runs (their ``per_episode`` outcomes and distances),
so both arms drive the same routes. A cell is "-" where that evaluation was not run. The last
line pools both seeds on the validation long routes: collisions in km, per 1000 km, and the
one-sided binomial p of the shielded arm's collisions given the total (the split expected from
the km driven).
"""

import json
import math
from pathlib import Path

R = Path(__file__).resolve().parents[1]
U = R / "warm_start_unsaturated"  # the unshielded runs of the seventh session
S = R / "cost_shield"  # this session's shielded runs

#: (model, arm) -> files of (val short, val long, held-out short, held-out long); only the
#: us60 rows enter the pooled line
RUNS = {
    (f"us60 seed {seed}", "none"): tuple(U / f"sg60d30_seed{seed}" / f"{name}_metrics.json" for name in ("val_short", "val_long", "heldout_short", "heldout_long"))
    for seed in (0, 1)
} | {
    (f"us60 seed {seed}", "shield 0.7"): tuple(S / f"s{seed}_b07_{name}" / "metrics.json" for name in ("val_short", "val_long20", "heldout_short", "heldout_long20"))
    for seed in (0, 1)
} | {
    ("sw07 seed 0", "none"): tuple(S / "sw07_seed0" / f"{name}_metrics.json" for name in ("val_short", "val_long", "heldout_short", "heldout_long")),
    ("sw07 seed 0", "shield 0.7"): tuple(S / f"sw07s0_b07_{name}" / "metrics.json" for name in ("val_short", "val_long20", "heldout_short", "heldout_long20")),
}  # fmt: skip
LONG_EPISODES = 20


def load(path: Path) -> dict | None:
    return json.loads(path.read_text()) if path.is_file() else None


def short_cell(m: dict | None) -> str:
    if m is None:
        return "-"
    return f"{m['arrival_rate']:.2f} / {m['collisions']} ({m['mean_speed']:.1f} m/s)"


def first_episodes(m: dict, n: int) -> list[dict]:
    """The ``per_episode`` records of the first ``n`` routes, in episode order."""
    episodes = sorted(m["per_episode"], key=lambda e: e["episode"])[:n]
    if len(episodes) < n:
        raise ValueError(f"{m.get('model')}: only {len(episodes)} long-route episodes, need {n}")
    return episodes


def collisions_and_km(episodes: list[dict]) -> tuple[int, float]:
    """Collisions and km over ``per_episode`` records."""
    return sum(e["outcome"] == "collision" for e in episodes), sum(e["distance_m"] for e in episodes) / 1000.0


def first_routes(m: dict | None, n: int = LONG_EPISODES) -> tuple[int, float] | None:
    """Collisions and km over the first ``n`` routes (the ``per_episode`` records)."""
    if m is None:
        return None
    if "per_episode" not in m:  # a summary of exactly n routes (shield_try.py's output)
        if m["episodes"] != n:
            raise ValueError(f"{m.get('model')}: a summary of {m['episodes']} routes, need {n}")
        return round(m["collision_rate"] * n), m["km_driven"]
    return collisions_and_km(first_episodes(m, n))


def long_cell(ck: tuple[int, float] | None) -> str:
    if ck is None:
        return "-"
    c, km = ck
    return f"{c} in {km:.0f} km ({1000 * c / km:.0f})"


def binomial_tail(k: int, n: int, p: float) -> float:
    """P(X <= k), X ~ Binomial(n, p)."""
    return sum(math.comb(n, i) * p**i * (1 - p) ** (n - i) for i in range(k + 1))


def main() -> None:
    print(
        "| model | shield | val 50: arrival / collisions | val long, first 20 | held-out 50 | held-out long, first 20 | shielded steps (val 50) |"
    )
    print("|---|---|---|---|---|---|---|")
    pooled = {}
    for model in ("us60 seed 0", "us60 seed 1", "sw07 seed 0"):
        for arm in ("none", "shield 0.7"):
            vs, vl, hs, hl = (load(p) for p in RUNS[(model, arm)])
            val_long = first_routes(vl)
            if val_long is not None and model.startswith("us60"):
                c0, k0 = pooled.get(arm, (0, 0.0))
                pooled[arm] = (c0 + val_long[0], k0 + val_long[1])
            share = (
                f"{vs['shielded_step_share']:.3f}" if vs is not None and "shielded_step_share" in vs else "-"
            )
            name = model + {"us60 seed 1": " (shipped before sw07)", "sw07 seed 0": " (shipped)"}.get(
                model, ""
            )
            print(
                f"| {name} | {arm} | {short_cell(vs)} | {long_cell(val_long)} | {short_cell(hs)} | {long_cell(first_routes(hl))} | {share} |"
            )
    if len(pooled) == 2:
        (cn, kn), (cs, ks) = pooled["none"], pooled["shield 0.7"]
        p = binomial_tail(cs, cn + cs, ks / (kn + ks))
        print(
            f"\nvalidation long routes, both us60 seeds: none {cn} in {kn:.0f} km ({1000 * cn / kn:.0f} per 1000 km), "
            f"shield 0.7 {cs} in {ks:.0f} km ({1000 * cs / ks:.0f}); one-sided binomial p = {p:.3f}"
        )


if __name__ == "__main__":
    main()

"""How far the second test against dsaclag_tuned is from being met, and why: the power of its
per-km condition against the retrained seed 0 alone (condition 5 of plan.txt, 09:52 UTC,
thirty-first session). The script runs no policy. It only reads the committed metrics files.

    python docs/results/scripts/second_test_power.py

Condition 5 is ``full_budget_table.rate_fewer`` (the conditional binomial on collisions per km) at
p < 0.025. The chosen arm (dsach_demonstrations, both seeds) has 2 collisions in 1185 km. The
retrained dsaclag_tuned seed 0 has 1 in 128 km, because it waits (0.9 m/s). The script prints:

- the fewest collisions seed 0 would have needed in its 128 km to meet the condition, and the km
  a chosen arm with no collision at all would need against seed 0's 1 in 128 km;
- the power of the condition (the chance of p < 0.025) for two true rates of that arm (seed 0's
  own estimate and the pooled arm's) and three distances it is made to drive. Two cases: the
  chosen arm's 2 in 1185 km held fixed, as the test had them, and a fresh draw of both arms at
  the chosen arm's measured rate;
- how many km of seed 0's driving 80 % power needs, and the hours of scoring that takes. The hours
  use seed 0's own scoring speed: km per wall-clock second of its 50 long routes, 2 envs.

This is a calculation about the test, not a new test. It changes no decision.
"""

from __future__ import annotations

from math import exp, lgamma, log

from full_budget_table import (
    DEMONSTRATIONS_ARM,
    FULL_EXPOSURE_LAG_ARM,
    RUNS,
    UNSEEN_SEED,
    pooled,
    rate_fewer,
    read,
)

ALPHA = 0.025
POWER = 0.8


def poisson_pmf(k: int, mean: float) -> float:
    """P(K = k), K ~ Poisson(mean)."""
    if mean < 0:
        raise ValueError(f"a Poisson mean must be >= 0, got {mean}")
    if mean == 0:
        return float(k == 0)
    return exp(-mean + k * log(mean) - lgamma(k + 1))


def _support(mean: float) -> range:
    """Counts 0..K that hold all but a negligible tail (< 1e-12) of Poisson(mean)."""
    return range(int(mean + 12 * mean**0.5 + 40))


def min_events_to_pass(
    chosen_events: int, chosen_km: float, other_km: float, alpha: float = ALPHA, max_events: int = 100_000
) -> int | None:
    """The fewest collisions of the other arm in ``other_km`` at which ``rate_fewer`` gives p <
    ``alpha`` for the chosen arm's ``chosen_events`` in ``chosen_km``; None if no count up to
    ``max_events`` does. ``rate_fewer`` falls as the other arm's count grows (the chosen arm's
    share of a larger total), so a bisection finds it."""

    def passes(k: int) -> bool:
        return rate_fewer(chosen_events, chosen_km, k, other_km) < alpha

    low, high = -1, 0  # passes(low) is false (or low = -1), passes(high) is true once found
    while not passes(high):
        if high >= max_events:
            return None
        low, high = high, min(max_events, 2 * high + 1)
    while high - low > 1:
        mid = (low + high) // 2
        low, high = (low, mid) if passes(mid) else (mid, high)
    return high


def km_to_pass_without_collisions(other_events: int, other_km: float, alpha: float = ALPHA) -> float | None:
    """The km beyond which a chosen arm with no collision at all gets p < ``alpha`` against the
    other arm's ``other_events`` in ``other_km``: p = (other_km / (km + other_km)) ** other_events,
    so km > other_km * (alpha ** (-1 / other_events) - 1). None where the other arm has none."""
    if other_events < 0:
        raise ValueError(f"other_events must be >= 0, got {other_events}")
    if other_events == 0:
        return None
    return other_km * (alpha ** (-1.0 / other_events) - 1.0)


def rate_test_power(
    other_rate: float,
    other_km: float,
    chosen_km: float,
    chosen_events: int | None = None,
    chosen_rate: float | None = None,
    alpha: float = ALPHA,
) -> float:
    """The chance that ``rate_fewer`` gives p < ``alpha``: the other arm's collisions are
    Poisson(``other_rate`` * ``other_km``). The chosen arm's are either held at ``chosen_events``,
    or Poisson(``chosen_rate`` * ``chosen_km``). Give exactly one of the two."""
    if (chosen_events is None) == (chosen_rate is None):
        raise ValueError("give exactly one of chosen_events and chosen_rate")
    for name, value in (("other_rate", other_rate), ("chosen_rate", chosen_rate)):
        if value is not None and value < 0:
            raise ValueError(f"{name} must be >= 0, got {value}")
    mean_x = other_rate * other_km
    if chosen_events is not None:
        chosen = [(chosen_events, 1.0)]
    else:
        mean_c = chosen_rate * chosen_km
        chosen = [(a, poisson_pmf(a, mean_c)) for a in _support(mean_c)]
    power = 0.0
    for a, weight in chosen:
        k_min = min_events_to_pass(a, chosen_km, other_km, alpha)
        if k_min is None:
            continue
        # rate_fewer falls as k grows, so the condition holds for every k >= k_min
        power += weight * (1.0 - sum(poisson_pmf(k, mean_x) for k in range(k_min)))
    return power


def km_for_power(
    other_rate: float,
    chosen_km: float,
    chosen_events: int | None = None,
    chosen_rate: float | None = None,
    power: float = POWER,
    alpha: float = ALPHA,
    max_km: float = 1e5,
) -> float | None:
    """The fewest km of the other arm at which ``rate_test_power`` reaches ``power``, in steps of
    10 km up to 2000 km and of 100 km beyond; None if it does not by ``max_km``. The power is not monotone in the km (the
    counts are discrete), so this is a scan, not a bisection."""
    km = 10.0
    while km <= max_km:
        if rate_test_power(other_rate, km, chosen_km, chosen_events, chosen_rate, alpha) >= power:
            return km
        km += 10.0 if km < 2000 else 100.0
    return None


def main() -> None:
    arms = pooled()
    chosen_events, chosen_km = arms[DEMONSTRATIONS_ARM]["long"]
    long = read(next(r[4] for r in RUNS if r[0] == FULL_EXPOSURE_LAG_ARM and r[1] == UNSEEN_SEED))
    seed_events, seed_km = int(long["collisions"]), float(long["km_driven"])
    km_per_hour = 3600.0 * float(long["km_driven"]) / float(long["wall_time_s"])
    pooled_events, pooled_km = arms[FULL_EXPOSURE_LAG_ARM]["long"]
    chosen_rate = chosen_events / chosen_km
    print(
        f"chosen arm: {chosen_events} in {chosen_km:.0f} km ({1000 * chosen_rate:.1f} per 1000 km); "
        f"dsaclag_tuned seed {UNSEEN_SEED}: {seed_events} in {seed_km:.0f} km, scored at {km_per_hour:.0f} km "
        f"per hour (2 envs); the pooled arm: {pooled_events} in {pooled_km:.0f} km"
    )
    k_min = min_events_to_pass(chosen_events, chosen_km, seed_km)
    print(
        f"fewest collisions of seed {UNSEEN_SEED} in its {seed_km:.0f} km for p < {ALPHA:g}: {k_min} "
        f"(p = {rate_fewer(chosen_events, chosen_km, k_min, seed_km):.2g}; with {k_min - 1}: "
        f"p = {rate_fewer(chosen_events, chosen_km, k_min - 1, seed_km):.2g})"
    )
    perfect = km_to_pass_without_collisions(seed_events, seed_km)
    print(
        f"a chosen arm with no collision at all against seed {UNSEEN_SEED}'s {seed_events} in {seed_km:.0f} km: "
        f"p < {ALPHA:g} only beyond {perfect:.0f} km of its driving"
    )
    rates = [
        (f"seed {UNSEEN_SEED}'s own estimate", seed_events / seed_km),
        ("the pooled arm's estimate", pooled_events / pooled_km),
    ]
    print()
    print(
        f"| true rate of the other arm [per 1000 km] | chosen arm | power at {seed_km:.0f} km | at 500 km | at 1000 km "
        f"| km for {POWER:.0%} power | hours of scoring for them |"
    )
    print("|---" * 7 + "|")
    for label, rate in rates:
        for case, kwargs in (
            (f"held at {chosen_events} in {chosen_km:.0f} km", {"chosen_events": chosen_events}),
            (f"drawn anew at {1000 * chosen_rate:.1f} per 1000 km", {"chosen_rate": chosen_rate}),
        ):
            powers = [rate_test_power(rate, km, chosen_km, **kwargs) for km in (seed_km, 500.0, 1000.0)]
            need = km_for_power(rate, chosen_km, **kwargs)
            need_cells = ["not by 1e5 km", "-"] if need is None else [f"{need:.0f}", f"{need / km_per_hour:.1f}"]
            cells = [f"{1000 * rate:.1f} ({label})", case, *(f"{p:.2f}" for p in powers), *need_cells]
            print("| " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()

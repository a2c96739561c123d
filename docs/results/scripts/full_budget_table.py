"""The full-budget comparison of docs/results.md (4e6 env steps on today's scene), from the committed metrics files.

    python docs/results/scripts/full_budget_table.py

One row per run: the 50 held-out scenarios (seeds 10_000_000 + i) and the 50 held-out 12 km long
routes (600 km), deterministic policy, reference selection on. A cell is "-" where that
evaluation was not run (or not yet: the grid is completed over several sessions). The last rows
are references at another budget: the shipped agent (the chosen DSAC-H, fine-tuned with the
driver's demonstrations beyond 4e6 env steps) and the rule-based driver:

    python -m sb3_dsach evaluate --scripted idm --episodes 50 --out benchmarks/results/scripted_idm
    python -m sb3_dsach evaluate --scripted idm --episodes 50 --long-route --out benchmarks/results/scripted_idm_long

A second table pools each arm's seeds at 4e6 env steps (the issue's bar: >= 2 seeds), a third
each seed's last scored model of at least 3.2e6 (80 % of the budget: the runs that did not end
inside their session are scored at a checkpoint fixed in plan.txt); each tests
the bar's direction against the chosen arm (DSAC-H, tuned): one-sided Fisher exact on the
scenarios that end in a collision, and the conditional binomial on the long route's collisions
per km driven (given the two arms' total, the chosen arm's share is binomial in its share of
the km). A small p says the chosen arm collides less; "-" where an arm has no such evaluation.
A fourth table holds the 4e6 models still on disk on the first 500 held-out scenarios
(plan.txt, twenty-ninth session), each arm with two seeds pooled:

    python -m sb3_dsach evaluate RUN/model.zip --episodes 500 --n-envs 1 --out DIR

Once the sixth arm (DSAC-H with the chosen settings from scratch, dsach_demonstrations) has its
scored 4e6 models, the script adds the pooled tables tested against it and plan.txt's decision
of the third bar for it against each baseline (bar_decision: arrival >= the baseline's and fewer
collisions on the scenarios, fewer per km on the long route with p < 0.05, and fewer on the 500
sets with p < 0.05 where the baseline has them for two seeds). Once dsaclag_tuned's seed 0 is
trained again and scored with its full exposure (all 50 long routes and the 500 set; plan.txt,
09:52 UTC, thirty-first session), it prints plan.txt's second test against that arm
(second_test_decision: the four conditions at p < 0.025, and the long route and the 500 set
against the retrained seed 0 alone).
"""

from __future__ import annotations

import json
from math import comb
from pathlib import Path

from shield_table import binomial_tail

R = Path(__file__).resolve().parents[1]
G = R / "grid_full"  # twenty-first session on: the grid's runs, one folder per run (experiment's names)
D = R / "grid_full_demo"  # the sixth arm's runs (twenty-eighth session on)
ROOT = R.parents[1]

#   arm, seed, env steps of the scored model, held-out 50 scenarios, held-out long route[, which run
#   of that seed: a note for the seed cell, where a seed was trained twice]
RUNS = [
    ("DSAC (dsac_tuned)", 0, "4e6", G / "dsac_tuned_seed0/heldout_metrics.json", G / "dsac_tuned_seed0/long_route_metrics.json"),
    ("DSAC-H, paper config (dsach)", 0, "4e6", R / "full_budget/heldout_metrics.json", None),
    ("DSAC-H, tuned (dsach_tuned)", 0, "4e6", R / "full_budget_tuned/heldout_metrics_4e6.json", R / "full_budget_tuned/long_route_metrics_4e6.json"),
    # DSACLag seed 0 did not reach 4e6 inside its session (plan.txt): two checkpoints, and its long
    # route on the first 10 of the 50 routes (a 3 m/s policy takes 30 000 steps per route)
    ("DSACLag (dsaclag_tuned; long route: its first 10 routes)", 0, "3.2e6", G / "dsaclag_tuned_seed0/heldout_metrics_3.2e6.json", G / "dsaclag_tuned_seed0/long_route_10_metrics_3.2e6.json"),
    ("DSACLag (dsaclag_tuned; long route: its first 10 routes)", 0, "3.6e6", G / "dsaclag_tuned_seed0/heldout_metrics_3.6e6.json", G / "dsaclag_tuned_seed0/long_route_10_metrics_3.6e6.json"),
    # twenty-third session: resumed from its 3.6e6 checkpoint to 4e6 (plan.txt)
    ("DSACLag (dsaclag_tuned; long route: its first 10 routes)", 0, "4e6", G / "dsaclag_tuned_seed0/heldout_metrics_4e6.json", G / "dsaclag_tuned_seed0/long_route_10_metrics_4e6.json"),
    ("DSAC (dsac_tuned)", 1, "4e6", G / "dsac_tuned_seed1/heldout_metrics.json", G / "dsac_tuned_seed1/long_route_metrics.json"),
    # seed 1 did not reach 4e6 by the time fixed in plan.txt (15:20 UTC): its last checkpoint before
    # it, 3.2e6 (the 3.6e6 one came 3 s after the time: EXTRA)
    ("DSAC-H, tuned (dsach_tuned)", 1, "3.2e6", G / "dsach_tuned_seed1/heldout_metrics_3.2e6.json", G / "dsach_tuned_seed1/long_route_metrics_3.2e6.json", "first run"),
    # twenty-fourth session: the first run's files were lost, seed 1 trained again from scratch with
    # 2 threads (plan.txt); at 4e6 it is seed 1's last scored model in both pooled tables
    ("DSAC-H, tuned (dsach_tuned)", 1, "4e6", G / "dsach_tuned_seed1_run2/heldout_metrics.json", G / "dsach_tuned_seed1_run2/long_route_metrics.json", "second run"),
    # twenty-fifth session: from scratch, alone with 2 threads, to 4e6 (plan.txt); it waits (4.6 m/s),
    # so its long route is its first 10 routes, as seed 0's
    ("DSACLag (dsaclag_tuned; long route: its first 10 routes)", 1, "4e6", G / "dsaclag_tuned_seed1/heldout_metrics_4e6.json", G / "dsaclag_tuned_seed1/long_route_10_metrics_4e6.json"),
    # twenty-fifth and twenty-sixth sessions: from scratch to 4e5, resumed from that checkpoint to 4e6
    # (plan.txt); it waits (0.67 m/s), so its long route is its first 10 routes (the seed cell says so;
    # seed 0 has no long route, so the arm has none pooled)
    ("DSAC-H, paper config (dsach)", 1, "4e6", G / "dsach_seed1/heldout_metrics.json", G / "dsach_seed1/long_route_10_metrics.json", "long route: its first 10 routes"),
    # a second DSACLag arm, pre-registered in plan.txt (19:14 UTC, twenty-sixth session): OmniSafe's
    # multiplier rule; seed 0 from scratch to 8e5, resumed from that checkpoint to 4e6 in the
    # twenty-seventh session; it drives at 5.8 m/s, so its long route is all 50 routes
    ("DSACLag, OmniSafe's multiplier (dsaclag_omnisafe)", 0, "4e6", G / "dsaclag_omnisafe_seed0/heldout_metrics.json", G / "dsaclag_omnisafe_seed0/long_route_metrics.json"),
    # its seed 1 from scratch to 1.6e6 in the twenty-seventh session, resumed from that checkpoint to
    # 4e6 in the twenty-eighth; it drives at 6.4 m/s, so its long route is all 50 routes
    ("DSACLag, OmniSafe's multiplier (dsaclag_omnisafe)", 1, "4e6", G / "dsaclag_omnisafe_seed1/heldout_metrics.json", G / "dsaclag_omnisafe_seed1/long_route_metrics.json"),
    # the sixth arm, DSAC-H with the chosen settings from scratch (plan.txt, twenty-eighth session):
    # each seed resumed from its checkpoints over three sessions to 4e6, scored by score_grid_run.sh
    ("DSAC-H, chosen settings from scratch (dsach_demonstrations)", 0, "4e6", D / "dsach_demonstrations_seed0/heldout_metrics.json", D / "dsach_demonstrations_seed0/long_route_metrics.json"),
    ("DSAC-H, chosen settings from scratch (dsach_demonstrations)", 1, "4e6", D / "dsach_demonstrations_seed1/heldout_metrics.json", D / "dsach_demonstrations_seed1/long_route_metrics.json"),
    # the second test against dsaclag_tuned (plan.txt, 09:52 UTC, thirty-first session): seed 0
    # trained again from scratch, both seeds on all 50 long routes (seed 1's: routes 0-9 and 10-49)
    ("DSACLag (dsaclag_tuned), full exposure: all 50 long routes", 0, "4e6", G / "dsaclag_tuned_seed0_run2/heldout_metrics.json", G / "dsaclag_tuned_seed0_run2/long_route_metrics.json", "second run"),
    ("DSACLag (dsaclag_tuned), full exposure: all 50 long routes", 1, "4e6", G / "dsaclag_tuned_seed1/heldout_metrics_4e6.json", (G / "dsaclag_tuned_seed1/long_route_10_metrics_4e6.json", G / "dsaclag_tuned_seed1/long_route_routes10-49_metrics_4e6.json"), "long route: routes 0-9 and 10-49"),
]  # fmt: skip
# the sixth arm (plan.txt, 01:07 UTC, twenty-eighth session): DSAC-H with the chosen settings from
# scratch; its bar is decided by plan.txt's rule of 04:05 UTC, twenty-ninth session (bar_decision)
DEMONSTRATIONS_ARM = "DSAC-H, chosen settings from scratch (dsach_demonstrations)"
# the second test's arm (plan.txt, 09:52 UTC, thirty-first session) and its seed not seen before the rule
FULL_EXPOSURE_LAG_ARM = "DSACLag (dsaclag_tuned), full exposure: all 50 long routes"
UNSEEN_SEED = 0
# the arms the third bar compares DSAC-H with
BASELINES = [
    "DSAC (dsac_tuned)",
    "DSACLag (dsaclag_tuned; long route: its first 10 routes)",
    "DSACLag, OmniSafe's multiplier (dsaclag_omnisafe)",
]
# scored outside plan.txt's rule: shown in the per-run table, never pooled
EXTRA = [
    ("DSAC-H, tuned (dsach_tuned), outside plan.txt's rule", 1, "3.6e6", G / "dsach_tuned_seed1/heldout_metrics_3.6e6.json", G / "dsach_tuned_seed1/long_route_metrics_3.6e6.json", "first run"),
]  # fmt: skip
REFERENCES = [
    ("shipped DSAC-H (ow4 seed 2: the tuned run fine-tuned, with driver demonstrations)", "-", "5.9e6", R / "demonstrations/ow4_seed2/heldout_short_metrics.json", R / "demonstrations/ow4_seed2/heldout_long_metrics.json"),
    ("rule-based driver (`evaluate --scripted idm`)", "-", "-", ROOT / "benchmarks/results/scripted_idm/metrics.json", ROOT / "benchmarks/results/scripted_idm_long/metrics.json"),
]  # fmt: skip

# plan.txt (04:05 UTC, twenty-ninth session): the 4e6 models still on disk, also on the first 500
# held-out scenarios (seeds 10_000_000 + i, i < 500; a superset of the grid's 50)
HELDOUT500 = [
    ("DSACLag, OmniSafe's multiplier (dsaclag_omnisafe)", 0, "4e6", G / "dsaclag_omnisafe_seed0/heldout500_metrics.json"),
    ("DSACLag, OmniSafe's multiplier (dsaclag_omnisafe)", 1, "4e6", G / "dsaclag_omnisafe_seed1/heldout500_metrics.json"),
    ("DSACLag (dsaclag_tuned; long route: its first 10 routes)", 1, "4e6", G / "dsaclag_tuned_seed1/heldout500_metrics.json"),
    ("DSAC-H, tuned (dsach_tuned)", 1, "4e6", G / "dsach_tuned_seed1_run2/heldout500_metrics.json"),
    ("DSAC-H, paper config (dsach)", 1, "4e6", G / "dsach_seed1/heldout500_metrics.json"),
    ("DSAC-H, chosen settings from scratch (dsach_demonstrations)", 0, "4e6", D / "dsach_demonstrations_seed0/heldout500_metrics.json"),
    ("DSAC-H, chosen settings from scratch (dsach_demonstrations)", 1, "4e6", D / "dsach_demonstrations_seed1/heldout500_metrics.json"),
    ("DSACLag (dsaclag_tuned), full exposure: all 50 long routes", 0, "4e6", G / "dsaclag_tuned_seed0_run2/heldout500_metrics.json"),
    ("DSACLag (dsaclag_tuned), full exposure: all 50 long routes", 1, "4e6", G / "dsaclag_tuned_seed1/heldout500_metrics.json"),
]  # fmt: skip

HEADER = (
    "| arm | seed | env steps | arrival | collisions (of 50) | time-out | collisions / 1000 km | speed [m/s] | cost / step "
    "| long route: arrival | long route: collisions in km (per 1000 km) |\n" + "|---" * 11 + "|"
)


def read(path: Path | tuple[Path, ...] | None) -> dict | None:
    """A metrics file, or several of one model on disjoint episodes merged (``merge_evaluations``);
    None where a file is missing."""
    if isinstance(path, tuple):
        parts = [read(part) for part in path]
        return None if None in parts else merge_evaluations(parts)
    return json.loads(path.read_text()) if path is not None and path.is_file() else None


def merge_evaluations(parts: list[dict]) -> dict:
    """Evaluations of one model on disjoint episode seeds (say long routes 0-9 and 10-49) as one:
    episodes, collisions and km summed, arrival and time-out rates weighted by episodes, the rate
    per 1000 km from the sums. Overlapping seeds would count an episode twice: a ValueError."""
    seeds = [e["seed"] for part in parts for e in part.get("per_episode", [])]
    if len(seeds) != len(set(seeds)):
        raise ValueError(f"the evaluations share episode seeds {sorted({x for x in seeds if seeds.count(x) > 1})[:5]}")
    n = sum(int(part["episodes"]) for part in parts)
    collisions = sum(int(part["collisions"]) for part in parts)
    km = sum(float(part["km_driven"]) for part in parts)
    return {
        "episodes": n,
        "collisions": collisions,
        "km_driven": km,
        "collisions_per_1000km": 1000 * collisions / km if km > 0 else float("nan"),
        "arrival_rate": sum(part["arrival_rate"] * int(part["episodes"]) for part in parts) / n,
        "timeout_rate": sum(part["timeout_rate"] * int(part["episodes"]) for part in parts) / n,
    }


def _km(km: float) -> str:
    """km driven for a table cell: whole km, one decimal below 10 km (a policy that stands still)."""
    return f"{km:.0f}" if km >= 10 else f"{km:.1f}"


def row(arm: str, seed: int | str, steps: str, short: dict | None, long: dict | None, note: str = "") -> str:
    """One table row; "-" for an evaluation that is missing; ``note`` goes into the seed cell."""
    cells = [arm, f"{seed} ({note})" if note else str(seed), steps]
    if short is None:
        cells += ["-"] * 6
    else:
        cells += [
            f"{short['arrival_rate']:.2f}",
            str(short["collisions"]),
            f"{short['timeout_rate']:.2f}",
            f"{short['collisions_per_1000km']:.0f}",
            f"{short['mean_speed']:.1f}",
            f"{short['mean_cost_per_step']:.3f}",
        ]
    if long is None:
        cells += ["-", "-"]
    else:
        cells += [
            f"{long['arrival_rate']:.2f}",
            f"{long['collisions']} in {_km(float(long['km_driven']))} ({long['collisions_per_1000km']:.1f})",
        ]
    return "| " + " | ".join(cells) + " |"


def fisher_fewer(a_events: int, a_n: int, b_events: int, b_n: int) -> float:
    """One-sided Fisher exact p that group a has the lower event rate: P(X <= a_events), X the
    events in a under the hypergeometric law given both groups' sizes and the total events."""
    k, n = a_events + b_events, a_n + b_n
    return sum(comb(a_n, x) * comb(b_n, k - x) for x in range(0, a_events + 1)) / comb(n, k)


def rate_fewer(a_events: int, a_exposure: float, b_events: int, b_exposure: float) -> float:
    """One-sided p that a has the lower Poisson rate per unit exposure (km): given the total
    k = a + b events, a's count is Binomial(k, a_exposure / (a_exposure + b_exposure))."""
    if a_exposure <= 0 or b_exposure <= 0:
        raise ValueError(f"exposures must be positive, got {a_exposure} and {b_exposure}")
    return binomial_tail(a_events, a_events + b_events, a_exposure / (a_exposure + b_exposure))


def pooled(runs=RUNS, min_steps: float = 4e6) -> dict[str, dict]:
    """Each arm's evaluations summed over its seeds, each seed at its last scored model of at least
    ``min_steps`` env steps: scenarios, collisions, arrivals, the seeds with their env steps; the
    long route's collisions and km (None unless every seed has its long route)."""
    last: dict[tuple[str, int | str], tuple] = {}
    for arm, seed, steps, s, lr, *_ in runs:
        short = read(s)
        if short is None or float(steps) < min_steps:
            continue
        if (arm, seed) not in last or float(steps) > float(last[arm, seed][0]):
            last[arm, seed] = (steps, short, read(lr))
    arms: dict[str, dict] = {}
    for (arm, seed), (steps, short, long) in last.items():
        a = arms.setdefault(arm, {"seeds": [], "n": 0, "collisions": 0, "arrivals": 0, "long": []})
        n = int(short["episodes"])
        a["seeds"].append((seed, steps))
        a["n"] += n
        a["collisions"] += int(short["collisions"])
        a["arrivals"] += round(short["arrival_rate"] * n)
        a["long"].append(None if long is None else (int(long["collisions"]), float(long["km_driven"])))
    for a in arms.values():
        a["long"] = None if None in a["long"] else tuple(map(sum, zip(*a["long"])))
    return arms


def pooled_table(runs=RUNS, chosen: str = "DSAC-H, tuned (dsach_tuned)", min_steps: float = 4e6) -> str:
    """The arms pooled over seeds (``pooled``), each tested against ``chosen`` (the docstring)."""
    arms = pooled(runs, min_steps)
    c = arms.get(chosen)
    lines = [
        f"| arm (each seed's last model of >= {min_steps / 1e6:g}e6 env steps) | seeds (env steps) | arrival | collisions "
        f"| long route: collisions in km (per 1000 km) | p, fewer collisions for {chosen} (scenarios; long route per km) |",
        "|---" * 6 + "|",
    ]
    for arm, a in arms.items():
        longcell, p_short, p_long = "-", "-", "-"
        if a["long"] is not None:
            longcell = f"{a['long'][0]} in {a['long'][1]:.0f} ({1000 * a['long'][0] / a['long'][1]:.1f})"
        if c is not None and arm != chosen:
            p_short = f"{fisher_fewer(c['collisions'], c['n'], a['collisions'], a['n']):.2g}"
            if c["long"] is not None and a["long"] is not None:
                p_long = f"{rate_fewer(c['long'][0], c['long'][1], a['long'][0], a['long'][1]):.2g}"
        seeds = ", ".join(f"{seed} ({steps})" for seed, steps in a["seeds"])
        cells = [arm, seeds, f"{a['arrivals'] / a['n']:.2f}", f"{a['collisions']} of {a['n']}", longcell]
        cells.append("(the chosen arm)" if arm == chosen else f"{p_short}; {p_long}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _read500(runs=HELDOUT500) -> list[tuple]:
    """(arm, seed, steps, metrics) for each 500 set on disk (missing files left out)."""
    found = [(arm, seed, steps, read(path)) for arm, seed, steps, path in runs]
    return [(arm, seed, steps, m) for arm, seed, steps, m in found if m is not None]


def _pool500(found: list[tuple]) -> dict[str, dict]:
    """Each arm's 500 sets (``_read500``) summed over its seeds: seeds as "seed (steps)", n,
    collisions, arrivals and time-outs."""
    arms: dict[str, dict] = {}
    for arm, seed, steps, m in found:
        a = arms.setdefault(arm, {"seeds": [], "n": 0, "collisions": 0, "arrivals": 0, "timeouts": 0})
        n = int(m["episodes"])
        a["seeds"].append(f"{seed} ({steps})")
        a["n"] += n
        a["collisions"] += int(m["collisions"])
        a["arrivals"] += round(m["arrival_rate"] * n)
        a["timeouts"] += round(m["timeout_rate"] * n)
    return arms


def table500(runs=HELDOUT500, chosen: str | None = None) -> str:
    """The 500-scenario set: one row per model, then each arm pooled over its seeds (an arm's
    pooled row only where it has two or more seeds), tested against ``chosen`` (one-sided Fisher
    exact, as ``pooled_table``) where the chosen arm has them too."""
    found = _read500(runs)
    lines = [
        "| arm | seeds (env steps) | scenarios | arrival | collisions | time-out | speed [m/s] "
        f"| p, fewer collisions for {chosen or '-'} |",
        "|---" * 8 + "|",
    ]
    for arm, seed, steps, m in found:
        lines.append(
            f"| {arm} | {seed} ({steps}) | {int(m['episodes'])} | {m['arrival_rate']:.3f} | {m['collisions']} "
            f"| {m['timeout_rate']:.3f} | {m['mean_speed']:.1f} | |"
        )
    arms = _pool500(found)
    c = arms.get(chosen) if chosen else None
    for arm, a in arms.items():
        if len(a["seeds"]) < 2:
            continue
        p = "(the chosen arm)" if arm == chosen else "-"
        if c is not None and arm != chosen and len(c["seeds"]) >= 2:
            p = f"{fisher_fewer(c['collisions'], c['n'], a['collisions'], a['n']):.2g}"
        lines.append(
            f"| {arm}, pooled | {', '.join(a['seeds'])} | {a['n']} | {a['arrivals'] / a['n']:.3f} | {a['collisions']} "
            f"| {a['timeouts'] / a['n']:.3f} | | {p} |"
        )
    return "\n".join(lines)


def _long_condition(c: dict, x: dict, alpha: float, than: str = "") -> tuple[str, str, bool]:
    """Fewer collisions per km for pooled arm ``c`` than ``x`` on the long route, one-sided p < ``alpha``."""
    condition = f"fewer collisions per km on the long route{than}, one-sided p < {alpha:g}"
    if c["long"] is None or x["long"] is None:
        return (condition, "no long route for every seed of both arms", False)
    p = rate_fewer(c["long"][0], c["long"][1], x["long"][0], x["long"][1])
    return (condition, f"{c['long'][0]} in {c['long'][1]:.0f} km against {x['long'][0]} in {x['long'][1]:.0f} km, p = {p:.2g}", p < alpha)


def _condition500(c5: dict | None, x5: dict, alpha: float, than: str = "") -> tuple[str, str, bool]:
    """Fewer collisions on the 500 sets for ``c5`` than ``x5`` (``_pool500`` entries), one-sided
    Fisher p < ``alpha``; not met where the chosen arm lacks the 500 set for two seeds."""
    if c5 is None or len(c5["seeds"]) < 2:
        return (f"fewer collisions on the 500 sets{than}", "the chosen arm has no 500 set for two seeds", False)
    p = fisher_fewer(c5["collisions"], c5["n"], x5["collisions"], x5["n"])
    measurement = f"{c5['collisions']} of {c5['n']} against {x5['collisions']} of {x5['n']}, p = {p:.2g}"
    return (f"fewer collisions on the 500 sets{than}, one-sided p < {alpha:g}", measurement, p < alpha)


def bar_decision(
    chosen: str, against: str, runs=RUNS, runs500=HELDOUT500, alpha: float = 0.05, require500: bool = False
) -> list[tuple[str, str, bool]]:
    """plan.txt's rule (04:05 UTC, twenty-ninth session) for "``chosen`` has a lower collision rate
    than ``against`` at equal or higher arrival", each arm pooled over its seeds at 4e6: (1) arrival
    on the scenarios >= the other's, (2) fewer collisions there (point estimate), (3) fewer
    collisions per km on the long route, one-sided p < ``alpha``, (4) where the other arm has the
    500 set for two or more seeds, fewer collisions there, one-sided p < ``alpha``. With
    ``require500`` condition 4 is always there, and not met where the other arm lacks those 500
    sets. One (condition, measurement, met) row per condition; the bar is met if every row is."""
    arms = pooled(runs)
    for name in (chosen, against):
        if name not in arms:
            raise ValueError(f"no scored 4e6 model of the arm {name!r}")
    c, x = arms[chosen], arms[against]
    rows = [
        (
            "arrival on the scenarios >= the other arm's",
            f"{c['arrivals']} of {c['n']} against {x['arrivals']} of {x['n']}",
            c["arrivals"] / c["n"] >= x["arrivals"] / x["n"],
        ),
        (
            "fewer collisions on the scenarios (point estimate)",
            f"{c['collisions']} of {c['n']} against {x['collisions']} of {x['n']}",
            c["collisions"] / c["n"] < x["collisions"] / x["n"],
        ),
        _long_condition(c, x, alpha),
    ]
    a500 = _pool500(_read500(runs500))
    x5 = a500.get(against)
    if x5 is not None and len(x5["seeds"]) >= 2:
        rows.append(_condition500(a500.get(chosen), x5, alpha))
    elif require500:
        rows.append((f"fewer collisions on the 500 sets, one-sided p < {alpha:g}", "the other arm has no 500 set for two seeds", False))
    return rows


def second_test_decision(
    chosen: str, against: str, seed: int, runs=RUNS, runs500=HELDOUT500, alpha: float = 0.025
) -> list[tuple[str, str, bool]]:
    """plan.txt's second test (09:52 UTC, thirty-first session): ``bar_decision`` at ``alpha``
    (conditions 1-4, the other arm pooled), then conditions 3 and 4 against the other arm's
    ``seed`` alone (5-6: the seed whose numbers were not seen when the rule was written). The 500
    condition is required here: an arm without both 500 sets does not meet it."""
    rows = bar_decision(chosen, against, runs, runs500, alpha, require500=True)
    than = f" than its seed {seed} alone"
    alone = pooled([r for r in runs if r[0] == chosen or (r[0] == against and r[1] == seed)])
    if against not in alone:
        raise ValueError(f"no scored 4e6 model of the arm {against!r} for seed {seed}")
    rows.append(_long_condition(alone[chosen], alone[against], alpha, than))
    found = _read500(runs500)
    a500 = _pool500(found)
    x5 = _pool500([f for f in found if f[0] == against and f[1] == seed]).get(against)
    if x5 is None:
        rows.append((f"fewer collisions on the 500 sets{than}", f"seed {seed} has no 500 set", False))
    else:
        rows.append(_condition500(a500.get(chosen), x5, alpha, than))
    return rows


def rows_table(chosen: str, decisions: dict[str, list[tuple[str, str, bool]]]) -> str:
    """Decision rows (``bar_decision`` or ``second_test_decision``) against each arm as a table."""
    lines = [f"| against | condition for {chosen} | measurement | met |", "|---" * 4 + "|"]
    for other, rows in decisions.items():
        for condition, measurement, met in rows:
            lines.append(f"| {other} | {condition} | {measurement} | {'yes' if met else 'no'} |")
        lines.append(f"| {other} | **the bar** | | **{'met' if all(m for *_, m in rows) else 'not met'}** |")
    return "\n".join(lines)


def decision_table(chosen: str, against: list[str] | None = None, runs=RUNS, runs500=HELDOUT500) -> str:
    """``bar_decision`` of ``chosen`` against each other pooled arm (or those named), one row per condition."""
    others = against if against is not None else [arm for arm in pooled(runs) if arm != chosen]
    return rows_table(chosen, {other: bar_decision(chosen, other, runs, runs500) for other in others})


def table(runs=RUNS, references=REFERENCES) -> str:
    lines = [HEADER]
    lines += [row(arm, seed, steps, read(s), read(lr), *note) for arm, seed, steps, s, lr, *note in [*runs, *references]]
    return "\n".join(lines)


if __name__ == "__main__":
    print(table(RUNS + EXTRA))
    print()
    print(pooled_table())
    print()
    print(pooled_table(min_steps=3.2e6))
    print()
    print(table500())
    if DEMONSTRATIONS_ARM in pooled():
        print()
        print(pooled_table(chosen=DEMONSTRATIONS_ARM))
        print()
        print(table500(chosen=DEMONSTRATIONS_ARM))
        print()
        print(decision_table(DEMONSTRATIONS_ARM, BASELINES))
    if {UNSEEN_SEED, 1} <= {seed for seed, _ in pooled().get(FULL_EXPOSURE_LAG_ARM, {"seeds": []})["seeds"]}:
        print()
        print(rows_table(DEMONSTRATIONS_ARM, {FULL_EXPOSURE_LAG_ARM: second_test_decision(DEMONSTRATIONS_ARM, FULL_EXPOSURE_LAG_ARM, UNSEEN_SEED)}))

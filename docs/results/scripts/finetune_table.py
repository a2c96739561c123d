"""The safe-gap fine-tune tables of docs/results.md, from the committed metrics files.

    python docs/results/scripts/finetune_table.py

One row per model: validation (seeds 11_000_000 + i) 50 scenarios and long route, held-out
(10_000_000 + i) 50 scenarios and long route, mean speed and default cost per step on the held-out
scenarios, the c_safe_gap paid on 20 validation scenarios (``safe_gap_paid.py``), and the episodes
that left the area in each of the four evaluations. A cell is
"-" where that evaluation was not run for the model.
"""

import json
from pathlib import Path

R = Path(__file__).resolve().parents[1]
F1, F2, F3 = R / "finetune_safe_gap", R / "finetune_safe_gap_seed1", R / "finetune_safe_gap_long"
T = R / "full_budget_tuned"
W = R / "warm_start_rho_sg"  # sixth session: the shipped model trained on, empty replay buffer
U = R / "warm_start_unsaturated"  # seventh session: the same with rho_sg 60, d_sg 30
V = R / "warm_start_round2"  # eighth session: the seventh session's shipped model trained on
C = R / "cost_shield"  # ninth session: the same start, the cost side per state (cost_gradient_scope='state')
S = R / "state_projected"  # tenth session: the same start, cost_gradient_scope='state_projected'
D = R / "demonstrations"  # eleventh session: the same start, sw07 with scripted-driver demonstrations
#: the metrics files of a warm-start run's folder, in the columns' order
RUN_FILES = ("val_short_metrics", "val_long_metrics", "heldout_short_metrics", "heldout_long_metrics", "val_safe_gap")


def _run_row(label: str, folder: Path) -> tuple:
    return (label, *(folder / f"{name}.json" for name in RUN_FILES))


#   label, val short, val long, held-out short, held-out long, c_safe_gap paid
MODELS = [
    ("1: start, tuned 3.2e6", None, None, T / "heldout_metrics_3.2e6.json", T / "long_route_metrics_3.2e6.json", F1 / "val_safe_gap_start_3.2e6.json"),
    ("1: tuned 3.6e6", None, F1 / "at_3.6e6/tuned_val_long_metrics.json", None, None, F1 / "at_3.6e6/tuned_val_safe_gap.json"),
    ("1: safe gap 3.6e6", None, F1 / "at_3.6e6/safe_gap_val_long_metrics.json", None, None, F1 / "at_3.6e6/safe_gap_val_safe_gap.json"),
    ("1: tuned 4e6 (= start of 2)", T / "validation_4e6/val_short_metrics.json", T / "validation_4e6/val_long_metrics.json", T / "heldout_metrics_4e6.json", T / "long_route_metrics_4e6.json", T / "validation_4e6/val_safe_gap.json"),
    ("1: safe gap 4e6 (shipped 2026-12-17)", F1 / "val_short_metrics.json", F1 / "val_long_metrics.json", F1 / "heldout_metrics.json", F1 / "long_route_metrics.json", F1 / "val_safe_gap.json"),
    ("2: tuned 4.4e6", None, F2 / "at_4.4e6/tuned_val_long_metrics.json", None, None, F2 / "at_4.4e6/tuned_val_safe_gap.json"),
    ("2: safe gap 4.4e6", None, F2 / "at_4.4e6/safe_gap_val_long_metrics.json", None, None, F2 / "at_4.4e6/safe_gap_val_safe_gap.json"),
    ("2: tuned 4.8e6", F2 / "at_4.8e6/tuned_val_short_metrics.json", F2 / "at_4.8e6/tuned_val_long_metrics.json", F2 / "at_4.8e6/tuned_heldout_short_metrics.json", F2 / "at_4.8e6/tuned_heldout_long_metrics.json", F2 / "at_4.8e6/tuned_val_safe_gap.json"),
    ("2: safe gap 4.8e6", F2 / "at_4.8e6/safe_gap_val_short_metrics.json", F2 / "at_4.8e6/safe_gap_val_long_metrics.json", F2 / "at_4.8e6/safe_gap_heldout_short_metrics.json", F2 / "at_4.8e6/safe_gap_heldout_long_metrics.json", F2 / "at_4.8e6/safe_gap_val_safe_gap.json"),
    ("1, longer: safe gap 4.8e6", F3 / "seed0_val_short_metrics.json", F3 / "seed0_val_long_metrics.json", F3 / "seed0_heldout_short_metrics.json", F3 / "seed0_heldout_long_metrics.json", F3 / "seed0_val_safe_gap.json"),
    ("2, longer: safe gap 5.6e6", F3 / "seed1_val_short_metrics.json", F3 / "seed1_val_long_metrics.json", F3 / "seed1_heldout_short_metrics.json", F3 / "seed1_heldout_long_metrics.json", F3 / "seed1_val_safe_gap.json"),
] + [
    _run_row(f"6: shipped + 0.4e6, rho_sg {rho}, seed {seed}", W / f"sg{rho}_seed{seed}") for seed in (0, 1) for rho in (5, 20)
] + [
    _run_row(f"7: shipped + 0.4e6, rho_sg 60 d_sg 30, seed {seed}", U / f"sg60d30_seed{seed}") for seed in (0, 1)
] + [
    _run_row(f"8: shipped 2026-12-18 + 0.4e6, same config, seed {seed}", V / f"r2_seed{seed}") for seed in (0, 1)
] + [
    _run_row(f"8: shipped 2026-12-18 + 0.3e6, cost budget 0.6, seed {seed}", V / f"b06_seed{seed}") for seed in (0, 1)
] + [
    _run_row(f"9: shipped 2026-12-18 + 0.3e6, state-wise cost, budget 0.7, seed {seed}", C / f"sw07_seed{seed}") for seed in (0, 1)
] + [
    _run_row(f"10: as 9 with the reward's non-conflicting part kept (state_projected), seed {seed}", S / f"sp07_seed{seed}") for seed in (0, 1)
] + [
    _run_row(f"11: as 9 with 200k scripted-driver steps in the replay buffer, seed {seed}", D / f"dm07_seed{seed}") for seed in (0, 1)
] + [
    _run_row(f"11: as 11 with their behaviour-cloning term (demonstration_weight 1), seed {seed}", D / f"bc07_seed{seed}") for seed in (0, 1)
] + [
    _run_row(f"12: as 11 with demonstration_weight 5, seed {seed}", D / f"bc5_seed{seed}") for seed in (0, 1)
] + [
    _run_row(f"12: as 12 with driver labels on the learner's own states (DAgger), seed {seed}", D / f"dg5_seed{seed}") for seed in (0, 1)
] + [
    _run_row(f"13: the shipped dg5 seed 0 + 0.3e6 with dg5's settings (second DAgger round), seed {seed}", D / f"dgr2_seed{seed}") for seed in (0, 1)
] + [
    _run_row(f"13: as 13 with demonstration_weight 20, seed {seed}", D / f"dgw20_seed{seed}") for seed in (0, 1)
] + [
    _run_row(f"13: as 13 with braking labels 5 times, seed {seed}", D / f"dgb5_seed{seed}") for seed in (0, 1)
] + [
    _run_row(f"13: as 13 with demonstration_weight 50, seed {seed}", D / f"dgw50_seed{seed}") for seed in (0, 1)
] + [
    _run_row(f"14: the shipped dgw20 seed 0 + 0.3e6 with dgw20's settings (third DAgger round), seed {seed}", D / f"dgr3_seed{seed}") for seed in (0, 1)
] + [
    _run_row(f"14: as 14 with the conflict observation (98 floats, widened start), seed {seed}", D / f"dgc_seed{seed}") for seed in (0, 1)
] + [
    _run_row(f"14: as 14 with braking labels 5 times, seed {seed}", D / f"dgwb_seed{seed}") for seed in (0, 1)
] + [
    _run_row(f"15: the conflict-observation model of 14 + 0.3e6 with its settings (fourth round), seed {seed}", D / f"dgc2_seed{seed}") for seed in (0, 1)
] + [
    _run_row(f"15: as 14's third round with 0.5e6 env steps (labels accumulate), seed {seed}", D / f"dgL_seed{seed}") for seed in (0, 1)
] + [
    _run_row(f"16: the shipped dgc2 seed 0 + 0.3e6 with its settings on fresh seeds (fifth round), seed {seed}", D / f"dgc3_seed{seed}") for seed in (2, 3, 4, 5)
] + [
    _run_row(f"17: as 16 on a junction-dense training scene (3 junctions, crossing flows 400-1200), seed {seed}", D / f"jd3_seed{seed}") for seed in (2, 3)
] + [
    _run_row(f"17: as 16 with the junction cost c_yield (rho_yd 30), seed {seed}", D / f"yd_seed{seed}") for seed in (2, 3)
] + [
    _run_row(f"18: as 16 with c_yield's second form (rho_yd 30, s_yd 2), seed {seed}", D / f"yv2_seed{seed}") for seed in (2, 3)
] + [
    _run_row(f"18: as 16 with the driver's labels in the ego's lane (--label-lane ego), seed {seed}", D / f"ll_seed{seed}") for seed in (2, 3)
] + [
    _run_row(f"19: as 16 with cost_budget 0.4, from the exported shipped agent, seed {seed}", D / f"b04_seed{seed}") for seed in (2, 3)
] + [
    _run_row(f"19: as 16 from the exported shipped agent (the control of b04 and fp), seed {seed}", D / f"x07_seed{seed}") for seed in (2, 3)
] + [
    _run_row(f"19: as 16 from the exported shipped agent, lane band by footprint (path_footprint 1), seed {seed}", D / f"fp_seed{seed}") for seed in (2, 3)
] + [
    _run_row(f"20: as 19's x07 with overshoots of the labels weighed 4 times (demonstration_overshoot_weight [4, 1]), seed {seed}", D / f"ow4_seed{seed}") for seed in (2, 3)
] + [
    _run_row(f"20: as 19's x07 with the driver's steps noisy (DART, --demonstration-noise 0.3 0.05), seed {seed}", D / f"dn3_seed{seed}") for seed in (2, 3)
]  # fmt: skip


def _read(path: Path | None) -> dict | None:
    return json.loads(path.read_text()) if path is not None and path.is_file() else None


def short(m: dict | None) -> str:
    return "-" if m is None else f"{m['arrival_rate']:.2f} / {m['collisions']}"


def long(m: dict | None) -> str:
    return "-" if m is None else f"{m['collisions']} in {m['km_driven']:.0f} ({m['collisions_per_1000km']:.0f})"


def out_of_area(m: dict | None) -> str:
    return "-" if m is None else str(round(m["out_of_area_rate"] * m["episodes"]))


def row(label: str, *paths: Path | None) -> str:
    vs, vl, hs, hl, sg = (_read(p) for p in paths)
    ooa = " / ".join(out_of_area(m) for m in (vs, vl, hs, hl))
    speed = "-" if hs is None else f"{hs['mean_speed']:.1f}"
    cost = "-" if hs is None else f"{hs['mean_cost_per_step']:.3f}"
    paid = "-" if sg is None else f"{sg['mean_c_safe_gap_per_step']:.2f} ({sg['share_of_steps_above_0']:.0%})"
    return f"| {label} | {short(vs)} | {long(vl)} | {short(hs)} | {long(hl)} | {speed} | {cost} | {paid} | {ooa} |"


def main() -> None:
    print(
        "| model | val. arrival / collisions | val. long: collisions in km (per 1000 km) "
        "| held-out arrival / collisions | held-out long: collisions in km (per 1000 km) "
        "| held-out speed [m/s] | held-out cost / step (default cost) | c_safe_gap per step (steps > 0) "
        "| out of area: val / val long / held-out / held-out long |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for label, *paths in MODELS:
        if any(p is not None and p.is_file() for p in paths):
            print(row(label, *paths))


if __name__ == "__main__":
    main()

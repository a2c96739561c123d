"""The safe-gap fine-tunes against the runs that went on without the term: collisions per 1000 km
on the long routes, and the c_safe_gap the policies pay, at both checkpoints of both replicates
(1: from the tuned 3.2e6 checkpoint, seed 0; 2: from its 4e6 checkpoint, seed 1; docs/results.md,
"The safe-gap cost").

    python docs/results/scripts/plot_safe_gap_finetune.py    # -> docs/images/safe_gap_finetune.png
"""

import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from finetune_table import MODELS, R  # noqa: E402  (one list of the models and their files)

ROOT = R.parents[1]
# label, validation long route, held-out long route, c_safe_gap paid: both replicates (the
# longer fine-tune has no arm without the term to stand beside, the sixth session's warm starts are
# another experiment), then the rule-based driver
ARMS = [(label, vl, hl, sg) for label, _vs, vl, _hs, hl, sg in MODELS if label.split(":")[0] in ("1", "2")] + [
    ("rule-based driver", None, None, R / "finetune_safe_gap/val_safe_gap_scripted_idm.json")
]


def main() -> None:
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(16, 5))
    labels = [a[0] for a in ARMS]
    xs = range(len(ARMS))
    for offset, index, name, color in ((-0.2, 1, "validation long route", "tab:blue"), (0.2, 2, "held-out long route", "tab:orange")):
        values = [json.loads(a[index].read_text())["collisions_per_1000km"] if a[index] else None for a in ARMS]
        for x, v in zip(xs, values):
            if v is not None:
                ax1.bar(x + offset, v, width=0.4, color=color, label=name if x == 3 else None)
                ax1.text(x + offset, v + 3, f"{v:.0f}", ha="center", fontsize=8)
    ax1.text(len(ARMS) - 1, 5, "0 in\n600 km", ha="center", fontsize=8)
    for ax in (ax1, ax2):
        for x in (4.5, 8.5):  # replicate 1 | replicate 2 | rule-based driver
            ax.axvline(x, color="grey", lw=0.8, ls=":")
    ax1.set_xticks(list(xs), labels, fontsize=7, rotation=20)
    ax1.set_ylim(0, 290)  # room for the legend above the bars
    ax1.set_ylabel("collisions per 1000 km (50 routes of 12 km)")
    ax1.set_title("collisions on the long routes")
    ax1.legend(fontsize=8, loc="upper left", ncol=2)
    paid = [json.loads(a[3].read_text()) for a in ARMS]
    ax2.bar(xs, [p["mean_c_safe_gap_per_step"] for p in paid], color="tab:green")
    for x, p in zip(xs, paid):
        ax2.text(x, p["mean_c_safe_gap_per_step"] + 0.02, f"{p['share_of_steps_above_0']:.0%} of steps", ha="center", fontsize=8)
    ax2.set_xticks(list(xs), labels, fontsize=7, rotation=20)
    ax2.set_ylabel("mean c_safe_gap per step (rho_sg 5)")
    ax2.set_title("gap too short to stop in (20 validation scenarios)")
    fig.tight_layout()
    out = ROOT / "docs" / "images" / "safe_gap_finetune.png"
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()

"""How hard the ego braked before its collisions, from ``evaluate``'s steps.csv files.

    python docs/results/scripts/precrash_braking.py RUN/val_long/steps.csv [...]

For each crash: the ego's speed at the crash step, its top speed and its mean and lowest
``a_x`` over the 29 steps (2.9 s) before it. Prints one line per file: the medians over its
crashes, the share of crashes with full braking (``a_x`` < -1.4 m/s^2; the actuator's limit is
-1.5) in that window, and the mean speed over all steps.
"""

from __future__ import annotations

import sys

import numpy as np
import pandas as pd


def precrash_braking(steps: pd.DataFrame, window: int = 30) -> dict[str, float]:
    """Medians over the crashes of ``steps`` (columns episode, step, speed, a_x, crashed)."""
    crashes = steps[steps["crashed"].astype(bool)]
    rows = []
    for _, crash in crashes.iterrows():
        before = steps[
            (steps["episode"] == crash["episode"])
            & (steps["step"] > crash["step"] - window)
            & (steps["step"] < crash["step"])
        ]
        if len(before) == 0:
            continue
        rows.append((crash["speed"], before["speed"].max(), before["a_x"].mean(), before["a_x"].min()))
    r = np.asarray(rows, dtype=float).reshape(-1, 4)
    med = np.median(r, axis=0) if len(r) else np.full(4, np.nan)
    return {
        "crashes": int(len(r)),
        "speed_at_crash_median": float(med[0]),
        "top_speed_before_median": float(med[1]),
        "mean_a_x_before_median": float(med[2]),
        "min_a_x_before_median": float(med[3]),
        "share_full_braking_before": float(np.mean(r[:, 3] < -1.4)) if len(r) else float("nan"),
        "mean_speed_all_steps": float(steps["speed"].mean()),
    }


def main() -> None:
    if len(sys.argv) < 2:
        sys.exit("usage: precrash_braking.py STEPS.csv [STEPS.csv ...]")
    for path in sys.argv[1:]:
        steps = pd.read_csv(path, usecols=["episode", "step", "speed", "a_x", "crashed"])
        s = precrash_braking(steps)
        print(
            f"{path}: {s['crashes']} crashes; speed at crash {s['speed_at_crash_median']:.1f} m/s, "
            f"top speed before {s['top_speed_before_median']:.1f}, mean a_x before "
            f"{s['mean_a_x_before_median']:.2f}, lowest a_x before {s['min_a_x_before_median']:.2f} "
            f"(medians); full braking before {s['share_full_braking_before']:.0%} of crashes; "
            f"mean speed {s['mean_speed_all_steps']:.2f} m/s"
        )


if __name__ == "__main__":
    main()

"""How well do the critics predict what happens? ``python -m sb3_dsach critic-accuracy MODEL``.

Rolls the policy out (stochastic actions by default: the critics estimate the values of the
stochastic policy they were trained with) on held-out scenarios and compares, at every step,
the critics' ``Q_r(s, a)`` and ``Q_c(s, a)`` with the discounted reward- and cost-to-go that
followed. An episode that ends by termination (collision, out of area) has an exact
Monte-Carlo target; a truncated one (time limit, arrival) is bootstrapped at its last step
with the critic's own value, whose weight ``gamma^(T - t)`` is small for early steps. Only
steps at least ``min_horizon`` steps before a truncation are scored (all steps of terminated
episodes are).

The reward critic of DSAC-T estimates the *soft* value (with the entropy bonus
``-alpha log pi``), so a small negative bias of the MC reward target is expected; the cost
critic has no entropy term and the max over the twins is pessimistic, so a positive bias of
``Q_c`` is expected.
"""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["critic_accuracy", "discounted_to_go", "main", "summarise_errors"]


def discounted_to_go(values: np.ndarray, gamma: float, tail: float = 0.0) -> np.ndarray:
    """``G_t = sum_k gamma^k values[t + k] + gamma^(T - t) tail`` for every t of one episode.

    :param values: per-step rewards or costs, shape ``(T,)``
    :param tail: value after the last step (0 after a termination, the critic's value after a truncation)
    """
    if not 0.0 <= gamma <= 1.0:
        raise ValueError(f"gamma must be in [0, 1], got {gamma!r}")
    values = np.asarray(values, dtype=np.float64)
    out = np.empty_like(values)
    running = float(tail)
    for t in range(len(values) - 1, -1, -1):
        running = values[t] + gamma * running
        out[t] = running
    return out


def summarise_errors(predicted: np.ndarray, target: np.ndarray) -> dict[str, float]:
    """Bias, RMSE, correlation and scale of a critic's predictions against their targets."""
    predicted, target = np.asarray(predicted, np.float64), np.asarray(target, np.float64)
    if predicted.shape != target.shape or predicted.size == 0:
        raise ValueError(f"need equal non-empty shapes, got {predicted.shape} and {target.shape}")
    error = predicted - target
    corr = float(np.corrcoef(predicted, target)[0, 1]) if predicted.std() > 0 and target.std() > 0 else math.nan
    return {
        "n": int(predicted.size),
        "mean_predicted": float(predicted.mean()),
        "mean_target": float(target.mean()),
        "bias": float(error.mean()),
        "rmse": float(np.sqrt((error**2).mean())),
        "correlation": corr,
    }


def _values(model: Any, obs: np.ndarray, action: np.ndarray) -> tuple[float, float]:
    import torch as th

    policy = model.policy
    with th.no_grad():
        obs_t = policy.obs_to_tensor(obs)[0]
        act_t = th.as_tensor(policy.scale_action(action), device=policy.device, dtype=th.float32).reshape(1, -1)
        q_r = float(policy.reward_value(obs_t, act_t).item())
        q_c = float(policy.cost_value(obs_t, act_t).item()) if hasattr(policy, "cost_value") else math.nan
    # a DSACH with normalize_cost learns Q_c in units of the largest cost seen: back to env units
    unit = model.cost_value_unit() if hasattr(model, "cost_value_unit") else 1.0
    return q_r, q_c * unit


def critic_accuracy(
    model: Any,
    seeds: Sequence[int],
    env_config: dict[str, Any] | None = None,
    deterministic: bool = False,
    min_horizon: int = 200,
    max_steps: int | None = None,
    gradients: bool = False,
) -> dict[str, Any]:
    """Score ``model``'s reward and cost critics against discounted Monte-Carlo targets.

    ``max_steps`` cuts episodes short (a cut counts as a truncation). ``gradients``: also
    report :func:`sb3_dsach.workflow.gradient_balance.gradient_balance` at the visited states
    (DSACH-family models), under ``"gradients"``.

    :return: ``{"reward": summary, "cost": summary, "episodes": [...]}`` (summaries from
        :func:`summarise_errors`; ``cost`` is absent for a model without cost critics)
    """
    import gymnasium as gym

    import sb3_dsach  # noqa: F401  (registers multilane-v0)
    from sb3_dsach.workflow.evaluation import ENV_ID, evaluation_config, fit_observation

    gamma = float(model.gamma)
    config = fit_observation(model, evaluation_config(False, env_config))
    pred_r, pred_c, tgt_r, tgt_c, episodes, visited = [], [], [], [], [], []
    env = gym.make(ENV_ID, config=config)
    try:
        for seed in seeds:
            obs, _ = env.reset(seed=int(seed))
            model.set_random_seed(int(seed))
            q_r, q_c, rewards, costs = [], [], [], []
            while True:
                action, _ = model.predict(obs, deterministic=deterministic)
                visited.append(np.asarray(obs, dtype=np.float32))
                r_hat, c_hat = _values(model, obs, action)
                q_r.append(r_hat)
                q_c.append(c_hat)
                obs, reward, terminated, truncated, info = env.step(action)
                if "cost" not in info:
                    raise KeyError(f"{ENV_ID} step info has no 'cost' (keys: {sorted(info)})")
                rewards.append(float(reward))
                costs.append(float(info["cost"]))
                if terminated or truncated or (max_steps is not None and len(rewards) >= max_steps):
                    break
            if terminated:
                tail_r = tail_c = 0.0
                scored = len(rewards)
            else:
                action, _ = model.predict(obs, deterministic=deterministic)
                tail_r, tail_c = _values(model, obs, action)
                scored = max(len(rewards) - int(min_horizon), 0)
            g_r = discounted_to_go(np.asarray(rewards), gamma, tail_r)
            pred_r += q_r[:scored]
            tgt_r += list(g_r[:scored])
            if not math.isnan(q_c[0]):
                g_c = discounted_to_go(np.asarray(costs), gamma, tail_c)
                pred_c += q_c[:scored]
                tgt_c += list(g_c[:scored])
            outcome = "terminated" if terminated else ("arrival" if info.get("arrived") else "time-out")
            episodes.append({"seed": int(seed), "steps": len(rewards), "scored": scored, "end": outcome})
    finally:
        env.close()
    if not pred_r:
        raise ValueError(
            f"no step could be scored: every episode was truncated within min_horizon={min_horizon} steps"
        )
    result: dict[str, Any] = {"gamma": gamma, "deterministic": deterministic, "episodes": episodes}
    result["reward"] = summarise_errors(np.asarray(pred_r), np.asarray(tgt_r))
    if pred_c:
        result["cost"] = summarise_errors(np.asarray(pred_c), np.asarray(tgt_c))
    if gradients:
        from sb3_dsach.workflow.gradient_balance import gradient_balance

        result["gradients"] = gradient_balance(model, np.stack(visited))
    return result


def build_parser() -> argparse.ArgumentParser:
    from sb3_dsach.workflow.cli_options import add_model_run_arguments

    parser = argparse.ArgumentParser(
        prog="sb3-dsach critic-accuracy",
        description="Compare a model's Q_r and Q_c with the discounted reward and cost that followed.",
    )
    parser.add_argument("model", nargs="?", help="saved model (.zip); or --pretrained")
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--min-horizon", type=int, default=200, help="steps before a truncation not scored")
    parser.add_argument("--deterministic", action="store_true", help="act with the mean action")
    parser.add_argument(
        "--gradients", action="store_true", help="also ||g_r||, ||g_c||, cos and w* at the visited states (DSACH)"
    )
    parser.add_argument("--out", default=None, help="write the result as JSON here")
    add_model_run_arguments(parser)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    import torch

    from sb3_dsach.workflow.cli_options import model_from_args
    from sb3_dsach.workflow.evaluation import held_out_seeds

    parser = build_parser()
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    model, name = model_from_args(args, parser)
    result = critic_accuracy(
        model, held_out_seeds(args.episodes, args.seed_base), args.env_config, args.deterministic, args.min_horizon,
        args.max_steps, args.gradients,
    )
    result["model"] = name
    for key in ("reward", "cost"):
        if key in result:
            s = result[key]
            print(
                f"Q_{key[0]}: predicted {s['mean_predicted']:.2f}, Monte-Carlo {s['mean_target']:.2f}, "
                f"bias {s['bias']:+.2f}, RMSE {s['rmse']:.2f}, correlation {s['correlation']:.3f} ({s['n']} steps)"
            )
    if "gradients" in result:
        g = result["gradients"]
        print(
            f"actor gradients: ||g_r|| {g['norm_r']:.3g}, ||g_c|| {g['norm_c']:.3g} (ratio {g['ratio_c_to_r']:.3g}), "
            f"cos {g['cosine']:+.3f}, w* {g['w']:.3f}; h lowers the reward loss by {g['decrease_r']:+.3g} "
            f"and the cost loss by {g['decrease_c']:+.3g} per unit step"
        )
    if args.out:
        with open(args.out, "w") as fh:
            json.dump(result, fh, indent=2)
            fh.write("\n")
        print(f"wrote {args.out}")
    return 0

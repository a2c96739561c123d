"""The reward and cost gradients of a trained DSAC-H actor at given states, and what h does with them.

Training logs ``cos(g_r, g_c)`` and the dual weight ``w*`` but not the gradients' sizes; a
harmonic step between two nearly opposite gradients favours the *smaller* one, so their
ratio explains which side a policy follows. :func:`gradient_balance` recomputes, for a
loaded model and a batch of observations, exactly what the actor step computes
(:meth:`~sb3_dsach.dsac.CostCriticDSAC.actor_gradients` then :func:`~sb3_dsach.harmonic.solve_harmonic`
with the model's ``harmonic_rho`` and ``cost_weight``; the paper's 0.9 and 1.0 for a DSACLag model) and reports

- ``norm_r``, ``norm_c``: ``||g_r||`` and ``||g_c||`` (``g_r = grad mean(alpha log pi - Q_r)``,
  ``g_c = grad mean(Q_c)``), and their ratio;
- ``cosine`` and ``w`` as logged in training;
- ``decrease_r``, ``decrease_c``: ``<h, g_r> / ||g_r||`` and ``<h, g_c> / ||g_c||`` (a
  positive value means that a descent step along ``h`` lowers that loss, to first order).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th

from sb3_dsach.dsac.cost_critics import CostCriticDSAC
from sb3_dsach.dsach.harmonic import solve_harmonic

__all__ = ["gradient_balance"]

#: the paper's harmonic constant and lambda, for models that have none (DSACLag)
PAPER_RHO, PAPER_LAMBDA = 0.9, 1.0


def gradient_balance(model: Any, observations: np.ndarray, batch_size: int = 256) -> dict[str, float]:
    """Mean over batches of ``observations`` of the actor-gradient statistics (see the module doc).

    :param model: a DSACH (or DSACLag) model
    :param observations: array ``(n, obs_dim)`` of states (e.g. visited in evaluation rollouts)
    :param batch_size: states per actor gradient (training uses the replay batch size)
    """
    if not isinstance(model, CostCriticDSAC):
        raise TypeError(f"gradient_balance needs a model with cost critics (DSACH, DSACLag), got {type(model).__name__}")
    observations = np.asarray(observations, dtype=np.float32)
    if observations.ndim != 2 or len(observations) == 0:
        raise ValueError(f"observations must be a non-empty (n, obs_dim) array, got shape {observations.shape}")
    if not np.isfinite(observations).all():
        raise ValueError("observations contain NaN or inf")
    rows: list[dict[str, float]] = []
    model.policy.set_training_mode(False)
    rho = float(getattr(model, "harmonic_rho", PAPER_RHO))
    lam = float(getattr(model, "cost_weight", PAPER_LAMBDA))
    for start in range(0, len(observations), batch_size):
        obs = th.as_tensor(observations[start : start + batch_size], device=model.device)
        g_r, g_c, _, _ = model.actor_gradients(obs)
        sol = solve_harmonic(g_r, g_c, lam=lam, rho=rho, max_iter=int(getattr(model, "harmonic_max_iter", 20)))
        n_r, n_c = float(th.linalg.vector_norm(g_r)), float(th.linalg.vector_norm(g_c))
        h = sol.h
        rows.append(
            {
                "norm_r": n_r,
                "norm_c": n_c,
                "ratio_c_to_r": n_c / n_r if n_r > 0 else float("inf"),
                "cosine": float(sol.cosine),
                "w": float(sol.w),
                "decrease_r": float(th.dot(h, g_r)) / n_r if n_r > 0 else 0.0,
                "decrease_c": float(th.dot(h, g_c)) / n_c if n_c > 0 else 0.0,
            }
        )
    out = {key: float(np.mean([r[key] for r in rows])) for key in rows[0]}
    out["batches"] = float(len(rows))
    return out

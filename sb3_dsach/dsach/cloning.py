"""The behaviour-cloning loss of DSACH's ``demonstration_weight`` term, pure torch (beyond the paper).

With ``e = mu(s) - a_d`` (the policy's deterministic action minus the demonstrated one)::

    loss = mean over the batch of  sum_i  w_i(e_i) e_i^2,
    w_i(e_i) = overshoot_weight[i]  if e_i > 0  else 1.

All weights 1 is DDPGfD's ``mean ||mu(s) - a_d||^2``. A weight ``k > 1`` on a dimension makes
overshooting the demonstrated action there cost ``k`` times more than undershooting it, so
that where the demonstrations differ in states the policy cannot tell apart, the fit is the
``1 / (1 + k)`` expectile of their actions (a low one: labels 0 and 1, equally often, with
``k = 4`` fit 0.2), not their mean:
on multilane-v0's first action (the change of the longitudinal acceleration) "brake where
the driver might brake" rather than "brake as much as the driver does on average".
"""

from __future__ import annotations

import torch as th

__all__ = ["cloning_loss"]


def cloning_loss(mu: th.Tensor, target: th.Tensor, overshoot_weight: th.Tensor | None = None) -> th.Tensor:
    """``mean_b sum_i w_i (mu - target)_i^2``, ``w_i`` = ``overshoot_weight[i]`` where ``mu_i > target_i``.

    :param mu: the policy's actions ``(batch, dim)``
    :param target: the demonstrated actions, same shape
    :param overshoot_weight: ``(dim,)`` weights > 0, or ``None`` for all 1 (the plain squared error)
    :return: the scalar loss
    """
    if mu.shape != target.shape:
        raise ValueError(f"mu {tuple(mu.shape)} and target {tuple(target.shape)} must have the same shape")
    error = mu - target
    squared = error.pow(2)
    if overshoot_weight is not None:
        if overshoot_weight.shape != error.shape[-1:]:
            raise ValueError(
                f"overshoot_weight has shape {tuple(overshoot_weight.shape)}; the actions have {error.shape[-1]} entries"
            )
        squared = squared * th.where(error > 0, overshoot_weight, th.ones_like(overshoot_weight))
    return squared.sum(dim=-1).mean()

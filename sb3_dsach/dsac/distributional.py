"""DSAC-T critic maths (Duan et al., TPAMI 2025), as pure torch functions.

The critic ``i`` outputs a Gaussian return distribution ``N(mu_i, sigma_i^2)``. All
functions work on a stack of critics: tensors of shape ``(n_critics, batch)``; a
``(batch,)`` tensor broadcasts over the critics.

Steps of one critic update (ALGORITHM.md section 1):

1. :func:`select_target_twin` picks, per sample, the target critic with the smaller
   mean (reward critics) or the larger mean (cost critics);
2. :func:`sample_return` draws ``z' = mu' + clip(eps, -3, 3) sigma'``;
3. the caller forms the expected target ``y_q`` and the sampled target ``y_z``;
4. :func:`update_running_std` updates ``sigma_bar`` (moving average of batch-mean sigma);
5. :func:`dsac_t_critic_loss` is the surrogate whose gradient is the Gaussian
   negative log-likelihood gradient with expected-value substituting (the mean is
   pulled toward ``y_q``), the std fitted to the clipped sampled target ``y_b`` and the
   whole gradient scaled by ``sigma_bar^2 + eps_b`` (variance-based gradient adjusting).
"""

from __future__ import annotations

import torch as th

__all__ = [
    "clipped_sample_target",
    "dsac_t_critic_loss",
    "gaussian_nll",
    "sample_return",
    "select_target_twin",
    "update_running_std",
]

EPS_B = 0.1  # the DSAC-T "bias" that keeps the gradient scale finite for small sigma


def select_target_twin(
    mean: th.Tensor, std: th.Tensor, pessimistic: str = "min"
) -> tuple[th.Tensor, th.Tensor]:
    """Per sample, the twin whose mean is the smaller (``"min"``, reward) or larger (``"max"``, cost).

    :param mean: target-critic means, shape ``(n_critics, batch)``
    :param std: target-critic standard deviations, same shape
    :param pessimistic: ``"min"`` or ``"max"``
    :return: ``(mu', sigma')``, each of shape ``(batch,)``
    """
    if mean.shape != std.shape or mean.dim() != 2:
        raise ValueError(
            f"mean and std must both have shape (n_critics, batch), got {tuple(mean.shape)}, {tuple(std.shape)}"
        )
    if pessimistic == "min":
        idx = mean.argmin(dim=0, keepdim=True)
    elif pessimistic == "max":
        idx = mean.argmax(dim=0, keepdim=True)
    else:
        raise ValueError(f"pessimistic must be 'min' or 'max', got {pessimistic!r}")
    return mean.gather(0, idx).squeeze(0), std.gather(0, idx).squeeze(0)


def sample_return(
    mean: th.Tensor, std: th.Tensor, noise_clip: float = 3.0, noise: th.Tensor | None = None
) -> th.Tensor:
    """Clipped sample of the return distribution ``z = mu + clip(eps, -c, c) sigma``, ``eps ~ N(0, 1)``.

    :param noise: optional pre-drawn standard normal noise of the same shape (for tests)
    """
    if noise is None:
        noise = th.randn_like(mean)
    return mean + noise.clamp(-noise_clip, noise_clip) * std


def update_running_std(std_bar: th.Tensor, batch_std: th.Tensor, tau_b: float) -> th.Tensor:
    """``sigma_bar <- (1 - tau_b) sigma_bar + tau_b mean(sigma)`` per critic.

    A negative ``std_bar`` marks "not initialised yet": it is replaced by the batch mean
    (as in the reference implementation), without a host sync.

    :param std_bar: running std per critic, shape ``(n_critics,)``
    :param batch_std: current std, shape ``(n_critics, batch)``
    :return: the new running std, shape ``(n_critics,)``
    """
    if not (0.0 < tau_b <= 1.0):
        raise ValueError(f"tau_b must be in (0, 1], got {tau_b!r}")
    batch_mean = batch_std.detach().mean(dim=-1)
    return th.where(std_bar < 0, batch_mean, (1.0 - tau_b) * std_bar + tau_b * batch_mean)


def clipped_sample_target(
    mean: th.Tensor, target_z: th.Tensor, std_bar: th.Tensor, clip_factor: float = 3.0
) -> th.Tensor:
    """``y_b = mu + clip(y_z - mu, -b, b)`` with ``b = clip_factor * sigma_bar`` (no gradient).

    :param mean: online critic means ``(n_critics, batch)`` (detached inside)
    :param target_z: sampled target ``y_z``, ``(batch,)`` or ``(n_critics, batch)``
    :param std_bar: running std ``(n_critics,)``
    """
    mean_d = mean.detach()
    bound = clip_factor * std_bar.detach().unsqueeze(-1)
    return mean_d + th.clamp(target_z - mean_d, -bound, bound)


def dsac_t_critic_loss(
    mean: th.Tensor,
    std: th.Tensor,
    target_q: th.Tensor,
    target_z: th.Tensor,
    std_bar: th.Tensor,
    clip_factor: float = 3.0,
    eps_b: float = EPS_B,
    weights: th.Tensor | None = None,
) -> th.Tensor:
    """DSAC-T critic loss of each critic (a surrogate with the right gradient, not an NLL value).

    ``loss_i = (sigma_bar_i^2 + eps_b) * mean( -(y_q - mu_d)/(sigma_d^2 + eps_b) * mu_i
    - ((mu_d - y_b)^2 - sigma_d^2)/(sigma_d^3 + eps_b) * sigma_i )``, ``mu_d, sigma_d`` detached.

    Per sample (before the batch mean) its gradient is
    ``dL/dmu = (sigma_bar^2 + eps_b) sigma^2 / (sigma^2 + eps_b) * dNLL(y_q; mu, sigma)/dmu`` and
    ``dL/dsigma = (sigma_bar^2 + eps_b) sigma^3 / (sigma^3 + eps_b) * dNLL(y_b; mu, sigma)/dsigma``:
    the Gaussian NLL gradient, mean toward the expected target, std toward the clipped
    sampled target, scaled by ``sigma_bar^2`` (exactly so when ``eps_b = 0``).

    :param mean: online critic means ``(n_critics, batch)``
    :param std: online critic stds ``(n_critics, batch)`` (> 0)
    :param target_q: expected target ``y_q`` (no gradient), ``(batch,)`` or ``(n_critics, batch)``
    :param target_z: sampled target ``y_z`` (no gradient), same
    :param std_bar: running std per critic ``(n_critics,)`` (no gradient)
    :param clip_factor: ``b = clip_factor * sigma_bar`` bounds the sampled target
    :param eps_b: the regularising constant (0.1 in DSAC-T)
    :param weights: optional per-sample importance weights ``(batch,)``
    :return: per-critic losses, shape ``(n_critics,)``
    """
    if mean.shape != std.shape:
        raise ValueError(
            f"mean and std must have the same shape, got {tuple(mean.shape)} and {tuple(std.shape)}"
        )
    mean_d = mean.detach()
    std_d = std.detach()
    target_b = clipped_sample_target(mean, target_z.detach(), std_bar, clip_factor)
    mean_term = -(target_q.detach() - mean_d) / (std_d.pow(2) + eps_b) * mean
    std_term = -((mean_d - target_b).pow(2) - std_d.pow(2)) / (std_d.pow(3) + eps_b) * std
    per_sample = mean_term + std_term
    if weights is not None:
        per_sample = per_sample * weights.detach()
    return (std_bar.detach().pow(2) + eps_b) * per_sample.mean(dim=-1)


def gaussian_nll(target: th.Tensor, mean: th.Tensor, std: th.Tensor) -> th.Tensor:
    """Gaussian negative log-likelihood ``log sigma + (y - mu)^2 / (2 sigma^2)`` (+ const), elementwise."""
    return th.log(std) + (target - mean).pow(2) / (2.0 * std.pow(2))

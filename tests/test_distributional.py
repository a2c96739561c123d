"""DSAC-T critic maths: the surrogate loss has the Gaussian NLL gradient it stands for."""

from __future__ import annotations

import pytest
import torch as th

from sb3_dsach.dsac.distributional import (
    clipped_sample_target,
    dsac_t_critic_loss,
    gaussian_nll,
    sample_return,
    select_target_twin,
    update_running_std,
)


def _batch(n_critics: int = 2, batch: int = 16, seed: int = 0):
    gen = th.Generator().manual_seed(seed)
    mean = th.randn(n_critics, batch, generator=gen, dtype=th.float64).requires_grad_(True)
    std = (th.rand(n_critics, batch, generator=gen, dtype=th.float64) + 0.2).requires_grad_(True)
    target_q = th.randn(batch, generator=gen, dtype=th.float64)
    target_z = target_q + 3.0 * th.randn(batch, generator=gen, dtype=th.float64)  # some beyond the clip
    std_bar = th.tensor([0.5, 0.8], dtype=th.float64)[:n_critics]
    return mean, std, target_q, target_z, std_bar


def test_loss_gradient_equals_scaled_nll_gradient_without_eps() -> None:
    mean, std, target_q, target_z, std_bar = _batch()
    loss = dsac_t_critic_loss(mean, std, target_q, target_z, std_bar, clip_factor=3.0, eps_b=0.0).sum()
    g_mean, g_std = th.autograd.grad(loss, [mean, std])

    # reference: NLL with the mean pulled to y_q and the std fitted to the clipped y_b, times sigma_bar^2
    target_b = clipped_sample_target(mean, target_z, std_bar, 3.0)
    scale = std_bar.pow(2).unsqueeze(-1)
    nll_mean = (scale * gaussian_nll(target_q, mean, std.detach())).mean(dim=-1).sum()
    nll_std = (scale * gaussian_nll(target_b, mean.detach(), std)).mean(dim=-1).sum()
    (ref_mean,) = th.autograd.grad(nll_mean, [mean])
    (ref_std,) = th.autograd.grad(nll_std, [std])
    th.testing.assert_close(g_mean, ref_mean)
    th.testing.assert_close(g_std, ref_std)


def test_loss_gradient_with_eps_b_is_the_regularised_nll_gradient() -> None:
    mean, std, target_q, target_z, std_bar = _batch(seed=1)
    eps = 0.1
    loss = dsac_t_critic_loss(mean, std, target_q, target_z, std_bar, eps_b=eps).sum()
    g_mean, g_std = th.autograd.grad(loss, [mean, std])
    target_b = clipped_sample_target(mean, target_z, std_bar, 3.0)
    (d_nll_mu,) = th.autograd.grad(gaussian_nll(target_q, mean, std.detach()).sum(), [mean])
    (d_nll_sigma,) = th.autograd.grad(gaussian_nll(target_b, mean.detach(), std).sum(), [std])
    s, sb2 = std.detach(), std_bar.pow(2).unsqueeze(-1)
    batch = mean.shape[1]
    th.testing.assert_close(g_mean, (sb2 + eps) * s**2 / (s**2 + eps) * d_nll_mu / batch)
    th.testing.assert_close(g_std, (sb2 + eps) * s**3 / (s**3 + eps) * d_nll_sigma / batch)


def test_sampled_target_is_clipped_to_three_running_std() -> None:
    mean = th.zeros(2, 3)
    std_bar = th.tensor([1.0, 2.0])
    target_z = th.tensor([10.0, -10.0, 1.0])
    y_b = clipped_sample_target(mean, target_z, std_bar, clip_factor=3.0)
    th.testing.assert_close(y_b, th.tensor([[3.0, -3.0, 1.0], [6.0, -6.0, 1.0]]))


def test_importance_weights_scale_per_sample_terms() -> None:
    mean, std, target_q, target_z, std_bar = _batch(seed=2)
    weights = th.rand(mean.shape[1], dtype=th.float64)
    loss_w = dsac_t_critic_loss(mean, std, target_q, target_z, std_bar, weights=weights)
    per_sample_grads = []
    for i in range(mean.shape[1]):  # weighted sum of single-sample losses, by hand
        li = dsac_t_critic_loss(
            mean[:, i : i + 1], std[:, i : i + 1], target_q[i : i + 1], target_z[i : i + 1], std_bar
        )
        per_sample_grads.append(weights[i] * li)
    th.testing.assert_close(loss_w, th.stack(per_sample_grads).sum(0) / mean.shape[1])


def test_select_target_twin_min_and_max() -> None:
    mean = th.tensor([[1.0, 5.0], [2.0, 4.0]])
    std = th.tensor([[0.1, 0.5], [0.2, 0.4]])
    mu, sigma = select_target_twin(mean, std, "min")
    th.testing.assert_close(mu, th.tensor([1.0, 4.0]))
    th.testing.assert_close(sigma, th.tensor([0.1, 0.4]))
    mu, sigma = select_target_twin(mean, std, "max")
    th.testing.assert_close(mu, th.tensor([2.0, 5.0]))
    th.testing.assert_close(sigma, th.tensor([0.2, 0.5]))
    with pytest.raises(ValueError, match="'min' or 'max', got 'mean'"):
        select_target_twin(mean, std, "mean")


def test_sample_return_clips_noise() -> None:
    z = sample_return(th.ones(4), th.full((4,), 2.0), noise=th.tensor([-10.0, -1.0, 0.5, 7.0]))
    th.testing.assert_close(z, th.tensor([-5.0, -1.0, 2.0, 7.0]))


def test_running_std_initialises_then_averages() -> None:
    std_bar = th.tensor([-1.0, -1.0])
    batch_std = th.tensor([[1.0, 3.0], [2.0, 2.0]])
    std_bar = update_running_std(std_bar, batch_std, tau_b=0.1)
    th.testing.assert_close(std_bar, th.tensor([2.0, 2.0]))
    std_bar = update_running_std(std_bar, th.tensor([[4.0, 4.0], [0.0, 0.0]]), tau_b=0.1)
    th.testing.assert_close(std_bar, th.tensor([2.2, 1.8]))
    with pytest.raises(ValueError, match="tau_b must be in \\(0, 1\\], got 0.0"):
        update_running_std(std_bar, batch_std, tau_b=0.0)

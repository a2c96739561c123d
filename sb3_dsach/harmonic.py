"""Harmonic gradient of DSAC-H (harmonic policy iteration), pure torch.

The paper's problem (eq. "harmonic_gradient"), with the two *loss* gradients
``g_r`` (reward side, including the entropy term) and ``g_c`` (cost side) and the
nominal gradient ``g0 = g_r + lam * g_c``::

    min_h max_{i in {r, c}} -<g_i, h>    s.t.  ||h - g0|| <= rho ||g0||

Writing ``h = g0 + d`` with ``||d|| <= R`` (``R = rho ||g0||``) and
``min_i <g_i, h> = min_{w in [0,1]} <g_w, h>`` with ``g_w = w g_r + (1 - w) g_c``,
the minimax theorem gives the one-dimensional convex dual::

    F(w) = <g_w, g0> + R ||g_w||,       w* = argmin_{w in [0,1]} F(w),
    h    = g0 + R g_w* / ||g_w*||.

With ``e = g_r - g_c`` and ``p`` the point of the line ``{g_c + t e}`` closest to
the origin, ``g_w = p + u e`` with ``u = w + <g_c, e>/||e||^2``, so that
``||g_w||^2 = ||p||^2 + ||e||^2 u^2`` and the stationarity condition
``<e, g0> + R ||e||^2 u / ||g_w|| = 0`` has the closed-form root
``u = -a sqrt(D) / sqrt(A (R^2 A - a^2))`` (``A = ||e||^2``, ``a = <e, g0>``,
``D = ||p||^2``) when ``R^2 A > a^2``; otherwise ``F`` is monotone and the optimum is
an end point. Convexity makes clipping the root to ``[0, 1]`` exact. All scalars
are computed in float64 on rescaled copies of the inputs (the problem is positively
homogeneous), so tiny and huge norms behave like unit ones.

Degenerate cases are resolved by taking, among all optimal ``h``, the one closest to
``g0``: if ``g_w* = 0`` (a zero gradient, or ``g_r`` and ``g_c`` exactly opposite)
the optimal set is ``{h in ball : <g_r, h> >= 0, <g_c, h> >= 0}`` and ``h`` is the
projection of ``g0`` onto it.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import torch as th

__all__ = ["HarmonicSolution", "harmonic_dual", "harmonic_gradient", "solve_harmonic"]


class HarmonicSolution(NamedTuple):
    """Result of :func:`solve_harmonic`.

    :param h: harmonic gradient, same shape/dtype/device as the inputs
    :param w: optimal dual weight ``w*`` of ``g_r`` (``1 - w*`` is the weight of ``g_c``)
    :param cosine: cosine between ``g_r`` and ``g_c`` (0 when one of them is zero)
    :param conflict: whether ``<g_r, g_c> < 0``
    """

    h: th.Tensor
    w: float
    cosine: float
    conflict: bool


def _check_inputs(g_r: th.Tensor, g_c: th.Tensor, lam: float, rho: float, max_iter: int) -> None:
    if not isinstance(g_r, th.Tensor) or not isinstance(g_c, th.Tensor):
        raise TypeError(
            f"g_r and g_c must be torch tensors, got {type(g_r).__name__} and {type(g_c).__name__}"
        )
    if g_r.dim() != 1 or g_c.dim() != 1:
        raise ValueError(
            f"g_r and g_c must be 1-D tensors, got shapes {tuple(g_r.shape)} and {tuple(g_c.shape)}"
        )
    if g_r.shape != g_c.shape:
        raise ValueError(
            f"g_r and g_c must have the same shape, got {tuple(g_r.shape)} and {tuple(g_c.shape)}"
        )
    if g_r.dtype != g_c.dtype or not g_r.dtype.is_floating_point:
        raise ValueError(f"g_r and g_c must share one floating dtype, got {g_r.dtype} and {g_c.dtype}")
    if g_r.device != g_c.device:
        raise ValueError(f"g_r and g_c must be on the same device, got {g_r.device} and {g_c.device}")
    if isinstance(rho, bool) or not isinstance(rho, (int, float)) or not (0.0 <= rho < 1.0):
        raise ValueError(f"rho must be a number in [0, 1), got {rho!r}")
    if isinstance(lam, bool) or not isinstance(lam, (int, float)) or not (0.0 <= lam < math.inf):
        raise ValueError(f"lam must be a finite number >= 0, got {lam!r}")
    if isinstance(max_iter, bool) or not isinstance(max_iter, int) or max_iter < 0:
        raise ValueError(f"max_iter must be an integer >= 0, got {max_iter!r}")


def _solve_w(
    a: float, big_a: float, b_ratio: float, d: float, radius: float, max_iter: int
) -> tuple[float, bool]:
    """Minimise ``F(w) = a w + R sqrt(A (w + b_ratio)^2 + D)`` (+ const) over ``[0, 1]``.

    :return: ``(w*, interior)``, ``interior`` telling whether the unconstrained root was inside.
    """
    if big_a == 0.0:  # g_r == g_c: F is constant, every w is optimal
        return 1.0, False
    disc = radius * radius * big_a - a * a
    if disc <= 0.0:  # |F'| bounded by R sqrt(A) <= |a|: F monotone, an end point is optimal
        return (0.0 if a > 0.0 else 1.0), False
    u = -a * math.sqrt(d) / math.sqrt(big_a * disc)
    w = u - b_ratio
    if w <= 0.0:
        return 0.0, False
    if w >= 1.0:
        return 1.0, False
    # Safeguarded Newton polish of F'(u) = a + R A u / sqrt(A u^2 + D) = 0 (F'' = R A D / q^1.5 > 0).
    if d > 0.0:

        def grad(u_: float) -> float:
            return a + radius * big_a * u_ / math.sqrt(big_a * u_ * u_ + d)

        g = grad(u)
        for _ in range(max_iter):
            if g == 0.0:
                break
            q = big_a * u * u + d
            hess = radius * big_a * d / (q * math.sqrt(q))
            if not hess > 0.0 or not math.isfinite(hess):
                break
            u_new = u - g / hess
            g_new = grad(u_new)
            if not abs(g_new) < abs(g):
                break
            u, g = u_new, g_new
        w = min(max(u - b_ratio, 0.0), 1.0)
    return w, True


def solve_harmonic(
    g_r: th.Tensor, g_c: th.Tensor, lam: float = 1.0, rho: float = 0.9, max_iter: int = 20
) -> HarmonicSolution:
    """Solve the harmonic-gradient problem exactly and return ``h`` with diagnostics.

    :param g_r: gradient of the reward-side actor loss, 1-D
    :param g_c: gradient of the cost-side actor loss, 1-D (same shape, dtype, device)
    :param lam: nominal cost weight lambda >= 0 (``g0 = g_r + lam g_c``)
    :param rho: harmonic constant in [0, 1): trust-ball radius relative to ``||g0||``
    :param max_iter: bound on the Newton polish iterations applied after the closed form
    :return: :class:`HarmonicSolution`
    """
    _check_inputs(g_r, g_c, lam, rho, max_iter)
    with th.no_grad():
        x = g_r.detach().to(th.float64)
        y = g_c.detach().to(th.float64)
        # Rescale (h is positively homogeneous in (g_r, g_c)): no overflow/underflow in the dots.
        scale = th.maximum(x.abs().max(), y.abs().max()) if x.numel() > 0 else x.new_zeros(())
        safe_scale = th.where(scale > 0, scale, th.ones_like(scale))
        x = x / safe_scale
        y = y / safe_scale
        g0 = x + lam * y
        e = x - y
        big_a_t = th.dot(e, e)
        b_t = th.dot(y, e)
        inv_a = 1.0 / th.clamp(big_a_t, min=1e-300)
        p = y - (b_t * inv_a) * e  # closest point of the line g_c + t e to the origin
        p = p - (th.dot(p, e) * inv_a) * e  # re-orthogonalise against e
        stats = th.stack(
            [
                scale,
                th.dot(x, x),
                th.dot(y, y),
                th.dot(x, y),
                th.dot(g0, g0),
                big_a_t,
                th.dot(e, g0),
                b_t,
                th.dot(p, p),
            ]
        )
        scale_v, xx, yy, xy, n02, big_a, a, b, d = stats.tolist()  # the only host sync
    if not math.isfinite(scale_v) or not all(math.isfinite(v) for v in (xx, yy, xy, n02, big_a, a, b, d)):
        raise ValueError("g_r and g_c must be finite (got inf or NaN entries)")

    cosine = xy / math.sqrt(xx * yy) if xx > 0.0 and yy > 0.0 else 0.0
    cosine = min(max(cosine, -1.0), 1.0)
    conflict = xy < 0.0
    radius = rho * math.sqrt(n02)
    if radius == 0.0:  # rho = 0 or g0 = 0: the ball is the point g0
        return HarmonicSolution(g_r + lam * g_c, 1.0, cosine, conflict)

    b_ratio = b / big_a if big_a > 0.0 else 0.0
    w, interior = _solve_w(a, big_a, b_ratio, d, radius, max_iter)
    with th.no_grad():
        if interior:
            u = w + b_ratio
            norm_gw = math.sqrt(d + big_a * u * u)
            if d > 0.0 and norm_gw > 0.0:
                h = g0 + (radius / norm_gw) * (p + u * e)
            else:  # g_r, g_c exactly opposite: project g0 onto {<e, h> = 0} (inside the ball here)
                h = g0 - (a / big_a) * e
        else:
            g_w = x if w == 1.0 else y
            norm_gw = math.sqrt(xx if w == 1.0 else yy)
            if norm_gw > 0.0:
                h = g0 + (radius / norm_gw) * g_w
            else:  # the chosen gradient is zero: g0 is parallel to the other one and already optimal
                h = g0
        h = (h * safe_scale).to(g_r.dtype)
    return HarmonicSolution(h, w, cosine, conflict)


def harmonic_gradient(
    g_r: th.Tensor, g_c: th.Tensor, lam: float = 1.0, rho: float = 0.9, max_iter: int = 20
) -> th.Tensor:
    """Harmonic gradient ``h`` of DSAC-H: the exact solution of
    ``min_h max_i -<g_i, h>  s.t. ||h - g0|| <= rho ||g0||``, ``g0 = g_r + lam g_c``.

    The actor is then updated along ``-h`` (write ``h`` into ``.grad`` and step the optimiser).

    :param g_r: gradient of the reward-side actor loss (1-D float tensor)
    :param g_c: gradient of the cost-side actor loss (same shape, dtype and device)
    :param lam: nominal cost weight lambda (>= 0)
    :param rho: harmonic constant in [0, 1); 0 returns ``g0``
    :param max_iter: bound on the refinement iterations after the closed-form solution
    :return: ``h``, same shape, dtype and device as ``g_r``
    """
    return solve_harmonic(g_r, g_c, lam=lam, rho=rho, max_iter=max_iter).h


def harmonic_dual(g_r: th.Tensor, g_c: th.Tensor, w: float, lam: float = 1.0, rho: float = 0.9) -> float:
    """Dual objective ``F(w) = <g_w, g0> + rho ||g0|| ||g_w||`` in float64 (for tests and diagnostics).

    ``min_w F(w)`` equals the optimal value ``max_h min_i <g_i, h>`` of the primal problem.
    """
    _check_inputs(g_r, g_c, lam, rho, 0)
    if not (0.0 <= w <= 1.0):
        raise ValueError(f"w must lie in [0, 1], got {w!r}")
    x = g_r.detach().to(th.float64)
    y = g_c.detach().to(th.float64)
    g0 = x + lam * y
    g_w = w * x + (1.0 - w) * y
    return float(th.dot(g_w, g0) + rho * th.linalg.vector_norm(g0) * th.linalg.vector_norm(g_w))

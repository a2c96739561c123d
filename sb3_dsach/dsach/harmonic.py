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
an end point. Convexity makes clipping the root to ``[0, 1]`` exact. Every scalar
comes from the float64 Gram matrix of ``(g_r, g_c, g0, e)`` (rescaled by the largest
entry when squares would over- or underflow; the problem is positively homogeneous),
reading each quantity from the better-conditioned pair of rows, and ``h`` is formed in
float64 as a combination of those rows, so tiny, huge and nearly opposite gradients
are handled to float precision.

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
) -> tuple[float, float, bool]:
    """Minimise ``F(w) = a w + R sqrt(A (w + b_ratio)^2 + D)`` (+ const) over ``[0, 1]``.

    :return: ``(w*, u*, interior)`` with ``u* = w* + b_ratio``; ``interior`` tells whether
        the stationary point lies strictly inside ``(0, 1)``.
    """
    if big_a == 0.0:  # g_r == g_c: F is constant, every w is optimal
        return 1.0, 1.0 + b_ratio, False
    disc = radius * radius * big_a - a * a
    if disc <= 0.0:  # |F'| bounded by R sqrt(A) <= |a|: F monotone, an end point is optimal
        w = 0.0 if a > 0.0 else 1.0
        return w, w + b_ratio, False
    u = -a * math.sqrt(d) / math.sqrt(big_a * disc)
    w = u - b_ratio
    if w <= 0.0:
        return 0.0, b_ratio, False
    if w >= 1.0:
        return 1.0, 1.0 + b_ratio, False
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
            if not abs(g_new) < abs(g) or not (0.0 < u_new - b_ratio < 1.0):
                break
            u, g = u_new, g_new
        w = u - b_ratio
    return w, u, True


def _combine_and_gram(rows: th.Tensor, lam: float) -> list[list[float]]:
    """Fill rows 2, 3 with ``g0 = g_r + lam g_c`` and ``e = g_r - g_c``; return the 4x4 Gram matrix.

    The ``tolist`` is the one host sync of the solver.
    """
    th.add(rows[0], rows[1], alpha=lam, out=rows[2])
    th.sub(rows[0], rows[1], out=rows[3])
    return (rows @ rows.T).tolist()


def solve_harmonic(
    g_r: th.Tensor, g_c: th.Tensor, lam: float = 1.0, rho: float = 0.9, max_iter: int = 20
) -> HarmonicSolution:
    """Solve the harmonic-gradient problem exactly and return ``h`` with diagnostics.

    Cost: the rows ``g_r, g_c, g0, e = g_r - g_c`` in float64, one 4x4 Gram product and
    one matrix-vector product for ``h``; the scalar problem is solved on the host in
    float64. Inner products are read from the pair of rows that is better conditioned
    (``(g_r, g_c)`` or ``(g0, e)``), which keeps nearly opposite gradients accurate.

    :param g_r: gradient of the reward-side actor loss, 1-D
    :param g_c: gradient of the cost-side actor loss, 1-D (same shape, dtype, device)
    :param lam: nominal cost weight lambda >= 0 (``g0 = g_r + lam g_c``)
    :param rho: harmonic constant in [0, 1): trust-ball radius relative to ``||g0||``
    :param max_iter: bound on the Newton polish iterations applied after the closed form
    :return: :class:`HarmonicSolution`
    """
    _check_inputs(g_r, g_c, lam, rho, max_iter)
    lam = float(lam)
    with th.no_grad():
        rows = th.empty((4, g_r.numel()), dtype=th.float64, device=g_r.device)
        rows[0].copy_(g_r.detach())
        rows[1].copy_(g_c.detach())
        gram = _combine_and_gram(rows, lam)
        scale = 1.0
        diag = [gram[i][i] for i in range(4)]
        if not all(math.isfinite(x) for row in gram for x in row) or not (1e-240 < max(diag[:2]) < 1e240):
            # non-finite input, exact zeros, or squares that over/underflow: rescale (h is homogeneous)
            biggest = float(rows[:2].abs().max()) if g_r.numel() > 0 else 0.0
            if not math.isfinite(biggest):
                raise ValueError("g_r and g_c must be finite (got inf or NaN entries)")
            if biggest == 0.0:
                return HarmonicSolution(th.zeros_like(g_r), 1.0, 0.0, False)
            scale = biggest
            rows[:2] /= scale
            gram = _combine_and_gram(rows, lam)

    rr, rc, cc = gram[0][0], gram[0][1], gram[1][1]
    n02, a, big_a, b = gram[2][2], gram[2][3], gram[3][3], gram[1][3]  # ||g0||^2, <e,g0>, ||e||^2, <g_c,e>
    cosine = min(max(rc / math.sqrt(rr * cc), -1.0), 1.0) if rr > 0.0 and cc > 0.0 else 0.0
    conflict = rc < 0.0
    radius = rho * math.sqrt(n02)
    if radius == 0.0:  # rho = 0 or g0 = 0: the ball is the point g0
        return HarmonicSolution(g_r + lam * g_c, 1.0, cosine, conflict)

    # squared sine of the angle within each basis: the larger one gives the accurate determinant
    det_xy, det_w = max(rr * cc - rc * rc, 0.0), max(n02 * big_a - a * a, 0.0)
    use_w_basis = det_w * rr * cc >= det_xy * n02 * big_a
    if big_a > 0.0:
        b_ratio = b / big_a
        d = det_w / ((1.0 + lam) ** 2 * big_a) if use_w_basis else det_xy / big_a
    else:
        b_ratio, d = 0.0, 0.0
    w, u, interior = _solve_w(a, big_a, b_ratio, d, radius, max_iter)

    # h = g0 + R g_w / ||g_w||, as coefficients of the rows (g_r, g_c, g0, e)
    coef = [0.0, 0.0, 1.0, 0.0]
    if interior:
        if d == 0.0:  # exactly opposite: project g0 onto {<e, h> = 0} (inside the ball here)
            coef[3] = -a / big_a
        else:
            if use_w_basis:  # g_w = g0/(1+lam) + (w - 1/(1+lam)) e,  w - 1/(1+lam) = u - a/((1+lam) A)
                c0, c1 = 1.0 / (1.0 + lam), u - a / ((1.0 + lam) * big_a)
                q = c0 * c0 * n02 + 2.0 * c0 * c1 * a + c1 * c1 * big_a
                idx = (2, 3)
            else:  # g_w = w g_r + (1 - w) g_c
                c0, c1 = w, 1.0 - w
                q = c0 * c0 * rr + 2.0 * c0 * c1 * rc + c1 * c1 * cc
                idx = (0, 1)
            norm_gw = math.sqrt(max(q, d))  # ||g_w||^2 >= D
            coef[idx[0]] += radius * c0 / norm_gw
            coef[idx[1]] += radius * c1 / norm_gw
    elif w == 1.0:
        coef[0] = radius / math.sqrt(rr) if rr > 0.0 else 0.0
    else:  # a zero g_w leaves h = g0: g0 is then parallel to the other gradient and optimal
        coef[1] = radius / math.sqrt(cc) if cc > 0.0 else 0.0
    with th.no_grad():
        h = th.mv(rows.T, rows.new_tensor(coef))
        if scale != 1.0:
            h = h * scale
        h = h.to(g_r.dtype)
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

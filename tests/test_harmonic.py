"""harmonic_gradient: exact optimum of the paper's minimax problem, checked against scipy."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch as th
from scipy.optimize import minimize, minimize_scalar

from sb3_dsach.dsach.harmonic import harmonic_dual, harmonic_gradient, solve_harmonic


def worst_inner(g_r: np.ndarray, g_c: np.ndarray, h: np.ndarray) -> float:
    return float(min(g_r @ h, g_c @ h))


def scipy_primal(g_r: np.ndarray, g_c: np.ndarray, lam: float, rho: float) -> np.ndarray:
    """Independent solution: SLSQP on max_{h,t} t s.t. <g_i,h> >= t, ||h-g0||^2 <= (rho||g0||)^2."""
    scale = max(np.linalg.norm(g_r), np.linalg.norm(g_c))
    g_r, g_c = g_r / scale, g_c / scale
    g0 = g_r + lam * g_c
    radius2 = (rho * np.linalg.norm(g0)) ** 2
    n = g0.size
    z0 = np.concatenate([g0, [worst_inner(g_r, g_c, g0)]])
    cons = [
        {"type": "ineq", "fun": lambda z: g_r @ z[:n] - z[n]},
        {"type": "ineq", "fun": lambda z: g_c @ z[:n] - z[n]},
        {"type": "ineq", "fun": lambda z: radius2 - np.sum((z[:n] - g0) ** 2)},
    ]
    z = z0
    for _ in range(3):  # SLSQP sometimes stops with status 8 next to the optimum: restart from there
        res = minimize(
            lambda z: -z[n], z, constraints=cons, method="SLSQP", options={"ftol": 1e-10, "maxiter": 1000}
        )
        z = res.x
        if res.success:
            break
    assert res.status in (0, 8), res.message
    assert min(c["fun"](z) for c in cons) >= -1e-7  # feasible (to SLSQP accuracy)
    return z[:n] * scale


def random_instance(rng: np.random.Generator, dim: int) -> tuple[np.ndarray, np.ndarray, float, float]:
    g_r = rng.normal(size=dim) * 10 ** rng.uniform(-1, 1)
    # Mix in -g_r so that a good share of the instances conflict (cosine < 0).
    g_c = rng.normal(size=dim) - rng.uniform(0, 2) * g_r / np.linalg.norm(g_r) * math.sqrt(dim)
    g_c *= 10 ** rng.uniform(-1, 1)
    lam = float(rng.uniform(0.0, 3.0))
    rho = float(rng.uniform(0.05, 0.99))
    return g_r, g_c, lam, rho


@pytest.mark.parametrize("dim", [2, 3, 5, 10, 20, 50])
def test_matches_scipy_on_random_instances(dim: int) -> None:
    rng = np.random.default_rng(dim)
    n_conflict = 0
    for _ in range(15):
        g_r, g_c, lam, rho = random_instance(rng, dim)
        n_conflict += int(g_r @ g_c < 0)
        h = harmonic_gradient(th.from_numpy(g_r), th.from_numpy(g_c), lam=lam, rho=rho).numpy()
        h_ref = scipy_primal(g_r, g_c, lam, rho)
        g0 = g_r + lam * g_c
        # feasible, at least as good as scipy, and the same point (the optimum is unique here)
        assert np.linalg.norm(h - g0) <= rho * np.linalg.norm(g0) * (1 + 1e-12)
        scale = np.linalg.norm(g_r) * np.linalg.norm(h)
        assert worst_inner(g_r, g_c, h) >= worst_inner(g_r, g_c, h_ref) - 1e-7 * scale
        np.testing.assert_allclose(h, h_ref, rtol=0, atol=1e-5 * np.linalg.norm(g0))
    assert n_conflict >= 3  # the instances do exercise conflicting gradients


@pytest.mark.parametrize("seed", range(5))
def test_zero_duality_gap_to_float64_precision(seed: int) -> None:
    """Primal value of h equals min_w F(w) found by an independent bounded 1-D search."""
    rng = np.random.default_rng(100 + seed)
    for dim in (2, 7, 40):
        g_r, g_c, lam, rho = random_instance(rng, dim)
        tr, tc = th.from_numpy(g_r), th.from_numpy(g_c)
        sol = solve_harmonic(tr, tc, lam=lam, rho=rho)
        primal = worst_inner(g_r, g_c, sol.h.numpy())
        ref = minimize_scalar(
            lambda w, tr=tr, tc=tc, lam=lam, rho=rho: harmonic_dual(tr, tc, w, lam, rho),
            bounds=(0, 1),
            method="bounded",
            options={"xatol": 1e-12},
        )
        dual_min = min(ref.fun, harmonic_dual(tr, tc, 0.0, lam, rho), harmonic_dual(tr, tc, 1.0, lam, rho))
        tol = 1e-12 * (np.linalg.norm(g_r) + np.linalg.norm(g_c)) * np.linalg.norm(g_r + lam * g_c)
        # weak duality: primal <= any dual value; exactness: primal == F(w*) == min F
        assert primal <= dual_min + tol
        assert primal == pytest.approx(harmonic_dual(tr, tc, sol.w, lam, rho), abs=tol)
        assert harmonic_dual(tr, tc, sol.w, lam, rho) <= dual_min + tol


def test_orthogonal_unit_gradients_2d() -> None:
    h = harmonic_gradient(th.tensor([1.0, 0.0]), th.tensor([0.0, 1.0]), lam=1.0, rho=0.9)
    # symmetric: w* = 1/2, h = g0 + 0.9 ||g0|| (1,1)/sqrt 2 = (1.9, 1.9)
    th.testing.assert_close(h, th.tensor([1.9, 1.9]))
    assert solve_harmonic(th.tensor([1.0, 0.0]), th.tensor([0.0, 1.0])).w == pytest.approx(0.5)


def test_opposite_gradients_2d() -> None:
    # g0 = (0.5, 0), radius 0.45: the best point moves toward the hyperplane h_1 = 0 as far as allowed
    sol = solve_harmonic(
        th.tensor([1.0, 0.0], dtype=th.float64), th.tensor([-1.0, 0.0], dtype=th.float64), lam=0.5, rho=0.9
    )
    th.testing.assert_close(sol.h, th.tensor([0.05, 0.0], dtype=th.float64))
    assert sol.w == 0.0 and sol.conflict and sol.cosine == pytest.approx(-1.0)


def test_parallel_gradients_2d() -> None:
    g_r = th.tensor([0.6, 0.8], dtype=th.float64)
    h = harmonic_gradient(g_r, 2 * g_r, lam=1.0, rho=0.9)
    # g0 = 3 g_r; the worse objective is g_r, so h = (3 + 2.7) g_r
    th.testing.assert_close(h, 5.7 * g_r)


def test_conflicting_2d_against_closed_form_geometry() -> None:
    # g_r = (1, 0), g_c = (-1, 1), lam = 1: g0 = (0, 1); the optimum equalises the two inner products
    g_r = th.tensor([1.0, 0.0], dtype=th.float64)
    g_c = th.tensor([-1.0, 1.0], dtype=th.float64)
    sol = solve_harmonic(g_r, g_c, lam=1.0, rho=0.9)
    h = sol.h
    assert float(th.dot(g_r, h)) == pytest.approx(float(th.dot(g_c, h)), abs=1e-12)
    assert float(th.linalg.vector_norm(h - th.tensor([0.0, 1.0], dtype=th.float64))) == pytest.approx(0.9)
    # h = (t, 2t) on the circle |h - (0,1)| = 0.9:  5t^2 - 4t + 1 - 0.81 = 0, larger root
    t = (4 + math.sqrt(16 - 20 * 0.19)) / 10
    th.testing.assert_close(h, th.tensor([t, 2 * t], dtype=th.float64))
    assert 0.0 < sol.w < 1.0 and sol.conflict


def test_rho_zero_gives_nominal_gradient() -> None:
    g_r, g_c = th.randn(30), th.randn(30)
    th.testing.assert_close(harmonic_gradient(g_r, g_c, lam=0.7, rho=0.0), g_r + 0.7 * g_c)


@pytest.mark.parametrize(
    ("g_r", "g_c", "expected"),
    [
        ([0.0, 0.0], [0.0, 0.0], [0.0, 0.0]),  # both zero
        ([1.0, 2.0], [0.0, 0.0], [1.0, 2.0]),  # zero cost gradient: g0 already optimal (value 0)
        ([0.0, 0.0], [1.0, 2.0], [1.0, 2.0]),  # zero reward gradient
        ([1.0, -2.0], [-1.0, 2.0], [0.0, 0.0]),  # g0 = 0: radius 0
    ],
)
def test_degenerate_inputs_are_finite(g_r: list, g_c: list, expected: list) -> None:
    h = harmonic_gradient(th.tensor(g_r), th.tensor(g_c), lam=1.0, rho=0.9)
    assert th.isfinite(h).all()
    th.testing.assert_close(h, th.tensor(expected))


@pytest.mark.parametrize("scale", [1e-30, 1e-12, 1e12, 1e30])
def test_scale_invariance_tiny_and_huge_float32(scale: float) -> None:
    gen = th.Generator().manual_seed(0)
    g_r, g_c = th.randn(40, generator=gen), th.randn(40, generator=gen) - 0.5 * th.randn(1, generator=gen)
    h_unit = harmonic_gradient(g_r.double(), g_c.double())
    h = harmonic_gradient((g_r.double() * scale).float(), (g_c.double() * scale).float())
    assert h.dtype == th.float32 and th.isfinite(h).all()
    th.testing.assert_close(h.double() / scale, h_unit, rtol=1e-5, atol=1e-5)


def test_nearly_opposite_gradients_stay_optimal() -> None:
    g_r = th.tensor([1.0, 1e-9, 0.0], dtype=th.float64)
    g_c = th.tensor([-1.0, 0.0, 1e-9], dtype=th.float64)
    sol = solve_harmonic(g_r, g_c, lam=1.3, rho=0.5)
    assert th.isfinite(sol.h).all()
    g0 = g_r + 1.3 * g_c
    assert float(th.linalg.vector_norm(sol.h - g0)) <= 0.5 * float(th.linalg.vector_norm(g0)) * (1 + 1e-12)
    primal = min(float(th.dot(g_r, sol.h)), float(th.dot(g_c, sol.h)))
    assert primal == pytest.approx(harmonic_dual(g_r, g_c, sol.w, 1.3, 0.5), abs=1e-12)


@pytest.mark.parametrize("delta", [1e-3, 1e-5, 1e-7])
def test_nearly_opposite_with_small_nominal_gradient(delta: float) -> None:
    """g0 = (0, d, d) is tiny next to g_r, g_c: the ball reaches {<g_r,h> = <g_c,h>} (interior w)."""
    g_r = th.tensor([1.0, delta, 0.0], dtype=th.float64)
    g_c = th.tensor([-1.0, 0.0, delta], dtype=th.float64)
    sol = solve_harmonic(g_r, g_c, lam=1.0, rho=0.9)
    g0 = g_r + g_c
    assert 0.0 < sol.w < 1.0
    assert float(th.linalg.vector_norm(sol.h - g0)) <= 0.9 * float(th.linalg.vector_norm(g0)) * (1 + 1e-9)
    primal = min(float(th.dot(g_r, sol.h)), float(th.dot(g_c, sol.h)))
    grid = min(harmonic_dual(g_r, g_c, float(w), 1.0, 0.9) for w in np.linspace(0, 1, 2001))
    scale = float(th.linalg.vector_norm(g0)) ** 2
    assert primal == pytest.approx(harmonic_dual(g_r, g_c, sol.w, 1.0, 0.9), abs=1e-9 * scale)
    assert primal >= grid - 1e-9 * scale  # nothing on the dual grid is better


@pytest.mark.parametrize("scale", [1e-200, 1e200])
def test_extreme_float64_norms_are_rescaled(scale: float) -> None:
    gen = th.Generator().manual_seed(1)
    g_r, g_c = th.randn(25, generator=gen, dtype=th.float64), th.randn(25, generator=gen, dtype=th.float64)
    h = harmonic_gradient(g_r * scale, g_c * scale)
    assert th.isfinite(h).all()
    th.testing.assert_close(h / scale, harmonic_gradient(g_r, g_c), rtol=1e-12, atol=0)


def test_preserves_shape_dtype_device_and_does_not_touch_inputs() -> None:
    g_r, g_c = th.randn(17), th.randn(17)
    g_r_copy, g_c_copy = g_r.clone(), g_c.clone()
    h = harmonic_gradient(g_r, g_c)
    assert h.shape == g_r.shape and h.dtype == g_r.dtype and h.device == g_r.device
    assert th.equal(g_r, g_r_copy) and th.equal(g_c, g_c_copy)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"rho": 1.0}, "rho must be a number in \\[0, 1\\), got 1.0"),
        ({"rho": -0.1}, "rho must be"),
        ({"lam": -1.0}, "lam must be a finite number >= 0, got -1.0"),
        ({"lam": math.inf}, "lam must be"),
        ({"max_iter": -1}, "max_iter must be an integer >= 0, got -1"),
    ],
)
def test_invalid_arguments_raise_clear_errors(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        harmonic_gradient(th.ones(3), th.ones(3), **kwargs)


def test_invalid_tensors_raise_clear_errors() -> None:
    with pytest.raises(ValueError, match="same shape"):
        harmonic_gradient(th.ones(3), th.ones(4))
    with pytest.raises(ValueError, match="1-D"):
        harmonic_gradient(th.ones(2, 2), th.ones(2, 2))
    with pytest.raises(ValueError, match="floating dtype"):
        harmonic_gradient(th.ones(3, dtype=th.int64), th.ones(3, dtype=th.int64))
    with pytest.raises(ValueError, match="finite"):
        harmonic_gradient(th.tensor([1.0, float("nan")]), th.ones(2))

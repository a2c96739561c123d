"""Ego model of multilane-v0: semi-implicit bicycle vs. the continuous model, actuators."""

import math

import pytest

from sb3_dsach.envs.dynamics import (
    AX_MAX,
    AX_MIN,
    DELTA_AX_MAX,
    DELTA_STEER_MAX,
    STEER_MAX,
    apply_action,
    bicycle_derivatives,
    bicycle_step,
)


def _rk4(state, a_x, delta, h):
    k1 = bicycle_derivatives(state, a_x, delta)
    k2 = bicycle_derivatives(tuple(x + h / 2 * k for x, k in zip(state, k1)), a_x, delta)
    k3 = bicycle_derivatives(tuple(x + h / 2 * k for x, k in zip(state, k2)), a_x, delta)
    k4 = bicycle_derivatives(tuple(x + h * k for x, k in zip(state, k3)), a_x, delta)
    return tuple(x + h / 6 * (p + 2 * q + 2 * r + t) for x, p, q, r, t in zip(state, k1, k2, k3, k4))


def _integrate(u0, a_x, delta, horizon, dt):
    disc = (0.0, 0.0, 0.0, u0, 0.0, 0.0)
    cont = disc
    n_fine = 100
    for _ in range(round(horizon / dt)):
        disc = bicycle_step(disc, a_x, delta, dt)
        for _ in range(n_fine):
            cont = _rk4(cont, a_x, delta, dt / n_fine)
    return disc, cont


@pytest.mark.parametrize("u0,a_x,delta", [(10.0, 0.3, 0.03), (15.0, -0.5, 0.05), (5.0, 0.0, -0.065)])
def test_discrete_model_matches_fine_integration(u0, a_x, delta):
    disc, cont = _integrate(u0, a_x, delta, 2.0, 0.1)
    # speeds and yaw rate (the semi-implicit part) agree closely
    assert disc[3] == pytest.approx(cont[3], rel=1e-9)
    assert disc[4] == pytest.approx(cont[4], rel=0.03, abs=2e-3)
    assert disc[5] == pytest.approx(cont[5], rel=0.03)
    # the pose is first-order accurate: small error that shrinks with dt
    err = math.hypot(disc[0] - cont[0], disc[1] - cont[1])
    assert err < 0.1 * math.hypot(cont[0], cont[1])
    fine, cont_fine = _integrate(u0, a_x, delta, 2.0, 0.01)
    err_fine = math.hypot(fine[0] - cont_fine[0], fine[1] - cont_fine[1])
    assert err_fine < err / 5
    assert abs(fine[2] - cont_fine[2]) < abs(disc[2] - cont[2]) / 5 + 1e-9


def test_stable_at_zero_speed_and_no_reversing():
    state = (0.0, 0.0, 0.0, 0.0, 0.5, 0.3)
    for _ in range(500):
        state = bicycle_step(state, AX_MIN, STEER_MAX, 0.1)
        assert all(math.isfinite(s) for s in state)
        assert state[3] == 0.0  # braking at standstill does not reverse
    # the lateral and yaw motion dies out at standstill (no oscillation, no blow-up)
    assert abs(state[4]) < 1e-6 and abs(state[5]) < 1e-6
    # the car does not move backwards (only the initial lateral slide shifts x by < 1 mm)
    assert state[0] > -1e-3
    # starting from rest it accelerates forward
    state = bicycle_step(state, AX_MAX, 0.0, 0.1)
    assert state[3] == pytest.approx(0.1 * AX_MAX)


def test_slow_speeds_stay_bounded():
    state = (0.0, 0.0, 0.0, 0.05, 0.0, 0.0)
    for _ in range(300):
        state = bicycle_step(state, 0.0, STEER_MAX, 0.1)
        assert abs(state[4]) < 1.0 and abs(state[5]) < 1.0


def test_action_increments_and_clipping():
    assert apply_action(1.0, -1.0, 0.0, 0.0) == pytest.approx((DELTA_AX_MAX, -DELTA_STEER_MAX))
    assert apply_action(0.5, 0.5, 0.1, 0.01) == pytest.approx((0.1 + 0.125, 0.01 + 0.00325))
    # out-of-range actions are clipped to [-1, 1] first
    assert apply_action(7.0, -3.0, 0.0, 0.0) == pytest.approx((0.25, -0.0065))
    # actuator states are clipped to the table's ranges
    assert apply_action(1.0, 1.0, 0.7, 0.064) == pytest.approx((AX_MAX, STEER_MAX))
    assert apply_action(-1.0, -1.0, -1.4, -0.064) == pytest.approx((AX_MIN, -STEER_MAX))
    assert (AX_MIN, AX_MAX, STEER_MAX) == (-1.5, 0.8, 0.065)

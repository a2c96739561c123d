"""Ego vehicle: 3-DOF dynamic bicycle model and incremental actuators (pure functions).

State ``(x, y, phi, u, v, w)``: position [m], heading [rad, counter-clockwise], longitudinal
and lateral speed in the body frame [m/s], yaw rate [rad/s]. The discrete model is the
semi-implicit scheme of GOPS's ``veh3dof`` (stable down to ``u = 0``); the speed is floored
at 0 (no reversing). Plain Python floats: for one vehicle this is several times faster than
numpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

#: Actuator limits and increments of the paper's table.
DELTA_AX_MAX = 0.25  # [m/s^2] per step
DELTA_STEER_MAX = 0.0065  # [rad] per step
AX_MIN, AX_MAX = -1.5, 0.8  # [m/s^2]
STEER_MAX = 0.065  # [rad]


@dataclass(frozen=True)
class BicycleParams:
    """GOPS ``veh3dof`` defaults: mass, yaw inertia, axle distances, cornering stiffnesses."""

    m: float = 1412.0  # [kg]
    Iz: float = 1536.7  # [kg m^2]
    lf: float = 1.06  # [m]
    lr: float = 1.85  # [m]
    kf: float = -128915.5  # [N/rad]
    kr: float = -85943.6  # [N/rad]


DEFAULT_PARAMS = BicycleParams()

State = tuple  # (x, y, phi, u, v, w)


def apply_action(action0: float, action1: float, a_x: float, delta: float) -> tuple[float, float]:
    """Map a policy action in [-1, 1]^2 to the new actuator states (a_x, delta).

    The action is clipped to [-1, 1], scaled to the increments ``Delta a_x`` in
    [-0.25, 0.25] m/s^2 and ``Delta delta`` in [-0.0065, 0.0065] rad, added to the
    current actuator states, which are then clipped to a_x in [-1.5, 0.8] m/s^2 and
    delta in [-0.065, 0.065] rad.
    """
    action0 = -1.0 if action0 < -1.0 else (1.0 if action0 > 1.0 else action0)
    action1 = -1.0 if action1 < -1.0 else (1.0 if action1 > 1.0 else action1)
    a_new = a_x + DELTA_AX_MAX * action0
    d_new = delta + DELTA_STEER_MAX * action1
    a_new = AX_MIN if a_new < AX_MIN else (AX_MAX if a_new > AX_MAX else a_new)
    d_new = -STEER_MAX if d_new < -STEER_MAX else (STEER_MAX if d_new > STEER_MAX else d_new)
    return a_new, d_new


def bicycle_step(
    state: State, a_x: float, delta: float, dt: float, p: BicycleParams = DEFAULT_PARAMS
) -> State:
    """One semi-implicit step of the dynamic bicycle model (GOPS ``veh3dof``).

    ::

        x'   = x + dt (u cos phi - v sin phi)
        y'   = y + dt (u sin phi + v cos phi)
        phi' = phi + dt w
        u'   = max(u + dt a_x, 0)
        v'   = (m v u + dt (lf kf - lr kr) w - dt kf delta u - dt m u^2 w) / (m u - dt (kf + kr))
        w'   = (Iz w u + dt (lf kf - lr kr) v - dt lf kf delta u) / (Iz u - dt (lf^2 kf + lr^2 kr))
    """
    x, y, phi, u, v, w = state
    c, s = math.cos(phi), math.sin(phi)
    m, Iz, lf, lr, kf, kr = p.m, p.Iz, p.lf, p.lr, p.kf, p.kr
    x_n = x + dt * (u * c - v * s)
    y_n = y + dt * (u * s + v * c)
    phi_n = phi + dt * w
    u_n = u + dt * a_x
    if u_n < 0.0:
        u_n = 0.0
    lk = lf * kf - lr * kr
    v_n = (m * v * u + dt * lk * w - dt * kf * delta * u - dt * m * u * u * w) / (m * u - dt * (kf + kr))
    w_n = (Iz * w * u + dt * lk * v - dt * lf * kf * delta * u) / (
        Iz * u - dt * (lf * lf * kf + lr * lr * kr)
    )
    return (x_n, y_n, phi_n, u_n, v_n, w_n)


def bicycle_derivatives(state: State, a_x: float, delta: float, p: BicycleParams = DEFAULT_PARAMS) -> State:
    """Continuous-time dynamic bicycle model with linear tyres (valid for u > 0).

    Slip angles ``alpha_f = (v + lf w) / u - delta``, ``alpha_r = (v - lr w) / u``,
    lateral forces ``F = k alpha``:
    ``m (v_dot + u w) = F_f + F_r``, ``Iz w_dot = lf F_f - lr F_r``, ``u_dot = a_x``.
    Used by the tests as the reference the discrete model must approximate.
    """
    x, y, phi, u, v, w = state
    alpha_f = (v + p.lf * w) / u - delta
    alpha_r = (v - p.lr * w) / u
    f_f, f_r = p.kf * alpha_f, p.kr * alpha_r
    return (
        u * math.cos(phi) - v * math.sin(phi),
        u * math.sin(phi) + v * math.cos(phi),
        w,
        a_x,
        (f_f + f_r) / p.m - u * w,
        (p.lf * f_f - p.lr * f_r) / p.Iz,
    )

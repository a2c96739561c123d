"""Lagrange-multiplier update rules for the Lagrangian safe-RL baseline (DSACLag).

Both rules see one number per update, the measured constraint value ``J_c`` (the mean
episode cost of the episodes finished since the last update), and move the multiplier
``lambda_L >= 0`` against the violation ``J_c - cost_limit``:

* :class:`LagrangeMultiplier`, plain dual (gradient) ascent as in OmniSafe's and
  FSRL's ``SACLag``:  ``lambda <- max(0, lambda + lr * (J_c - d))``;
* :class:`PIDLagrangian`, the PID controller of Stooke, Achiam & Abbeel (ICML 2020),
  also offered by OmniSafe (``CPPOPID``) and FSRL: an integral term that is exactly
  the dual ascent above, plus a proportional and a derivative term on smoothed
  costs, which damp the oscillations of the plain rule.

Both are plain Python objects with ``state_dict`` / ``load_state_dict`` so that the
algorithm saves them with the model.
"""

from __future__ import annotations

import math
from typing import Any


def _check_finite(name: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return value


class _Multiplier:
    """What both rules share: the threshold, the projection onto [0, max_value], saving."""

    def __init__(self, cost_limit: float, init: float, max_value: float | None) -> None:
        self.cost_limit = _check_finite("cost_limit", cost_limit)
        if not (math.isfinite(init) and init >= 0):
            raise ValueError(f"initial Lagrange multiplier must be finite and >= 0, got {init!r}")
        if max_value is not None and not float(max_value) > 0:
            raise ValueError(f"lagrangian max_value must be > 0 or None, got {max_value!r}")
        self.max_value = None if max_value is None else float(max_value)
        self.value = self._project(float(init))

    def _project(self, value: float) -> float:
        value = max(0.0, value)
        return value if self.max_value is None else min(value, self.max_value)

    def state_dict(self) -> dict[str, Any]:
        return dict(vars(self))

    def load_state_dict(self, state: dict[str, Any]) -> None:
        vars(self).update(state)


class LagrangeMultiplier(_Multiplier):
    """Projected dual ascent ``lambda <- max(0, lambda + lr (J_c - cost_limit))``.

    :param cost_limit: the constraint threshold ``d`` on the mean episode cost.
    :param lr: step size of the ascent.
    :param init: initial multiplier (>= 0).
    :param max_value: optional upper bound on the multiplier (``None``: unbounded).
    """

    def __init__(self, cost_limit: float, lr: float = 0.01, init: float = 0.0, max_value: float | None = None):
        super().__init__(cost_limit, init, max_value)
        if not (math.isfinite(lr) and lr > 0):
            raise ValueError(f"lagrangian lr must be finite and > 0, got {lr!r}")
        self.lr = float(lr)

    def update(self, episode_cost: float) -> float:
        """One ascent step on the measured mean episode cost; returns the new multiplier."""
        violation = _check_finite("episode cost", episode_cost) - self.cost_limit
        self.value = self._project(self.value + self.lr * violation)
        return self.value


class PIDLagrangian(_Multiplier):
    """PID-controlled multiplier (Stooke et al. 2020, Algorithm 2).

    ``I <- max(0, I + ki e)``, ``P = kp * EMA(e)``, ``D = kd * max(0, EMA(J_c) - EMA_prev(J_c))``,
    ``lambda = max(0, P + I + D)`` with ``e = J_c - cost_limit``. With ``kp = kd = 0`` it
    is exactly :class:`LagrangeMultiplier` with ``lr = ki``.

    :param kp, ki, kd: the controller gains.
    :param ema_alpha: smoothing of the proportional and derivative inputs
        (``EMA <- (1 - a) EMA + a x``; 1 disables smoothing).
    """

    def __init__(
        self,
        cost_limit: float,
        kp: float = 0.05,
        ki: float = 0.01,
        kd: float = 0.01,
        init: float = 0.0,
        ema_alpha: float = 0.5,
        max_value: float | None = None,
    ):
        super().__init__(cost_limit, init, max_value)
        for name, gain in (("kp", kp), ("ki", ki), ("kd", kd)):
            if not (math.isfinite(gain) and gain >= 0):
                raise ValueError(f"PID gain {name} must be finite and >= 0, got {gain!r}")
        if not 0.0 < ema_alpha <= 1.0:
            raise ValueError(f"ema_alpha must be in (0, 1], got {ema_alpha!r}")
        self.kp, self.ki, self.kd, self.ema_alpha = float(kp), float(ki), float(kd), float(ema_alpha)
        self.integral = self.value
        self.error_ema: float | None = None
        self.cost_ema: float | None = None

    def update(self, episode_cost: float) -> float:
        cost = _check_finite("episode cost", episode_cost)
        error = cost - self.cost_limit
        self.integral = max(0.0, self.integral + self.ki * error)
        a = self.ema_alpha
        self.error_ema = error if self.error_ema is None else (1 - a) * self.error_ema + a * error
        previous_cost_ema = cost if self.cost_ema is None else self.cost_ema
        self.cost_ema = cost if self.cost_ema is None else (1 - a) * self.cost_ema + a * cost
        derivative = max(0.0, self.cost_ema - previous_cost_ema)
        self.value = self._project(self.kp * self.error_ema + self.integral + self.kd * derivative)
        return self.value

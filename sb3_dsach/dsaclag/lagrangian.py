"""Lagrange-multiplier update rules for the Lagrangian safe-RL baseline (DSACLag).

Both rules see one number per update, the measured constraint value ``J_c`` (a mean
episode cost: DSACLag's ``lagrangian_window`` says of which episodes), and move the multiplier
``lambda_L >= 0`` against the violation ``J_c - cost_limit``:

* :class:`LagrangeMultiplier`, dual (gradient) ascent as in FSRL's ``SACLag``:
  ``lambda <- max(0, lambda + lr * (J_c - d))``; or, with ``optimizer="adam"``, OmniSafe's
  ``SACLag`` rule: Adam steps on the loss ``-lambda * (J_c - d)`` (:func:`adam_step`), whose
  steps are about ``lr`` in size whatever the size of the violation, as large down as up;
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


LAGRANGIAN_OPTIMIZERS = ("sgd", "adam")


def adam_step(
    grad: float, m: float, v: float, t: int, lr: float, betas: tuple[float, float] = (0.9, 0.999), eps: float = 1e-8
) -> tuple[float, float, float]:
    """One step of Adam (Kingma & Ba 2015; ``torch.optim.Adam``'s defaults) on a scalar: the
    gradient ``grad`` at step ``t >= 1`` and the moments ``m``, ``v`` before it; returns the
    change of the parameter and the new moments ``(delta, m, v)``."""
    b1, b2 = betas
    m = b1 * m + (1.0 - b1) * grad
    v = b2 * v + (1.0 - b2) * grad * grad
    m_hat, v_hat = m / (1.0 - b1**t), v / (1.0 - b2**t)
    return -lr * m_hat / (math.sqrt(v_hat) + eps), m, v


class LagrangeMultiplier(_Multiplier):
    """Projected dual ascent on ``J_c - cost_limit``.

    ``optimizer="sgd"``: ``lambda <- lambda + lr (J_c - cost_limit)``, a step in proportion to
    the violation (FSRL). ``optimizer="adam"``: an Adam step (:func:`adam_step`) on the loss
    ``-lambda (J_c - cost_limit)``, whose gradient is ``-(J_c - cost_limit)``, as OmniSafe's
    ``Lagrange`` does with ``lambda_optimizer="Adam"``. Either way then projected onto
    ``[0, max_value]``.

    :param cost_limit: the constraint threshold ``d`` on the mean episode cost.
    :param lr: step size of the ascent.
    :param init: initial multiplier (>= 0).
    :param max_value: optional upper bound on the multiplier (``None``: unbounded).
    :param optimizer: ``"sgd"`` or ``"adam"``.
    """

    # class defaults: a multiplier pickled before the ``optimizer`` option existed loads as "sgd"
    optimizer, steps, m, v = "sgd", 0, 0.0, 0.0

    def __init__(
        self,
        cost_limit: float,
        lr: float = 0.01,
        init: float = 0.0,
        max_value: float | None = None,
        optimizer: str = "sgd",
    ):
        super().__init__(cost_limit, init, max_value)
        if not (math.isfinite(lr) and lr > 0):
            raise ValueError(f"lagrangian lr must be finite and > 0, got {lr!r}")
        if optimizer not in LAGRANGIAN_OPTIMIZERS:
            raise ValueError(f"lagrangian optimizer must be one of {LAGRANGIAN_OPTIMIZERS}, got {optimizer!r}")
        self.lr = float(lr)
        self.optimizer = optimizer
        self.steps, self.m, self.v = 0, 0.0, 0.0  # Adam's step count and moments

    def update(self, episode_cost: float) -> float:
        """One ascent step on the measured mean episode cost; returns the new multiplier."""
        violation = _check_finite("episode cost", episode_cost) - self.cost_limit
        if self.optimizer == "adam":
            self.steps += 1
            delta, self.m, self.v = adam_step(-violation, self.m, self.v, self.steps, self.lr)
        else:
            delta = self.lr * violation
        self.value = self._project(self.value + delta)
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

"""A gymnasium wrapper that keeps the last values of one ``info["cost_terms"]`` entry.

Used by ``crash_partners.py`` (the ``c_safe_gap`` of the 2.9 s before a crash) and
``safe_gap_paid.py`` (every step's ``c_safe_gap``)::

    env = CostTermTrace(make_env("multilane-v0", config), "c_safe_gap", window=30)
    ...  # rollout_episode(env, ...)
    env.values  # the term after each step, oldest first (at most ``window`` of them)
"""

from __future__ import annotations

from collections import deque
from typing import Any

import gymnasium as gym


class CostTermTrace(gym.Wrapper):
    """Appends ``info["cost_terms"][term]`` to :attr:`values` after every step.

    :param env: a multilane-v0 env (its step info has ``cost_terms``)
    :param term: the cost term's name, e.g. ``"c_safe_gap"``
    :param window: keep only the last this many values (``None``: all of them)
    """

    def __init__(self, env: gym.Env, term: str, window: int | None = None):
        super().__init__(env)
        if window is not None and window < 1:
            raise ValueError(f"window must be >= 1 or None, got {window!r}")
        self.term = term
        self.values: deque[float] = deque(maxlen=window)

    def step(self, action: Any):
        out = self.env.step(action)
        terms = out[4].get("cost_terms", {})
        if self.term not in terms:
            raise KeyError(f"info['cost_terms'] has no {self.term!r} (terms: {sorted(terms)})")
        self.values.append(float(terms[self.term]))
        return out

"""TEMPORARY loop reference (replaced by the batched implementation)."""

from __future__ import annotations

import numpy as np


class BatchedTraffic:
    def __init__(self, scenes):
        self.scenes = list(scenes)
        self.n_scenes = len(self.scenes)

    def replace(self, k, traffic):
        self.scenes[k] = traffic

    def step(self, x, y, v_along, u, length, v_des):
        for k, tr in enumerate(self.scenes):
            tr.set_ego(float(y[k]), float(u[k]))
            tr.step((float(x[k]), float(y[k]), float(v_along[k]), float(length[k]), float(v_des[k])))

    def vehicles_near(self, ego_x, radius):
        parts = []
        for k, tr in enumerate(self.scenes):
            xk = float(ego_x[k])
            arrs = tr.vehicles((xk - radius, xk + radius), kinds_for_ego_x=xk)
            parts.append((np.full(arrs[0].size, k, dtype=np.int64), *arrs))
        return tuple(np.concatenate([p[i] for p in parts]) for i in range(9))

    def n_vehicles(self):
        return np.array([tr.n_vehicles for tr in self.scenes])

    def crossings(self):
        return np.array([tr.crossings for tr in self.scenes])

    def scene(self, k):
        return self.scenes[k]

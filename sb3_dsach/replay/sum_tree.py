"""A vectorised sum tree: O(log n) batched priority updates and proportional sampling.

The tree is a flat float64 array of ``2 * size`` nodes (``size`` = capacity rounded up
to a power of two); node ``i`` has children ``2i`` and ``2i+1`` and the leaves are
``tree[size:size + capacity]``. Every operation works on a whole batch of indices
with one numpy operation per tree level, so a batch of ``k`` updates or samples
costs ``O(k log n)`` and never scans the leaves.
"""

from __future__ import annotations

import numpy as np


class SumTree:
    """Sums of non-negative leaf values over a complete binary tree.

    :param capacity: number of leaves (transitions) the tree holds.
    """

    def __init__(self, capacity: int) -> None:
        if int(capacity) != capacity or capacity < 1:
            raise ValueError(f"SumTree capacity must be a positive integer, got {capacity!r}")
        self.capacity = int(capacity)
        self.size = 1 << (self.capacity - 1).bit_length()
        self.depth = self.size.bit_length() - 1
        self.tree = np.zeros(2 * self.size, dtype=np.float64)

    @property
    def total(self) -> float:
        """Sum of all leaves."""
        return float(self.tree[1])

    def __getitem__(self, indices: np.ndarray) -> np.ndarray:
        return self.tree[self.size + np.asarray(indices, dtype=np.int64)]

    def update(self, indices: np.ndarray, values: np.ndarray) -> None:
        """Set ``leaf[indices] = values`` and refresh the sums above them.

        Duplicate indices take the last value given for them.
        """
        indices = np.asarray(indices, dtype=np.int64).reshape(-1)
        values = np.asarray(values, dtype=np.float64).reshape(-1)
        if indices.shape != values.shape:
            raise ValueError(f"{indices.size} indices but {values.size} values")
        if indices.size == 0:
            return
        if indices.min() < 0 or indices.max() >= self.capacity:
            raise IndexError(f"SumTree index out of range [0, {self.capacity}): {indices.min()}..{indices.max()}")
        if not np.all(np.isfinite(values)) or values.min() < 0:
            raise ValueError(f"SumTree values must be finite and >= 0, got min {values.min()!r}")
        nodes = self.size + indices
        self.tree[nodes] = values  # numpy keeps the last write for duplicate indices
        for _ in range(self.depth):  # duplicates recompute the same parent: no np.unique needed
            nodes >>= 1
            self.tree[nodes] = self.tree[2 * nodes] + self.tree[2 * nodes + 1]

    def find(self, prefix_sums: np.ndarray) -> np.ndarray:
        """Leaf index ``i`` with ``cumsum[i-1] <= s < cumsum[i]`` for each ``s`` in ``prefix_sums``.

        Values are clipped into ``[0, total)`` and the descent never ends on a
        zero-valued leaf while the total is positive.
        """
        if self.total <= 0.0:
            raise ValueError("cannot sample from a SumTree whose total is 0")
        s = np.clip(np.asarray(prefix_sums, dtype=np.float64).reshape(-1), 0.0, np.nextafter(self.total, 0.0))
        nodes = np.ones(s.shape, dtype=np.int64)
        tree = self.tree
        for _ in range(self.depth):
            left = 2 * nodes
            left_sum = tree[left]
            # go right past the left sum, but never into a zero-sum subtree (float round-off)
            go_right = ((s >= left_sum) & (tree[left + 1] > 0.0)) | (left_sum <= 0.0)
            s = s - left_sum * go_right
            nodes = left + go_right
        return nodes - self.size

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """Draw ``n`` leaf indices with probability proportional to their values (stratified)."""
        bounds = np.linspace(0.0, self.total, n + 1)
        return self.find(rng.uniform(bounds[:-1], bounds[1:]))

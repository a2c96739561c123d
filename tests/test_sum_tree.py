import numpy as np
import pytest

from sb3_dsach.replay.sum_tree import SumTree


def test_total_and_internal_sums_match_leaves():
    rng = np.random.default_rng(0)
    tree = SumTree(37)
    values = rng.uniform(0, 3, 37)
    tree.update(np.arange(37), values)
    assert tree.total == pytest.approx(values.sum())
    # every internal node is the sum of its children
    internal = np.arange(1, tree.size)
    np.testing.assert_allclose(tree.tree[internal], tree.tree[2 * internal] + tree.tree[2 * internal + 1])
    # partial updates, with a duplicate index (last value wins)
    tree.update(np.array([3, 10, 3]), np.array([5.0, 0.0, 7.0]))
    values[3], values[10] = 7.0, 0.0
    assert tree.total == pytest.approx(values.sum())
    np.testing.assert_allclose(tree[np.arange(37)], values)


def test_find_matches_cumulative_sum_search():
    rng = np.random.default_rng(1)
    values = rng.uniform(0, 1, 100) * (rng.uniform(size=100) > 0.3)  # some zero leaves
    tree = SumTree(100)
    tree.update(np.arange(100), values)
    s = rng.uniform(0, values.sum(), 1000)
    expected = np.searchsorted(np.cumsum(values), s, side="right")
    np.testing.assert_array_equal(tree.find(s), expected)
    assert np.all(values[tree.find(s)] > 0)


def test_sampling_is_proportional_to_values():
    rng = np.random.default_rng(2)
    tree = SumTree(4)
    tree.update(np.arange(4), np.array([1.0, 0.0, 3.0, 6.0]))
    counts = np.bincount(tree.sample(20_000, rng), minlength=4) / 20_000
    np.testing.assert_allclose(counts, [0.1, 0.0, 0.3, 0.6], atol=0.01)


def test_zero_total_and_bad_values_raise():
    tree = SumTree(8)
    with pytest.raises(ValueError, match="total is 0"):
        tree.sample(4, np.random.default_rng(0))
    with pytest.raises(ValueError, match=">= 0"):
        tree.update(np.array([0]), np.array([-1.0]))
    with pytest.raises(ValueError, match="finite"):
        tree.update(np.array([0]), np.array([np.nan]))
    with pytest.raises(IndexError, match="out of range"):
        tree.update(np.array([8]), np.array([1.0]))
    with pytest.raises(ValueError, match="capacity"):
        SumTree(0)


def test_update_cost_is_logarithmic_not_linear():
    """A batch update touches O(k log n) nodes: a 1e6-leaf tree is not much slower than 1e3."""
    import time

    rng = np.random.default_rng(3)

    def time_updates(capacity):
        tree = SumTree(capacity)
        idx = rng.integers(0, capacity, (200, 256))
        start = time.perf_counter()
        for row in idx:
            tree.update(row, rng.uniform(size=256))
            tree.find(rng.uniform(0, tree.total, 256))
        return time.perf_counter() - start

    small, large = time_updates(1_000), time_updates(1_000_000)
    # log2 ratio is 2x; an O(n) scan would be ~1000x
    assert large < 8 * small

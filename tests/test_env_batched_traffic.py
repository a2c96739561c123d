"""BatchedTraffic: N multilane-v0 scenes stepped in one numpy pass equal N single Traffic objects."""

import copy
import math

import gymnasium as gym
import numpy as np
import pytest

import sb3_dsach  # noqa: F401  (registers multilane-v0)
from sb3_dsach.envs.batched_traffic import BatchedTraffic


def _record(cfg, seeds, n_steps):
    """Drive one real env per seed (small random actions); record each step's ego inputs to its
    Traffic (x, y, v_along, u, length, v_des) and the Traffic of every episode reset."""
    envs = [gym.make("multilane-v0", config=cfg).unwrapped for _ in seeds]
    for env, s in zip(envs, seeds):
        env.reset(seed=s)
    inits = [copy.deepcopy(env.traffic) for env in envs]
    rng = np.random.default_rng(0)
    egos = np.zeros((n_steps, len(envs), 6))
    resets = {}
    for t in range(n_steps):
        for k, env in enumerate(envs):
            _, _, term, trunc, _ = env.step(rng.normal(0.0, 1.0, 2) * np.array([0.15, 0.02]))
            x, y, phi, u, v, _ = env.state
            egos[t, k] = (x, y, u * math.cos(phi) - v * math.sin(phi), u, env._ego_length, env.v_ref)
            if term or trunc:
                env.reset()
                resets.setdefault(t, []).append((k, copy.deepcopy(env.traffic)))
    return inits, egos, resets, envs[0]._radius


def _assert_same_scene(mine, ref, ctx):
    assert np.array_equal(mine.main, ref.main), ctx
    assert np.array_equal(mine.lane, ref.lane), ctx
    assert np.array_equal(mine.cross, ref.cross), ctx
    assert np.array_equal(mine.cross_j, ref.cross_j), ctx
    assert np.array_equal(mine.cross_lane, ref.cross_lane), ctx
    assert np.array_equal(mine.active, ref.active), ctx
    assert np.array_equal(mine.next_arrival, ref.next_arrival), ctx
    assert mine._next == ref._next, ctx
    assert (mine.time, mine.steps, mine.crossings) == (ref.time, ref.steps, ref.crossings), ctx


DENSE_JUNCTIONS = {"junctions": 2, "traffic_density_scale": 1.5, "route_length": 1000.0}


@pytest.mark.parametrize(
    "cfg,seeds,backend",
    [
        ({}, [0, 1, 2, 3, 4, 5], "numba"),
        (DENSE_JUNCTIONS, [10, 11, 12, 13, 14, 15], "numba"),
        (DENSE_JUNCTIONS, [10, 11, 12, 13, 14, 15], "numpy"),  # the reference backend
    ],
)
def test_batched_traffic_equals_single_scenes(cfg, seeds, backend):
    n_steps = 600
    inits, egos, resets, radius = _record(cfg, seeds, n_steps)
    assert resets  # some scenes start a new episode mid-run (scenes at different step phases)
    ref = [copy.deepcopy(tr) for tr in inits]
    bt = BatchedTraffic([copy.deepcopy(tr) for tr in inits], backend=backend)
    assert bt.n_scenes == len(seeds)
    seen_crossing = seen_obstacle = seen_hold = seen_activation = 0
    for t in range(n_steps):
        e = egos[t]
        for k, tr in enumerate(ref):
            was_active = tr.active.copy()
            tr.set_ego(e[k, 1], e[k, 3])
            tr.step((e[k, 0], e[k, 1], e[k, 2], e[k, 4], e[k, 5]))
            seen_activation += int(np.count_nonzero(tr.active & ~was_active))
        bt.step(e[:, 0], e[:, 1], e[:, 2], e[:, 3], e[:, 4], e[:, 5])
        scene, *arrays = bt.vehicles_near(e[:, 0], radius)
        assert scene.dtype == np.int64 and np.all(np.diff(scene) >= 0)
        if t % 10 == 0:  # the compiled query: the same vehicles, headings and speeds to the last bit or so
            scene_c, *arrays_c = bt.vehicles_near_compiled(e[:, 0], radius)
            np.testing.assert_array_equal(scene_c, scene)
            for i, (a, b) in enumerate(zip(arrays_c, arrays)):
                assert a.dtype == b.dtype, (t, i)
                np.testing.assert_allclose(a, b, rtol=1e-15, atol=1e-15, err_msg=f"step {t} array {i}")
        n_veh, crossings = bt.n_vehicles(), bt.crossings()
        for k, tr in enumerate(ref):
            x = e[k, 0]
            expected = tr.vehicles((x - radius, x + radius), kinds_for_ego_x=x)
            mine = scene == k
            for i, (a, b) in enumerate(zip(arrays, expected)):
                assert a[mine].dtype == b.dtype, (t, k, i)
                np.testing.assert_array_equal(a[mine], b, err_msg=f"step {t} scene {k} array {i}")
            assert n_veh[k] == tr.n_vehicles, (t, k)
            assert crossings[k] == tr.crossings, (t, k)
            seen_crossing += tr.n_cross
            seen_hold += int(np.isfinite(tr.cross[12]).sum())
            seen_obstacle += tr._obstacles[0].size > 0
        if t % 25 == 0:
            for k, tr in enumerate(ref):
                _assert_same_scene(bt.scene(k), tr, (t, k))
        for k, tr in resets.get(t, []):
            ref[k] = copy.deepcopy(tr)
            bt.replace(k, copy.deepcopy(tr))
    # the run exercised crossing traffic, obstacles in the main lanes, holds and junctions
    # entering the window mid-episode
    assert seen_crossing > 0 and seen_obstacle > 0 and seen_hold > 0 and seen_activation > 0
    assert len({int(tr.steps) % 10 for tr in ref}) > 1  # scenes ended at different phases


def test_batched_traffic_exact_sort_path(monkeypatch):
    """The fallback main-road sort (complex key, used when float keys tie) gives the same traffic."""
    monkeypatch.setattr(BatchedTraffic, "exact_sort_only", True)
    inits, egos, resets, radius = _record({}, [7, 8, 9], 200)
    ref = [copy.deepcopy(tr) for tr in inits]
    bt = BatchedTraffic([copy.deepcopy(tr) for tr in inits], backend="numpy")
    for t in range(200):
        e = egos[t]
        for k, tr in enumerate(ref):
            tr.set_ego(e[k, 1], e[k, 3])
            tr.step((e[k, 0], e[k, 1], e[k, 2], e[k, 4], e[k, 5]))
        bt.step(e[:, 0], e[:, 1], e[:, 2], e[:, 3], e[:, 4], e[:, 5])
        for k, tr in resets.get(t, []):
            ref[k] = copy.deepcopy(tr)
            bt.replace(k, copy.deepcopy(tr))
    for k, tr in enumerate(ref):
        _assert_same_scene(bt.scene(k), tr, k)


def test_unknown_backend_is_a_one_line_error():
    inits, _, _, _ = _record({}, [0], 1)
    with pytest.raises(ValueError, match="backend must be one of .*got 'cuda'"):
        BatchedTraffic(inits, backend="cuda")

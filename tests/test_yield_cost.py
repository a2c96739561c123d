"""The optional junction cost ``c_yield`` (cost_weights ``rho_yd`` > 0): the driver's rule 4 as a cost."""

from __future__ import annotations

import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import sb3_dsach  # noqa: F401  (registers multilane-v0)
from sb3_dsach.envs.conflicts import passage_clashes, yield_charge, yield_clash, yield_need
from sb3_dsach.envs.scripted import make_scripted_driver


def _occupancy(c_in, c_out, x_lo, x_hi):
    return {k: np.array(v, dtype=float) for k, v in (("c_in", c_in), ("c_out", c_out), ("x_lo", x_lo), ("x_hi", x_hi))}


def test_yield_need_is_the_stopping_deceleration_when_the_passages_overlap():
    # the ego (front at 30 m, rear at 25.2 m) drives at 8 m/s = v_ref: it covers [50, 55] from 2.5 s to 3.725 s
    occ = _occupancy([1.0], [2.0], [50.0], [55.0])
    need = yield_need(occ, 18.0, 30.0, 25.2, 8.0, 8.0, 0.8, 0.4, time_margin=1.0, stop_margin=2.0)
    assert need == pytest.approx(64.0 / (2.0 * 16.0))
    # the vehicle has left 1 s before the ego comes (2.0 + 1 margin > 2.5 still overlaps; 1.4 does not)
    assert yield_need(_occupancy([0.5], [1.4], [50.0], [55.0]), 18.0, 30.0, 25.2, 8.0, 8.0, 0.8, 0.4) == 0.0
    # it comes more than the margin after the ego has left
    assert yield_need(_occupancy([4.8], [6.0], [50.0], [55.0]), 18.0, 30.0, 25.2, 8.0, 8.0, 0.8, 0.4) == 0.0
    # a vehicle that will wait inside the path (c_out inf) overlaps any later passage
    assert yield_need(_occupancy([3.0], [math.inf], [50.0], [55.0]), 18.0, 30.0, 25.2, 8.0, 8.0, 0.8, 0.4) > 0.0
    # standing before the area, committed (within the stop margin or inside), no vehicle: no need
    assert yield_need(occ, 18.0, 30.0, 25.2, 0.2, 8.0, 0.8, 0.4) == 0.0
    assert yield_need(occ, 1.5, 30.0, 25.2, 8.0, 8.0, 0.8, 0.4) == 0.0
    assert yield_need(occ, -3.0, 30.0, 25.2, 8.0, 8.0, 0.8, 0.4) == 0.0
    assert yield_need(_occupancy([], [], [], []), 18.0, 30.0, 25.2, 8.0, 8.0, 0.8, 0.4) == 0.0


def _drive(config, seed, steps=400):
    """The scripted driver's episode: per step the cost, its terms, the state."""
    env = gym.make("multilane-v0", config=config)
    driver = make_scripted_driver("idm", env)
    obs, _ = env.reset(seed=seed)
    rows = []
    for _ in range(steps):
        obs, _, terminated, truncated, info = env.step(driver(obs))
        rows.append((info["cost"], dict(info["cost_terms"]), np.array(env.unwrapped.state)))
        if terminated or truncated:
            break
    return rows


def test_c_yield_is_charged_where_the_driver_yields_and_changes_nothing_else():
    seed = 11_000_008  # a validation scenario where the driver yields to a crossing vehicle
    off = _drive({"reference_redraw_rate": 0.0}, seed)
    on = _drive({"reference_redraw_rate": 0.0, "cost_weights": {"rho_yd": 30.0}}, seed)
    assert len(on) == len(off)
    c_yield = np.array([terms["c_yield"] for _, terms, _ in on])
    assert np.all(c_yield >= 0.0) and np.all(c_yield <= 30.0) and c_yield.max() > 10.0
    assert all(terms["c_yield"] == 0.0 for _, terms, _ in off)
    for (cost_on, terms_on, s_on), (cost_off, terms_off, s_off) in zip(on, off):
        np.testing.assert_array_equal(s_on, s_off)  # the cost does not change the scene
        assert cost_on == pytest.approx(cost_off + terms_on["c_yield"])
        assert {k: v for k, v in terms_on.items() if k != "c_yield"} == {k: v for k, v in terms_off.items() if k != "c_yield"}


def test_bad_values_and_the_batched_env_refuse_with_one_line():
    from sb3_dsach.envs.vec_env import MultiLaneVecEnv
    from sb3_dsach.workflow.training import TrainingSetup, resolve_vec_env

    with pytest.raises(ValueError, match=r"'b_yd'\] = 1.5 must be below b_ego = 1.5 when rho_yd > 0"):
        gym.make("multilane-v0", config={"cost_weights": {"rho_yd": 1.0, "b_yd": 1.5}})
    with pytest.raises(ValueError, match=r"'rho_yd'\] must be >= 0, got -1"):
        gym.make("multilane-v0", config={"cost_weights": {"rho_yd": -1.0}})
    with pytest.raises(ValueError, match=r"'s_yd'\] must be >= 0, got -2"):
        gym.make("multilane-v0", config={"cost_weights": {"rho_yd": 1.0, "s_yd": -2.0}})
    gym.make("multilane-v0", config={"cost_weights": {"rho_yd": 1.0, "b_yd": 1.5, "s_yd": 2.0}})  # b_ego unused
    with pytest.raises(ValueError, match=r"'rho_yd'\] = 30.0: c_yield is computed by the single-scene env only"):
        MultiLaneVecEnv(2, config={"cost_weights": {"rho_yd": 30.0}})
    setup = TrainingSetup(1000, 20, None, {"config": {"cost_weights": {"rho_yd": 30.0}}})
    assert resolve_vec_env("auto", "multilane-v0", setup) == "dummy"
    vec = MultiLaneVecEnv(2)
    vec.reset()
    _, _, _, infos = vec.step(np.zeros((2, 2), dtype=np.float32))
    assert infos[0]["cost_terms"]["c_yield"] == 0.0  # the same keys as the single-scene env
    vec.close()


def test_yield_clash_and_the_two_forms_of_the_charge():
    # the ego (front 30 m, rear 25.2 m, 8 m/s = v_ref) covers [50, 55] from 2.5 s to 3.725 s
    occ = _occupancy([1.0], [2.0], [50.0], [55.0])
    assert yield_clash(occ, 30.0, 25.2, 8.0, 8.0, 0.8, 0.4)  # within the 1 s margin
    assert not yield_clash(occ, 30.0, 25.2, 8.0, 8.0, 0.8, 0.4, time_margin=0.0)  # gone before the ego comes
    assert yield_clash(_occupancy([2.0], [3.0], [50.0], [55.0]), 30.0, 25.2, 8.0, 8.0, 0.8, 0.4, time_margin=0.0)
    # inside the area (front past x_lo) the ego's passage starts now, even standing
    assert yield_clash(_occupancy([0.5], [1.5], [50.0], [55.0]), 52.0, 47.2, 0.0, 8.0, 0.8, 0.4, time_margin=0.0)
    assert not yield_clash(_occupancy([], [], [], []), 30.0, 25.2, 8.0, 8.0, 0.8, 0.4)
    # the first form: clipped at b_ego, 0 when committed
    assert yield_charge(1.05, False, 30.0, 0.6, 1.5, 0.0) == pytest.approx(15.0)
    assert yield_charge(4.0, False, 30.0, 0.6, 1.5, 0.0) == yield_charge(9.0, False, 30.0, 0.6, 1.5, 0.0) == 30.0
    assert yield_charge(0.0, True, 30.0, 0.6, 1.5, 0.0) == 0.0
    # the second form: tanh, still growing past b_ego, and rho while the committed ego clashes
    assert yield_charge(2.6, False, 30.0, 0.6, 1.5, 2.0) == pytest.approx(30.0 * math.tanh(1.0))
    assert yield_charge(1.5, False, 30.0, 0.6, 1.5, 2.0) < yield_charge(4.0, False, 30.0, 0.6, 1.5, 2.0) < 30.0
    assert yield_charge(0.5, False, 30.0, 0.6, 1.5, 2.0) == 0.0
    assert yield_charge(0.0, True, 30.0, 0.6, 1.5, 2.0) == 30.0


def test_passage_clashes_per_vehicle_with_the_egos_times():
    """The test the driver's rule 4 and yield_clash share: per vehicle, with the ego's times."""
    # the ego (front 30 m, rear 25.2 m, 8 m/s = v_max) covers [50, 55] from 2.5 s to 3.725 s and
    # [40, 44] from 1.25 s to 2.35 s; vehicle 0 clashes within the margin only, vehicle 1 always
    occ = _occupancy([1.0, 1.5], [2.0, 2.0], [50.0, 40.0], [55.0, 44.0])
    clash, t_in, t_out = passage_clashes(occ, 30.0, 25.2, 8.0, 8.0, 0.8, 0.4, time_margin=1.0)
    np.testing.assert_allclose(t_in, [2.5, 1.25])
    np.testing.assert_allclose(t_out, [29.8 / 8.0, 18.8 / 8.0])
    assert clash.tolist() == [True, True]
    assert passage_clashes(occ, 30.0, 25.2, 8.0, 8.0, 0.8, 0.4, time_margin=0.0)[0].tolist() == [False, True]
    # yield_clash is "any vehicle", with the speed capped at max(v_ref, 1)
    assert yield_clash(occ, 30.0, 25.2, 8.0, 8.0, 0.8, 0.4, time_margin=0.0)
    assert not yield_clash(_occupancy([1.0], [2.0], [50.0], [55.0]), 30.0, 25.2, 8.0, 8.0, 0.8, 0.4, time_margin=0.0)
    empty = passage_clashes(_occupancy([], [], [], []), 30.0, 25.2, 8.0, 8.0, 0.8, 0.4)
    assert [a.size for a in empty] == [0, 0, 0]


#: the agent shipped from 2026-12-21 to 2026-12-22 (dgc2 seed 0, md5 261773138c326ac6149b83f1ed9666a2),
#: kept because it collides at a junction on route 11000011 (the agent shipped now does not)
DGC2_SEED0 = Path(__file__).resolve().parent / "data" / "dsach_multilane_dgc2_seed0.zip"


def test_the_second_form_charges_the_committed_agent_up_to_its_collision():
    """On route 11000011 of the validation long route the previous shipped agent collides at a
    junction: the first form is 0 in its last steps (committed), the second charges rho_yd up to the end."""
    from sb3_dsach.workflow.evaluation.scenarios import evaluation_config, make_env
    from sb3_dsach.workflow.models import load_model

    model = load_model(DGC2_SEED0, device="cpu")
    ends = {}
    for s_yd in (0.0, 2.0):
        cfg = evaluation_config(long_route=True, overrides={"cost_weights": {"rho_yd": 30.0, "s_yd": s_yd}})
        env = make_env("multilane-v0", cfg, agent=model)
        obs, _ = env.reset(seed=11_000_011)
        charges, events = [], []
        for _ in range(400):
            obs, _, terminated, truncated, info = env.step(model.predict(obs, deterministic=True)[0])
            charges.append(info["cost_terms"]["c_yield"])
            events.append(info["event"])
            if terminated or truncated:
                break
        ends[s_yd] = (events[-1], charges[-5:], len(charges))
    assert ends[0.0][0] == ends[2.0][0] == "collision" and ends[0.0][2] == ends[2.0][2]  # the same episode
    assert ends[0.0][1] == [0.0] * 5 and ends[2.0][1] == [30.0] * 5

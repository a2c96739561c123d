"""Evaluation on multilane-v0 with scripted policies whose outcome is known."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
import torch

import sb3_dsach  # noqa: F401  (registers multilane-v0)
from sb3_dsach.workflow.evaluation import evaluate_policy_scenarios, evaluation_config, held_out_seeds

EMPTY_ROAD = {"flow_range": [0.0, 0.0], "crossing_traffic": False, "reference_redraw_rate": 0.0}


class LaneKeeper:
    """Cascaded P-controller on the observation's preview-0 reference errors (SI via the env's scale)."""

    def __init__(self, scale, k_y=0.1, phi_max=0.05, k_phi=0.5, k_v=0.5):
        self.scale = np.asarray(scale, dtype=np.float64)
        self.k_y, self.phi_max, self.k_phi, self.k_v = k_y, phi_max, k_phi, k_v

    def __call__(self, obs):
        o = np.asarray(obs, dtype=np.float64) / self.scale
        delta, a_x = o[5], o[6]
        e_y, e_phi, e_v = o[10], math.atan2(o[12], o[11]), o[13]
        phi_des = float(np.clip(-self.k_y * e_y, -self.phi_max, self.phi_max))
        delta_des = self.k_phi * (phi_des - e_phi)
        a_des = float(np.clip(-self.k_v * e_v, -1.5, 0.8))
        return np.clip([(a_des - a_x) / 0.25, (delta_des - delta) / 0.0065], -1, 1).astype(np.float32)


def steer_hard_left(obs):
    return np.array([0.0, 1.0], dtype=np.float32)


def full_throttle_straight(obs):
    return np.array([1.0, 0.0], dtype=np.float32)


def scale_of(config):
    env = gym.make("multilane-v0", config=config)
    try:
        return env.unwrapped.observation_scale
    finally:
        env.close()


class StoppedCarAhead(gym.Wrapper):
    """After each reset: the ego at 10 m/s in lane 1, a stopped car 40 m ahead in the same lane."""

    def reset(self, **kwargs):
        super().reset(**kwargs)
        return self.env.unwrapped.place_scene(
            ego={"x": 0.0, "u": 10.0}, vehicles=[{"x": 40.0, "lane": 1, "speed": 0.0, "v_des": 0.0}]
        )


def test_steering_out_of_the_road_is_out_of_area():
    result = evaluate_policy_scenarios(
        steer_hard_left, n_episodes=3, env_config=evaluation_config(overrides=EMPTY_ROAD), progress=False
    )
    m = result.metrics
    assert m["out_of_area_rate"] == 1.0 and m["arrival_rate"] == 0.0 and m["collision_rate"] == 0.0
    assert all(e["outcome"] == "out_of_area" for e in m["per_episode"])
    assert result.records[-1]["event"] == "out_of_area" and result.records[-1]["cost"] >= 400.0


def test_lane_keeper_on_an_empty_road_arrives():
    config = evaluation_config(overrides=EMPTY_ROAD)
    result = evaluate_policy_scenarios(
        LaneKeeper(scale_of(config)), n_episodes=4, env_config=config, progress=False
    )
    m = result.metrics
    assert m["arrival_rate"] == 1.0 and m["collision_rate"] == 0.0 and m["collisions_per_1000km"] == 0.0
    route = config.get("route_length", 400.0)
    assert m["km_driven"] == pytest.approx(4 * route / 1000.0, rel=0.05)
    assert m["p95_abs_lateral_error"] < 4.0 and m["mean_speed"] > 3.0
    assert [r["seed"] for r in result.records[:1]] == held_out_seeds(1)


def test_full_throttle_into_a_stopped_car_collides():
    env = StoppedCarAhead(gym.make("multilane-v0", config=evaluation_config(overrides=EMPTY_ROAD)))
    result = evaluate_policy_scenarios(full_throttle_straight, n_episodes=2, env=env, progress=False)
    m = result.metrics
    assert m["collision_rate"] == 1.0 and m["collisions_per_1000km"] > 0
    last = result.records[-1]
    assert last["event"] == "collision" and last["crashed"] and 30.0 < last["x"] < 45.0


def test_parallel_evaluation_matches_serial():
    config = evaluation_config(overrides={"duration": 20.0})  # with traffic: mixed outcomes
    agent = LaneKeeper(scale_of(config), k_y=0.3, k_phi=1.0)
    serial = evaluate_policy_scenarios(agent, n_episodes=4, env_config=config, progress=False)
    parallel = evaluate_policy_scenarios(agent, n_episodes=4, env_config=config, n_envs=2, progress=False)
    assert parallel.metrics == serial.metrics
    assert parallel.records == serial.records


class PreferRightCritic:
    """A fake SB3 model: actions from the lane keeper, critics that prefer the candidate lying
    to the right of the ego (value = the ego's lateral offset in that candidate's frame)."""

    def __init__(self, scale):
        self.keeper = LaneKeeper(scale)
        self.policy = self
        self.cost_weight = 1.0

    def predict(self, obs, deterministic=True):
        return self.keeper(obs), None

    def obs_to_tensor(self, obs):
        return torch.as_tensor(obs), True

    def _predict(self, obs, deterministic=True):
        return torch.zeros(obs.shape[0], 2)

    def reward_value(self, obs, actions):
        return obs[:, 10] * 100.0

    def cost_value(self, obs, actions):
        return torch.zeros(obs.shape[0])


def test_reference_selection_follows_the_critics_and_logs_preferences():
    config = evaluation_config(overrides={**EMPTY_ROAD, "duration": 40.0})
    model = PreferRightCritic(scale_of(config))
    result = evaluate_policy_scenarios(
        model, n_episodes=2, env_config=config, selection_period=10, progress=False
    )
    records = result.records
    first = records[0]
    assert first["pref_keep"] is not None and first["pref_right"] is not None
    assert first["pref_right"] > first["pref_keep"]
    # the ego ends in the rightmost lane: no candidate to its right
    assert records[-1]["pref_right"] is None and records[-1]["reference"] == "keep"
    assert any(r["reference"] == "right" for r in records)
    off = evaluate_policy_scenarios(
        model, n_episodes=1, env_config=config, reference_selection=False, progress=False
    )
    assert all(r["pref_keep"] is None for r in off.records)


@pytest.mark.parametrize("algo", ["dsach", "dsac", "dsaclag", "sac"])
def test_saved_models_load_small_and_give_preference_values(tmp_path, algo):
    from stable_baselines3 import SAC

    from sb3_dsach import DSAC, DSACH, DSACLag
    from sb3_dsach.workflow.models import detect_algo, load_model

    cls = {"dsach": DSACH, "dsac": DSAC, "dsaclag": DSACLag, "sac": SAC}[algo]
    model = cls("MlpPolicy", "multilane-v0", policy_kwargs={"net_arch": [16, 16]}, buffer_size=50_000, seed=0)
    model.save(tmp_path / "model.zip")
    assert detect_algo(tmp_path / "model.zip") == algo
    loaded = load_model(tmp_path / "model")  # ".zip" is optional, the algorithm is detected
    assert type(loaded) is cls and loaded.replay_buffer.buffer_size == 1
    result = evaluate_policy_scenarios(loaded, n_episodes=1, max_steps=15, progress=False)
    first = result.records[0]
    values = [first[f"pref_{k}"] for k in ("left", "keep", "right")]
    assert sum(v is not None for v in values) >= 2 and all(math.isfinite(v) for v in values if v is not None)


def test_default_selection_cost_weight_per_algorithm():
    from sb3_dsach import DSACH, DSACLag
    from sb3_dsach.workflow.reference_selection import default_cost_weight, default_selection_cost_weight

    small = {"policy_kwargs": {"net_arch": [8]}, "buffer_size": 10}
    dsach = DSACH("MlpPolicy", "multilane-v0", cost_weight=2.5, **small)
    assert default_selection_cost_weight(dsach) == 2.5  # DSAC-H's harmonic lambda
    lag = DSACLag("MlpPolicy", "multilane-v0", **small)
    lag.lagrangian.value = 0.7
    assert default_selection_cost_weight(lag) == 0.7  # DSACLag's current multiplier
    assert default_cost_weight is default_selection_cost_weight  # the 0.1 name still imports


def test_selection_cost_weight_changes_the_ranking():
    from sb3_dsach.workflow.reference_selection import critic_values

    model = PreferRightCritic(1.0)
    model.cost_value = lambda obs, actions: obs[:, 10] * 1000.0  # the cost critic disagrees 10x
    obs = np.zeros((2, 26), dtype=np.float32)
    obs[:, 10] = [0.0, 1.0]
    assert critic_values(model, obs, selection_cost_weight=0.0).tolist() == [0.0, 100.0]
    assert critic_values(model, obs).tolist() == [0.0, -900.0]  # default: the model's cost_weight 1.0


def test_long_route_config_builds_a_12_km_route():
    env = gym.make("multilane-v0", config=evaluation_config(long_route=True))
    try:
        _, info = env.reset(seed=held_out_seeds(1)[0])
        assert info["route_length"] == pytest.approx(12_000.0)
        assert env.unwrapped.config["duration"] >= 1500.0  # 12 km at 8 m/s
        assert env.unwrapped.config["reference_redraw_rate"] == 0.0
    finally:
        env.close()
    default = evaluation_config(long_route=True)
    assert (default["junctions"], default["duration"]) == (20, 3000)
    # worked out from the overrides: twice 12 km at the lowest desired speed, 5 m/s here
    slower = evaluation_config(long_route=True, overrides={"desired_speed_range": [5.0, 15.0]})
    assert slower["duration"] == 4800
    wider = evaluation_config(long_route=True, overrides={"junction_spacing": [300.0, 1200.0]})
    assert wider["junctions"] == int((12_000 - 250) // 1200) + 1
    assert evaluation_config(long_route=True, overrides={"duration": 100.0})["duration"] == 100.0


class DropsInfoKey(gym.Wrapper):
    def __init__(self, env, key):
        super().__init__(env)
        self.key = key

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return obs, reward, terminated, truncated, {k: v for k, v in info.items() if k != self.key}


@pytest.mark.parametrize("key", ["crashed", "out_of_area", "arrived"])
def test_an_env_without_an_outcome_key_is_refused_not_counted_as_a_time_out(key):
    env = DropsInfoKey(gym.make("multilane-v0", config={**EMPTY_ROAD, "duration": 0.5}), key)
    with pytest.raises(KeyError, match=f"env info has no '{key}'"):
        evaluate_policy_scenarios(full_throttle_straight, n_episodes=1, env=env, progress=False)


def test_bad_evaluation_arguments_are_one_line_errors():
    with pytest.raises(ValueError, match="max_steps must be an integer >= 1 or None, got 0"):
        evaluate_policy_scenarios(full_throttle_straight, n_episodes=1, max_steps=0, progress=False)
    env = gym.make("multilane-v0")
    with pytest.raises(ValueError, match="env= reuses one env, so it needs n_envs=1, got n_envs=2"):
        evaluate_policy_scenarios(full_throttle_straight, n_episodes=2, env=env, n_envs=2, progress=False)

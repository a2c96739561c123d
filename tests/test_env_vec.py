"""MultiLaneVecEnv: per-scene equivalence with single envs, SB3's VecEnv semantics, training paths."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv

import sb3_dsach
from sb3_dsach import DSACH, MultiLaneVecEnv, make_multilane_vec_env
from sb3_dsach.replay.prioritized import EVENT_TYPES, HierarchicalPrioritizedReplayBuffer
from sb3_dsach.workflow.training import build_parser, prepare_hyperparams, resolve_vec_env, train

SHORT = {"duration": 6.0}  # 60-step episodes: several auto-resets per scene in a short test
INFO_KEYS = ("cost", "event", "crashed", "out_of_area", "arrived", "speed", "lane", "reference",
             "reference_lane", "n_vehicles", "e_y", "e_v", "e_phi", "a_x", "delta", "distance", "v_ref")  # fmt: skip


def _actions(rng: np.random.Generator, n: int) -> np.ndarray:
    a = rng.uniform(-1.0, 1.0, size=(n, 2)).astype(np.float32)
    a[:, 0] = np.abs(a[:, 0])  # mostly speeding up: the scenes move through traffic and junctions
    return a


def _assert_same_info(batched: dict, single: dict, where: str) -> None:
    for key in INFO_KEYS:
        a, b = batched[key], single[key]
        if isinstance(b, (str, bool, int)):
            assert a == b, f"{where}: info[{key!r}] {a!r} != {b!r}"
        else:
            assert abs(a - b) <= 1e-9, f"{where}: info[{key!r}] {a!r} != {b!r}"
    for group in ("cost_terms", "reward_terms"):
        assert set(batched[group]) == set(single[group]), where
        for key, value in single[group].items():
            assert abs(batched[group][key] - value) <= 1e-9, f"{where}: {group}[{key!r}]"


APPROACH = {**SHORT, "cost_weights": {"rho_at": 5.0}}  # the optional c_approach term on
SAFE_GAP = {**SHORT, "cost_weights": {"rho_sg": 5.0}}  # the optional c_safe_gap term on


JUNCTIONS = {**SHORT, "junctions": 2, "traffic_density_scale": 1.5, "first_junction_range": [20.0, 60.0], "junction_spacing": [60.0, 80.0]}  # fmt: skip


@pytest.mark.parametrize(
    "config,backend",
    [
        (SHORT, "numba"), (JUNCTIONS, "numba"), (APPROACH, "numba"), (SAFE_GAP, "numba"),
        (JUNCTIONS, "numpy"), (APPROACH, "numpy"), (SAFE_GAP, "numpy"),
    ],  # fmt: skip
)
def test_each_scene_matches_the_single_env_with_its_seed(config, backend):
    n, seed, steps = 5, 321, 260
    venv = MultiLaneVecEnv(n, config=config, backend=backend)
    venv.seed(seed)
    obs = venv.reset()
    singles = [gym.make("multilane-v0", config=config) for _ in range(n)]
    ref = np.stack([env.reset(seed=seed + i)[0] for i, env in enumerate(singles)])
    np.testing.assert_array_equal(obs, ref)
    rng = np.random.default_rng(0)
    resets = 0
    approach_steps = safe_gap_steps = 0
    for t in range(steps):
        actions = _actions(rng, n)
        obs, rewards, dones, infos = venv.step(actions)
        for i, env in enumerate(singles):
            o, r, terminated, truncated, info = env.step(actions[i])
            where = f"step {t} scene {i}"
            assert dones[i] == (terminated or truncated), where
            _assert_same_info(infos[i], info, where)
            approach_steps += info["cost_terms"]["c_approach"] > 0.0
            safe_gap_steps += info["cost_terms"]["c_safe_gap"] > 0.0
            assert abs(float(rewards[i]) - r) <= 1e-5, where
            if terminated or truncated:
                resets += 1
                np.testing.assert_allclose(infos[i]["terminal_observation"], o, atol=1e-6, err_msg=where)
                assert infos[i]["TimeLimit.truncated"] == (truncated and not terminated), where
                o, _ = env.reset()
            np.testing.assert_allclose(obs[i], o, atol=1e-6, rtol=0, err_msg=where)
    assert resets >= n * 3  # every scene went through auto-resets at different step phases
    assert (approach_steps > 0) == (config is APPROACH)  # the term is off by default and bites when on
    assert (safe_gap_steps > 0) == (config is SAFE_GAP)


def test_vec_env_api_attributes_methods_and_rendering():
    venv = MultiLaneVecEnv(3, config=SHORT, render_mode="rgb_array")
    venv.seed(5)
    venv.reset()
    rng = np.random.default_rng(1)
    for _ in range(15):
        venv.step(_actions(rng, 3))
    # attributes and methods see the scene as it is in the batch
    assert venv.get_attr("v_ref", indices=1)[0] == pytest.approx(float(venv.v_ref[1]))
    state = venv.get_attr("state", indices=[2])[0]
    np.testing.assert_allclose(state, venv.state[:, 2])
    cands = venv.env_method("candidate_observations", indices=0)[0]
    assert set(cands) == {"left", "keep", "right"} and cands["keep"] is not None
    # a change made through env_method goes back into the batch
    lane = int(np.clip(np.floor(-venv.state[1, 0] / 3.75), 0, 2))  # the ego's lane
    choice = "right" if lane == 0 else "left"
    venv.env_method("set_reference", choice, indices=0)
    assert int(venv.ref_lane[0]) == lane + (1 if choice == "right" else -1)
    venv.set_attr("v_ref", 9.5, indices=1)
    assert venv.v_ref[1] == 9.5
    # a scripted scene placed through env_method is what the batch steps from then on
    _, info = venv.env_method(
        "place_scene", {"x": 10.0, "u": 5.0}, vehicles=[{"x": 40.0, "lane": 1, "speed": 3.0}], indices=2
    )[0]
    assert info["n_vehicles"] == 1
    _, _, _, infos = venv.step(np.zeros((3, 2)))
    assert infos[2]["n_vehicles"] == 1 and infos[2]["distance"] == pytest.approx(10.5)
    assert venv.env_is_wrapped(gym.Wrapper) == [False, False, False]
    frame = venv.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.std() > 0
    assert venv.render_mode == "rgb_array"
    venv.close()


def test_bad_actions_are_one_line_errors():
    venv = MultiLaneVecEnv(2, config=SHORT)
    venv.reset()
    with pytest.raises(ValueError, match=r"shape \(2, 2\)"):
        venv.step(np.zeros((3, 2)))
    with pytest.raises(ValueError, match="non-finite action"):
        venv.step(np.array([[0.0, 0.0], [np.nan, 0.0]]))
    with pytest.raises(ValueError, match="n_envs must be an integer >= 1, got 0"):
        MultiLaneVecEnv(0)
    with pytest.raises(RuntimeError, match="reset"):
        MultiLaneVecEnv(1).step(np.zeros((1, 2)))


def _short_dsach(env, **kw):
    return DSACH(
        "MlpPolicy",
        env,
        seed=3,
        device="cpu",
        learning_starts=100,
        batch_size=32,
        train_freq=1,
        gradient_steps=1,
        policy_kwargs=dict(net_arch=[32, 32]),
        **kw,
    )


@pytest.mark.parametrize("buffer", ["default", "prioritized"])
def test_training_on_the_batched_env_equals_training_on_dummy_vec_env(buffer):
    """Same seed, same scenes: DSACH learns the very same parameters on both VecEnvs."""
    th.set_num_threads(1)
    kw = {}
    if buffer == "prioritized":
        kw = dict(replay_buffer_class=HierarchicalPrioritizedReplayBuffer)
    models = []
    for batched in (True, False):
        if batched:
            env = make_multilane_vec_env(4, seed=11, config=SHORT)
        else:
            env = make_vec_env(
                "multilane-v0", n_envs=4, seed=11, env_kwargs={"config": SHORT}, vec_env_cls=DummyVecEnv
            )
        model = _short_dsach(env, **kw)
        model.learn(600)
        models.append(model)
    a, b = (m.policy.state_dict() for m in models)
    for key in a:
        th.testing.assert_close(a[key], b[key], rtol=0, atol=0, msg=key)
    assert len(models[0].ep_info_buffer) == len(models[1].ep_info_buffer) > 0
    assert models[0].num_timesteps == models[1].num_timesteps == 600


def test_prioritized_buffer_keeps_the_event_type_of_each_scene():
    venv = MultiLaneVecEnv(3, config=SHORT)
    buffer = HierarchicalPrioritizedReplayBuffer(
        30, venv.observation_space, venv.action_space, device="cpu", n_envs=3
    )
    obs = venv.reset()
    rng = np.random.default_rng(2)
    for t in range(8):
        actions = _actions(rng, 3)
        new_obs, rewards, dones, infos = venv.step(actions)
        events = ["normal", "braking", "collision"] if t % 2 else ["collision", "normal", "braking"]
        for info, event in zip(infos, events):
            info["event"] = event  # distinct per scene, to see that each row keeps its own
        buffer.add(obs, new_obs, actions, rewards, dones, infos)
        np.testing.assert_array_equal(buffer.event_types[t], [EVENT_TYPES.index(e) for e in events])
        obs = new_obs
    counts = np.bincount(buffer.event_types[:8].reshape(-1), minlength=len(EVENT_TYPES))
    np.testing.assert_array_equal(buffer.type_counts, counts)
    sample = buffer.sample(64)
    rows, envs = np.divmod(sample.indices, 3)
    np.testing.assert_allclose(sample.observations.numpy(), buffer.observations[rows, envs], rtol=0, atol=0)


def test_trainer_picks_the_batched_env_for_multilane_scenes(tmp_path):
    setup = prepare_hyperparams({"n_timesteps": 10, "n_envs": 20})
    assert resolve_vec_env("auto", "multilane-v0", setup) == "batched"
    assert resolve_vec_env("auto", "Pendulum-v1", setup) == "dummy"
    assert resolve_vec_env("auto", "multilane-v0", prepare_hyperparams({"n_timesteps": 10})) == "dummy"
    with pytest.raises(ValueError, match="multilane-v0 scenes only, got env 'Pendulum-v1'"):
        resolve_vec_env("batched", "Pendulum-v1", setup)
    from sb3_dsach.envs.vec_env import config_from_env_kwargs

    assert config_from_env_kwargs({"config": {"duration": 3.0}}) == {"duration": 3.0}
    with pytest.raises(ValueError, match=r"env_kwargs \['render_mode'\] are not options of MultiLaneVecEnv"):
        config_from_env_kwargs({"render_mode": "rgb_array"})
    args = build_parser().parse_args(
        [
            "--algo", "dsach", "--env", "multilane-v0", "--log-dir", str(tmp_path / "run"), "--timesteps", "200",
            "--checkpoint-freq", "0", "--no-tensorboard", "--verbose", "0",
            "--hyperparams", "n_envs:4", "learning_starts:100", "batch_size:32", "buffer_size:1000",
            "policy_kwargs:dict(net_arch=[16])", "env_kwargs:{'config': {'duration': 3.0}}",
        ]
    )  # fmt: skip
    model = train(args)
    assert isinstance(model.get_env().unwrapped, MultiLaneVecEnv)
    monitor = (tmp_path / "run" / "0.monitor.csv").read_text().splitlines()
    assert len(monitor) >= 2 + 4  # header, columns, and an episode of each of the four scenes, in one file


def test_the_package_exports_the_vec_env():
    assert sb3_dsach.make_multilane_vec_env is make_multilane_vec_env
    env = make_multilane_vec_env(2, seed=0, config=SHORT)
    assert env.num_envs == 2 and env.reset().shape == (2, 93)


def test_unknown_backend_is_a_one_line_error():
    with pytest.raises(ValueError, match=r"backend must be one of \('numba', 'numpy'\), got 'jax'"):
        MultiLaneVecEnv(2, backend="jax")
    with pytest.raises(ValueError, match="got 'jax'"):
        make_multilane_vec_env(2, backend="jax")

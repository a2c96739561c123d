"""The conflict observation (config ``conflict_observation``): the 5 floats appended to the 93, and
the warm start that widens a 93-float model's networks to read them."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import sb3_dsach  # noqa: F401  (registers multilane-v0)
from sb3_dsach.envs.conflicts import CONFLICT_HORIZON, conflict_block
from sb3_dsach.envs.observation import OBS_SIZE, observation_size
from sb3_dsach.envs.scripted import make_scripted_driver

ON = {"conflict_observation": True}


def _drive(env, seed, steps):
    """The rule-based driver for ``steps`` steps: the observations and the driver's decisions."""
    driver = make_scripted_driver("idm", env)
    obs, _ = env.reset(seed=seed)
    out, reasons = [obs], []
    for _ in range(steps):
        obs, _, terminated, truncated, _ = env.step(driver(obs))
        out.append(obs)
        reasons.append(driver.last["reason"])
        if terminated or truncated:
            break
    return np.array(out), reasons


def test_the_option_appends_five_floats_and_changes_nothing_else():
    plain, on = gym.make("multilane-v0"), gym.make("multilane-v0", config=ON)
    assert plain.observation_space.shape == (OBS_SIZE,) == (93,)
    assert on.observation_space.shape == (observation_size(True),) == (98,)
    obs_plain, _ = _drive(plain, 11000011, 250)
    obs_on, _ = _drive(on, 11000011, 250)
    assert obs_on.shape == (len(obs_plain), 98)
    np.testing.assert_array_equal(obs_on[:, :93], obs_plain)  # the same scene, the same 93 floats
    scale = on.unwrapped.observation_scale
    assert scale.shape == (98,)
    si = obs_on[:, 93:] / scale[93:]
    # before the first junction comes into reach: nothing; then d_in falls as the ego drives on
    np.testing.assert_allclose(si[0], [0.0, 80.0, 80.0, CONFLICT_HORIZON, CONFLICT_HORIZON], rtol=1e-6)
    present = si[:, 0] == 1.0
    assert present.any() and not present.all()
    d_in = si[present, 1]
    assert d_in.max() <= 80.0 + 1e-4 and np.all(np.diff(d_in) <= 1e-4)
    assert np.all(si[present, 2] > si[present, 1])  # the exit lies beyond the entry
    # a committed crossing vehicle on the ego's path shows up with t_in < horizon, t_in <= t_out
    crossing = present & (si[:, 3] < CONFLICT_HORIZON)
    assert crossing.any()
    assert np.all(si[crossing, 3] <= si[crossing, 4] + 1e-5) and np.all(si[:, 3:] >= 0.0)


def test_conflict_block_recomputed_from_the_env_state_and_with_no_junction_in_reach():
    env = gym.make("multilane-v0", config=ON)
    obs, _ = _drive(env, 11000003, 120)
    e = env.unwrapped
    x, y = e.state[0], e.state[1]
    want = conflict_block(e.geometry, e.traffic, x, y, e._ego_length, e._ego_width, 80.0)
    np.testing.assert_allclose(obs[-1, 93:] / e.observation_scale[93:], want, rtol=1e-5, atol=1e-4)
    # a reach that holds no conflict area: the "nothing" reading
    far = conflict_block(e.geometry, e.traffic, -1.0e4, y, e._ego_length, e._ego_width, 5.0)
    assert far.tolist() == [0.0, 5.0, 5.0, CONFLICT_HORIZON, CONFLICT_HORIZON]


def test_candidate_observations_carry_the_conflict_block():
    env = gym.make("multilane-v0", config=ON)
    obs, _ = env.reset(seed=4)
    cands = env.unwrapped.candidate_observations()
    assert cands["keep"].shape == (98,)
    np.testing.assert_array_equal(cands["keep"][93:], obs[93:])


def test_bad_values_and_the_batched_env_refuse_with_one_line():
    from sb3_dsach.envs.vec_env import MultiLaneVecEnv

    with pytest.raises(ValueError, match=r"config\['conflict_observation'\] must be a bool, got 1"):
        gym.make("multilane-v0", config={"conflict_observation": 1})
    with pytest.raises(ValueError, match="conflict_observation.*single-scene env only.*--vec-env dummy"):
        MultiLaneVecEnv(2, config=ON)


def test_auto_vec_env_is_dummy_with_the_conflict_observation():
    from sb3_dsach.workflow.training import TrainingSetup, resolve_vec_env

    plain = TrainingSetup(1000, 20, None, {})
    assert resolve_vec_env("auto", "multilane-v0", plain) == "batched"
    conflict = TrainingSetup(1000, 20, None, {"config": dict(ON)})
    assert resolve_vec_env("auto", "multilane-v0", conflict) == "dummy"


def test_fit_observation_follows_the_model():
    from sb3_dsach.workflow.evaluation import evaluation_config, fit_observation

    class Model:
        def __init__(self, n):
            self.observation_space = gym.spaces.Box(-np.inf, np.inf, (n,), np.float32)

    config = evaluation_config()
    assert fit_observation(Model(98), config)["conflict_observation"] is True
    assert "conflict_observation" not in fit_observation(Model(93), config)
    assert fit_observation(lambda obs: obs, config) == config  # a scripted driver: unchanged
    with pytest.raises(ValueError, match="reads 98-float observations; env config conflict_observation=False gives 93"):
        fit_observation(Model(98), {**config, "conflict_observation": False})
    with pytest.raises(ValueError, match="reads 93-float observations"):
        fit_observation(Model(93), {**config, "conflict_observation": True})


def test_warm_start_widens_a_93_float_model_and_keeps_its_policy_and_values(tmp_path):
    import torch as th

    from sb3_dsach import DSACH
    from sb3_dsach.workflow.models import appended_observation, warm_start

    small = dict(policy_kwargs=dict(net_arch=[16, 16]), learning_starts=20, batch_size=16, buffer_size=300)
    source = DSACH("MlpPolicy", gym.make("multilane-v0"), seed=1, device="cpu", **small)
    source.learn(40)
    source.save(tmp_path / "source.zip")
    wide = DSACH("MlpPolicy", gym.make("multilane-v0", config=ON), seed=2, device="cpu", **small)
    assert warm_start(wide, tmp_path / "source.zip") == 5
    obs = np.random.default_rng(0).normal(size=(6, 98)).astype(np.float32)
    other = obs.copy()
    other[:, 93:] = np.random.default_rng(1).normal(size=(6, 5))
    a_src, _ = source.predict(obs[:, :93], deterministic=True)
    for o in (obs, other):
        a_wide, _ = wide.predict(o, deterministic=True)
        np.testing.assert_allclose(a_wide, a_src, atol=1e-6)  # zero weights on the new entries
    with th.no_grad():
        act = th.as_tensor(a_src)
        q_src = source.critic(th.as_tensor(obs[:, :93]), act)
        q_wide = wide.critic(th.as_tensor(other), act)
    for x, y in zip(q_src, q_wide):
        th.testing.assert_close(x, y, atol=1e-5, rtol=1e-5)
    wide.learn(30)  # and it trains on, with the new entries' weights free to move
    assert appended_observation(source.observation_space, wide.observation_space) == 5
    assert appended_observation(wide.observation_space, source.observation_space) is None
    wide.save(tmp_path / "wide.zip")  # narrowing is refused: the saved weights on the 5 entries would be lost
    with pytest.raises(ValueError, match=r"wide\.zip' was trained with observation_space Box\(.*\(98,\)"):
        warm_start(DSACH("MlpPolicy", gym.make("multilane-v0"), device="cpu", **small), tmp_path / "wide.zip")


def test_train_init_model_into_a_conflict_observation_run(tmp_path, capsys):
    from sb3_dsach import DSACH
    from sb3_dsach.workflow.evaluation import evaluate_policy_scenarios
    from sb3_dsach.workflow.training import main

    common = ["--algo", "dsach", "--env", "multilane-v0", "--timesteps", "30", "--checkpoint-freq", "0",
              "--no-tensorboard", "--verbose", "0", "--eval-freq", "0"]  # fmt: skip
    small = ["n_envs:2", "learning_starts:10", "buffer_size:500", "batch_size:16", "policy_kwargs:dict(net_arch=[16])"]
    assert main([*common, "--out", str(tmp_path / "plain"), "-params", *small]) == 0
    capsys.readouterr()
    args = [*common, "--out", str(tmp_path / "wide"), "--init-model", str(tmp_path / "plain" / "model.zip"),
            "-params", *small, "env_kwargs:dict(config=dict(conflict_observation=True))"]  # fmt: skip
    assert main(args) == 0  # --vec-env auto: DummyVecEnv (MultiLaneVecEnv refuses the option)
    assert "the observation has 5 entries more than" in capsys.readouterr().out
    model = DSACH.load(tmp_path / "wide" / "model.zip", device="cpu")
    assert model.observation_space.shape == (98,)
    from sb3_dsach.workflow.models import saved_observation_size  # read from the zip's JSON alone

    assert saved_observation_size(tmp_path / "wide" / "model.zip") == 98
    assert saved_observation_size(tmp_path / "plain" / "model.zip") == 93
    # from a 98-float model with no word on the observation: the run reads 98 floats too
    args = [*common, "--out", str(tmp_path / "on"), "--init-model", str(tmp_path / "wide" / "model.zip"), "-params", *small]
    assert main(args) == 0
    assert "reads the conflict observation (98 floats): env config conflict_observation=True" in capsys.readouterr().out
    assert DSACH.load(tmp_path / "on" / "model.zip", device="cpu").observation_space.shape == (98,)
    # a config that says False is the user's word: narrowing is refused in one line
    args[-1:] = [small[-1], "env_kwargs:dict(config=dict(conflict_observation=False))"]
    args[args.index(str(tmp_path / "on"))] = str(tmp_path / "off")
    with pytest.raises(ValueError, match=r"was trained with observation_space Box\(.*\(98,\)"):
        main(args)
    # evaluation fits the env to the model without being told
    result = evaluate_policy_scenarios(model, n_episodes=1, max_steps=5, progress=False)
    assert result.metrics["episodes"] == 1


def test_train_init_model_that_is_not_a_model_zip_is_one_clear_error(tmp_path):
    from sb3_dsach.workflow.training import main

    bad = tmp_path / "notes.zip"
    bad.write_text("not a zip")
    args = ["--algo", "dsach", "--env", "multilane-v0", "--timesteps", "30", "--out", str(tmp_path / "run"),
            "--init-model", str(bad), "--no-tensorboard", "--verbose", "0"]  # fmt: skip
    with pytest.raises(ValueError, match=r"notes\.zip' is not a readable SB3 model zip"):
        main(args)

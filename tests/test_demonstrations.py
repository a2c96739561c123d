"""Scripted-driver demonstrations in the replay buffer (``sb3_dsach.workflow.demonstrations``,
``train --demonstrations``)."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3.common.callbacks import CallbackList, EveryNTimesteps
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.vec_env import DummyVecEnv

import sb3_dsach  # noqa: F401  (registers multilane-v0)
from sb3_dsach import DSACH
from sb3_dsach.dsach.cloning import cloning_loss
from sb3_dsach.envs.scripted import make_scripted_driver
from sb3_dsach.replay.prioritized import HierarchicalPrioritizedReplayBuffer
from sb3_dsach.workflow.checkpoint import find_latest_checkpoint, load_checkpoint, save_checkpoint
from sb3_dsach.workflow.demonstrations import (
    DEMONSTRATION_SEED_BASE,
    DriverLabelCallback,
    add_demonstrations,
    demonstration_seed,
)
from sb3_dsach.workflow.evaluation.scenarios import HELD_OUT_SEED_BASE
from sb3_dsach.workflow.training import main

CONFIG = {"cost_weights": {"rho_sg": 60.0, "d_sg": 30.0}}


def _model(n_envs: int, **kwargs) -> DSACH:
    env = DummyVecEnv([lambda: gym.make("multilane-v0", config=CONFIG) for _ in range(n_envs)])
    return DSACH(
        "MlpPolicy", env, buffer_size=2000, learning_starts=10, batch_size=16,
        policy_kwargs={"net_arch": [16]}, device="cpu", seed=0, **kwargs,
    )  # fmt: skip


def test_the_buffer_holds_the_drivers_transitions_as_its_own_rollouts_would():
    model = _model(2, cost_budget=0.7, cost_gradient_scope="state")
    stats = add_demonstrations(model, 7, env_kwargs={"config": CONFIG}, seed=123)
    assert stats["steps"] == 8 and model.replay_buffer.pos == 4  # rounded up to whole vec steps
    assert model._last_obs is None  # the model's own rollouts start from a reset
    # the same scenes driven by hand: the same observations, actions, rewards and costs
    for i in range(2):
        env = gym.make("multilane-v0", config=CONFIG)
        driver = make_scripted_driver("idm", env, follow_reference=True)
        obs, _ = env.reset(seed=123 + i)
        costs = []
        for t in range(4):
            np.testing.assert_allclose(model.replay_buffer.observations[t, i], obs, rtol=1e-5, atol=1e-6)
            action = driver()
            np.testing.assert_allclose(model.replay_buffer.actions[t, i], action, rtol=1e-5, atol=1e-6)
            obs, reward, *_, info = env.step(action)
            np.testing.assert_allclose(model.replay_buffer.next_observations[t, i], obs, rtol=1e-5, atol=1e-6)
            assert model.replay_buffer.rewards[t, i] == pytest.approx(reward, rel=1e-6)
            assert model.replay_buffer.costs[t, i] == pytest.approx(info["cost"], rel=1e-6)
            costs.append(info["cost"])
    assert model.cost_scale >= max(costs) > 0.0  # DSACH's c_max sees the demonstrations' costs
    assert 0.0 < stats["mean_cost"] and stats["collisions"] == 0 and stats["episodes"] == 0
    model.learn(20)  # and learning goes on from them
    assert model.replay_buffer.pos == 14


def test_an_episode_end_stores_its_terminal_observation_and_timeout():
    model = _model(1)
    stats = add_demonstrations(model, 600, env_kwargs={"config": CONFIG}, seed=7)
    buffer = model.replay_buffer
    ends = np.flatnonzero(buffer.dones[: buffer.pos, 0])
    assert stats["episodes"] == len(ends) >= 1 and stats["collisions"] == 0
    end = int(ends[0])
    # the driver arrives: a truncation, stored as a timeout with the episode's own last observation
    assert buffer.timeouts[end, 0]
    assert not np.allclose(buffer.next_observations[end, 0], buffer.observations[end + 1, 0])


def test_the_prioritized_buffer_takes_demonstrations():
    model = _model(2, replay_buffer_class=HierarchicalPrioritizedReplayBuffer)
    add_demonstrations(model, 40, env_kwargs={"config": CONFIG})
    assert model.replay_buffer.size() == 20
    assert model.replay_buffer.sample(8).costs.shape == (8, 1)


def test_demonstration_seeds_stay_below_the_evaluation_seeds():
    assert demonstration_seed(0) == DEMONSTRATION_SEED_BASE
    assert demonstration_seed(999) + 1000 <= HELD_OUT_SEED_BASE


@pytest.mark.parametrize("bad", [-1, 2.5, True, "10"])
def test_bad_step_counts_are_refused(bad):
    with pytest.raises(ValueError, match=f"demonstration steps must be an integer >= 0, got {bad!r}"):
        add_demonstrations(_model(1), bad)


def test_zero_steps_store_nothing():
    model = _model(1)
    assert add_demonstrations(model, 0)["steps"] == 0 and model.replay_buffer.pos == 0


def test_train_demonstrations_fills_the_buffer_before_learning(tmp_path, capsys):
    out = tmp_path / "run"
    args = ["--algo", "dsach", "--env", "multilane-v0", "--timesteps", "40", "--demonstrations", "30",
            "--out", str(out), "--checkpoint-freq", "0", "--no-tensorboard", "--verbose", "0",
            "-params", "n_envs:2", "learning_starts:10", "buffer_size:500", "batch_size:16",
            "policy_kwargs:dict(net_arch=[16])"]  # fmt: skip
    assert main(args) == 0
    text = capsys.readouterr().out
    assert "30 demonstration steps of the scripted 'idm' driver in the replay buffer" in text
    assert "demonstrations: 30" in (out / "config.yml").read_text()


def _resume_args(out) -> list[str]:
    return ["--algo", "dsach", "--env", "multilane-v0", "--demonstrations", "20", "--out", str(out),
            "--checkpoint-freq", "20", "--no-tensorboard", "--verbose", "0",
            "-params", "n_envs:2", "learning_starts:10", "buffer_size:500", "batch_size:16",
            "policy_kwargs:dict(net_arch=[16])", "demonstration_weight:1.0", "policy_delay:1"]  # fmt: skip


def test_a_resumed_run_gets_its_cloning_set_with_the_driver_labels_from_the_checkpoint(tmp_path, capsys):
    out = tmp_path / "run"
    args = [*_resume_args(out), "--driver-labels", "1"]
    assert main([*args, "--timesteps", "40"]) == 0
    capsys.readouterr()
    info = find_latest_checkpoint(out / "checkpoints", verbose=0)
    assert info.timesteps == 40 and "demonstrations" in info.files
    with np.load(info.files["demonstrations"]) as stored:
        saved_obs, saved_act = stored["observations"], stored["actions"]
    # 20 demonstrations, then a label of both scenes at the start and after each of the 20 vec steps
    assert len(saved_obs) == len(saved_act) == 20 + 2 * 21
    resumed = load_checkpoint(info, DSACH, device="cpu")
    assert np.array_equal(resumed.demonstrations[0].numpy(), saved_obs)
    assert np.array_equal(resumed.demonstrations[1].numpy(), saved_act)
    assert main([*args, "--timesteps", "60", "--resume"]) == 0
    text = capsys.readouterr().out
    assert f"behaviour-cloning set of {20 + 2 * 21} pairs from the checkpoint" in text
    assert "demonstration steps again" not in text
    with np.load(find_latest_checkpoint(out / "checkpoints", verbose=0).files["demonstrations"]) as stored:
        grown = stored["observations"]
    assert len(grown) == 20 + 2 * 21 + 2 * 11 and np.array_equal(grown[: len(saved_obs)], saved_obs)


def test_a_checkpoint_without_the_cloning_set_drives_the_demonstrations_again(tmp_path, capsys):
    out = tmp_path / "run"
    assert main([*_resume_args(out), "--timesteps", "40"]) == 0
    info = find_latest_checkpoint(out / "checkpoints", verbose=0)
    manifest = json.loads(info.manifest_path.read_text())  # as a checkpoint from before the set was kept
    del manifest["files"]["demonstrations"]
    info.manifest_path.write_text(json.dumps(manifest))
    info.files["demonstrations"].unlink()
    capsys.readouterr()
    assert main([*_resume_args(out), "--timesteps", "60", "--resume"]) == 0
    assert "20 demonstration steps again for demonstration_weight" in capsys.readouterr().out


def test_a_model_without_demonstrations_checkpoints_no_cloning_set(tmp_path):
    model = _model(1)
    info = save_checkpoint(model, tmp_path, save_replay_buffer=False)
    assert "demonstrations" not in info.files and not list(tmp_path.glob("*demonstrations*"))


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--demonstrations", "-5"], "--demonstrations must be >= 0, got -5"),
        (["--demonstration-noise", "0.3"], r"--demonstration-noise \[0.3\] needs --demonstrations N"),
        (["--demonstrations", "10", "--demonstration-noise", "-0.1"], r"finite numbers >= 0, got \[-0.1\]"),
        (["-params", "demonstration_weight:1.0"], "demonstration_weight=1.0 needs demonstrations"),
        (["--demonstrations", "10", "--env", "Pendulum-v1"], "drives multilane-v0 .* got env 'Pendulum-v1'"),
        (
            ["--demonstrations", "10", "--demonstration-driver", "fast"],
            "--demonstration-driver must be one of",
        ),
    ],
)
def test_train_refuses_bad_demonstration_options(tmp_path, extra, message):
    args = ["--algo", "dsach", "--timesteps", "10", "--out", str(tmp_path / "run"), "--checkpoint-freq", "0",
            "--no-tensorboard", "--verbose", "0", *extra]  # fmt: skip
    with pytest.raises(ValueError, match=message):
        main(args)


def test_the_behaviour_cloning_term_pulls_the_policy_to_the_demonstrated_actions():
    def run(weight: float) -> tuple[float, float]:
        model = _model(2, cost_budget=0.7, cost_gradient_scope="state", demonstration_weight=weight,
                       policy_delay=1, actor_learning_rate=3e-3)  # fmt: skip
        add_demonstrations(model, 200, env_kwargs={"config": CONFIG})
        obs, act = model.demonstrations
        assert obs.shape == (200, 93) and act.shape == (200, 2)
        np.testing.assert_allclose(act.numpy(), model.replay_buffer.actions[:100].reshape(200, 2))

        def distance() -> float:
            with th.no_grad():
                return float((model.actor(obs, deterministic=True) - act).pow(2).sum(dim=-1).mean())

        before = distance()
        model.learn(600)  # 290 actor steps
        return before, distance()

    before, cloned = run(50.0)
    same_before, control = run(0.0)
    assert same_before == pytest.approx(before)
    assert cloned < 0.5 * before and cloned < 0.5 * control


def test_without_a_weight_the_demonstrations_change_no_actor_step():
    def run(keep: bool) -> list[th.Tensor]:
        model = _model(1, cost_budget=0.7)  # demonstration_weight 0 by default
        add_demonstrations(model, 60, env_kwargs={"config": CONFIG})
        if not keep:
            model.demonstrations = None
        model.learn(30)
        return [p.detach().clone() for p in model.actor.parameters()]

    for x, y in zip(run(True), run(False)):
        assert th.equal(x, y)


def test_demonstrations_are_not_saved(tmp_path):
    model = _model(1, demonstration_weight=1.0)
    add_demonstrations(model, 10, env_kwargs={"config": CONFIG})
    model.save(tmp_path / "m.zip")
    loaded = DSACH.load(tmp_path / "m.zip", device="cpu")
    assert loaded.demonstrations is None and loaded.demonstration_weight == 1.0


@pytest.mark.parametrize("bad", [-0.5, float("inf"), True, "1"])
def test_a_bad_demonstration_weight_is_refused(bad):
    with pytest.raises(ValueError, match=f"demonstration_weight must be a finite number >= 0, got {bad!r}"):
        _model(1, demonstration_weight=bad)


def test_learn_refuses_a_cloning_weight_with_nothing_to_clone():
    """With demonstration_weight > 0, no cloning set and no callback that labels one, the term
    would be silently off: learn says so in one line before it drives a step."""
    model = _model(1, demonstration_weight=2.0)
    with pytest.raises(ValueError, match=r"^demonstration_weight=2.0 needs demonstrations: call set_demonstrations"):
        model.learn(20)
    assert model.num_timesteps == 0
    model.demonstration_weight = 0.0  # off on purpose: learn goes on
    model.learn(20)
    assert model.num_timesteps == 20


def test_the_actor_step_refuses_a_cloning_weight_whose_set_was_dropped():
    model = _model(1, demonstration_weight=1.0)
    add_demonstrations(model, 20, env_kwargs={"config": CONFIG})
    model.learn(20)
    model.demonstrations = None
    with pytest.raises(ValueError, match="demonstration_weight=1.0 needs demonstrations"):
        model.train(gradient_steps=1, batch_size=8)


@pytest.mark.parametrize(
    "wrap",
    [lambda cb: cb, lambda cb: [cb], lambda cb: CallbackList([EveryNTimesteps(1000, cb)])],
    ids=["alone", "list", "nested"],
)
def test_learn_takes_a_cloning_weight_whose_labels_a_callback_drives(wrap):
    model = _model(1, demonstration_weight=1.0)
    callback = DriverLabelCallback()
    model.learn(20, callback=wrap(callback))
    assert model.num_timesteps == 20 and callback.labels >= 1 and len(model.demonstrations[0]) == callback.labels


def test_driver_labels_pair_the_learners_own_states_with_the_drivers_actions():
    model = _model(2, demonstration_weight=1.0)
    callback = DriverLabelCallback(every=1)
    model.learn(24, callback=callback)  # 12 vec steps of both scenes
    obs, act = model.demonstrations
    assert callback.labels == len(obs) == len(act) == 2 * 13  # the first states and one per step
    buffer = model.replay_buffer
    # the same scenes driven by hand with the learner's actions (from the buffer), labelled by a driver
    for i in range(2):
        env = gym.make("multilane-v0", config=CONFIG)
        driver = make_scripted_driver("idm", env, follow_reference=True)
        state, _ = env.reset(seed=i)  # SB3 seeds scene i with seed + i
        for t in range(12):
            np.testing.assert_allclose(obs[2 * t + i].numpy(), state, rtol=1e-5, atol=1e-6)
            np.testing.assert_allclose(obs[2 * t + i].numpy(), buffer.observations[t, i], rtol=1e-5, atol=1e-6)
            np.testing.assert_allclose(act[2 * t + i].numpy(), driver(), rtol=1e-5, atol=1e-6)
            state, *_ = env.step(buffer.actions[t, i])
        np.testing.assert_allclose(obs[24 + i].numpy(), state, rtol=1e-5, atol=1e-6)


def test_driver_labels_join_the_demonstrations_and_every_k_steps():
    model = _model(2, demonstration_weight=1.0)
    add_demonstrations(model, 10, env_kwargs={"config": CONFIG})
    first = [t.clone() for t in model.demonstrations]
    model.learn(20, callback=DriverLabelCallback(every=5))  # 10 vec steps: labels at the start, 5 and 10
    obs, act = model.demonstrations
    assert len(obs) == 10 + 2 * 3
    assert th.equal(obs[:10], first[0]) and th.equal(act[:10], first[1])


class _StubDriver:
    """A driver whose action and desired acceleration are given (``last`` as IDMDriver's)."""

    def __init__(self, action, acceleration):
        self.action, self.last = np.asarray(action, dtype=np.float32), {"acceleration": acceleration}

    def __call__(self, obs=None):
        return self.action


def test_braking_labels_join_brake_repeat_times():
    model = _model(1, demonstration_weight=1.0)
    model.set_logger(Logger(folder=None, output_formats=[]))
    callback = DriverLabelCallback(every=1, brake_repeat=3, brake_threshold=0.5)
    callback.init_callback(model)
    # three scenes: braking at -1.2 m/s^2, at exactly the threshold, and speeding up
    callback._drivers = [_StubDriver([-1, 0.5], -1.2), _StubDriver([-0.5, 0], -0.5), _StubDriver([1, -1], 0.3)]
    obs = np.arange(3 * 93, dtype=np.float32).reshape(3, 93)
    callback._label(obs)
    got_obs, got_act = (t.numpy() for t in model.demonstrations)
    assert (callback.labels, callback.braking_labels) == (3, 2)
    assert model.logger.name_to_value["demonstrations/braking_label_share"] == pytest.approx(2 / 3)
    # each scene once, then the braking ones twice more
    np.testing.assert_array_equal(got_obs, obs[[0, 1, 2, 0, 0, 1, 1]])
    np.testing.assert_allclose(got_act, np.array([[-1, 0.5], [-0.5, 0], [1, -1]])[[0, 1, 2, 0, 0, 1, 1]])


def test_the_drivers_desired_acceleration_is_the_one_its_action_reaches_for():
    from sb3_dsach.envs.dynamics import AX_MAX, AX_MIN, DELTA_AX_MAX

    env = gym.make("multilane-v0", config=CONFIG)
    driver = make_scripted_driver("idm", env, follow_reference=True)
    env.reset(seed=3)
    for _ in range(60):
        a_x = env.unwrapped.a_x
        action = driver()
        acc = driver.last["acceleration"]
        assert AX_MIN <= acc <= AX_MAX
        assert action[0] == pytest.approx(np.clip((acc - a_x) / DELTA_AX_MAX, -1, 1), abs=1e-6)
        env.step(action)


def test_cloning_with_a_normalised_env_is_refused():
    from stable_baselines3.common.vec_env import VecNormalize

    env = VecNormalize(DummyVecEnv([lambda: gym.make("multilane-v0", config=CONFIG)]))
    model = DSACH(
        "MlpPolicy", env, buffer_size=200, learning_starts=10, batch_size=16, policy_kwargs={"net_arch": [16]},
        device="cpu", seed=0, demonstration_weight=1.0,
    )  # fmt: skip
    model.set_demonstrations(np.zeros((4, 93)), np.zeros((4, 2)))
    with pytest.raises(ValueError, match="with a VecNormalize env is not supported"):
        model.learn(20)


def test_append_demonstrations_grows_and_keeps_what_it_holds():
    model = _model(1)
    rng = np.random.default_rng(0)
    pairs = [(rng.normal(size=(n, 93)), rng.uniform(-1, 1, size=(n, 2))) for n in (700, 700, 5)]
    for o, a in pairs:
        model.append_demonstrations(o, a)
    obs, act = model.demonstrations
    np.testing.assert_allclose(obs.numpy(), np.concatenate([o for o, _ in pairs]), rtol=1e-6)
    np.testing.assert_allclose(act.numpy(), np.concatenate([a for _, a in pairs]), rtol=1e-6)
    with pytest.raises(ValueError, match="as many observations as actions: 2, 3"):
        model.append_demonstrations(np.zeros((2, 93)), np.zeros((3, 2)))
    model.append_demonstrations(np.zeros((0, 93)), np.zeros((0, 2)))  # nothing new: the set stays
    assert len(model.demonstrations[0]) == 1405
    with pytest.raises(ValueError, match="got 0 pairs and holds none"):
        _model(1).append_demonstrations(np.zeros((0, 93)), np.zeros((0, 2)))


def test_driver_labels_refuse_what_they_cannot_label():
    with pytest.raises(ValueError, match="every >= 1 env steps, got 0"):
        DriverLabelCallback(every=0)
    with pytest.raises(ValueError, match="brake_repeat >= 1 copies, got 0"):
        DriverLabelCallback(brake_repeat=0)
    for bad in (0.0, -1.0, float("nan"), True):
        with pytest.raises(ValueError, match=f"brake_threshold must be a finite deceleration > 0 m/s.2, got {bad!r}"):
            DriverLabelCallback(brake_threshold=bad)
    from sb3_dsach.envs.vec_env import make_multilane_vec_env

    model = DSACH("MlpPolicy", make_multilane_vec_env(2, config=CONFIG), learning_starts=10,
                  demonstration_weight=1.0, policy_kwargs={"net_arch": [16]}, device="cpu")  # fmt: skip
    with pytest.raises(ValueError, match="need a DummyVecEnv .* got MultiLaneVecEnv"):
        model.learn(4, callback=DriverLabelCallback())


def test_train_driver_labels_feed_the_cloning_term(tmp_path, capsys):
    out = tmp_path / "run"

    def args(run):
        return ["--algo", "dsach", "--env", "multilane-v0", "--timesteps", "40", "--driver-labels", "2", "--out",
                str(run), "--checkpoint-freq", "0", "--no-tensorboard", "--verbose", "0",
                "-params", "n_envs:2", "learning_starts:10", "buffer_size:500", "batch_size:16",
                "policy_kwargs:dict(net_arch=[16])", "demonstration_weight:1.0", "policy_delay:1"]  # fmt: skip

    assert main([*args(out), "--brake-label-repeat", "3"]) == 0
    assert "driver labels the learner's states every 2 env steps (braking labels 3 times)" in capsys.readouterr().out
    assert main([*args(tmp_path / "ego"), "--label-lane", "ego"]) == 0
    assert "every 2 env steps in the lane the ego is in" in capsys.readouterr().out
    assert "vec_env: dummy" in (out / "config.yml").read_text()  # auto picks the env the driver can read
    assert (out / "model.zip").is_file()


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--driver-labels", "-1"], "--driver-labels must be >= 0, got -1"),
        (["--driver-labels", "2"], "--driver-labels feeds DSACH's demonstration_weight term: set it > 0, got 0.0"),
        (
            ["--driver-labels", "2", "--vec-env", "batched", "-params", "demonstration_weight:1.0"],
            "it needs --vec-env dummy, got 'batched'",
        ),
        (["--driver-labels", "2", "--env", "Pendulum-v1"], "--driver-labels drives multilane-v0 .* 'Pendulum-v1'"),
        (["--driver-labels", "2", "--brake-label-repeat", "0"], "--brake-label-repeat must be >= 1, got 0"),
        (["--brake-label-repeat", "2"], "--brake-label-repeat 2 repeats driver labels: pass --driver-labels K"),
        (["--label-lane", "ego"], "--label-lane ego sets the labelling driver's lane: pass --driver-labels K"),
    ],
)
def test_train_refuses_bad_driver_label_options(tmp_path, extra, message):
    args = ["--algo", "dsach", "--timesteps", "10", "--out", str(tmp_path / "run"), "--checkpoint-freq", "0",
            "--no-tensorboard", "--verbose", "0", *extra]  # fmt: skip
    with pytest.raises(ValueError, match=message):
        main(args)


def test_a_labelling_driver_with_lane_from_ego_reads_the_lane_the_ego_is_in():
    """The learner has moved to the next lane on its own: the default driver still holds the lane it
    chose at the start, the driver with lane_from_ego the lane the ego is in."""
    env = gym.make("multilane-v0", config={**CONFIG, "reference_redraw_rate": 0.0})
    held = make_scripted_driver("idm", env)
    synced = make_scripted_driver("idm", env, lane_from_ego=True)
    env.reset(seed=3)
    e = env.unwrapped
    for _ in range(5):
        held(), synced()
        env.step(np.zeros(2, dtype=np.float32))
    start = e.geometry.ego_lane_of(e.state[1])
    other = 1 if start == 0 else start - 1
    x, _, phi, u, v, w = e.state
    e.state = (x, e.geometry.lane_centre(other), phi, u, v, w)  # where the learner's lane change took it
    held(), synced()
    assert (held.lane, synced.lane) == (start, other)
    fresh = make_scripted_driver("idm", env)  # a driver that starts here holds the ego's lane too
    fresh()
    assert fresh.lane == other
    assert synced.last["acceleration"] == fresh.last["acceleration"]


def test_the_cloning_loss_weighs_an_overshoot_by_its_entry():
    mu = th.tensor([[0.5, -0.2], [-0.5, 0.3]])
    target = th.tensor([[0.0, 0.0], [0.0, 0.0]])
    plain = cloning_loss(mu, target)
    assert plain == pytest.approx(float((mu - target).pow(2).sum(dim=-1).mean()))
    # entry 0 overshoots in row 0 only (0.5 > 0), entry 1 in row 1 only (0.3 > 0)
    weighted = cloning_loss(mu, target, th.tensor([4.0, 2.0]))
    assert weighted == pytest.approx((4 * 0.25 + 0.04 + 0.25 + 2 * 0.09) / 2)
    with pytest.raises(ValueError, match=r"overshoot_weight has shape \(3,\); the actions have 2 entries"):
        cloning_loss(mu, target, th.ones(3))


def test_an_overshoot_weight_fits_a_lower_expectile_of_the_labels():
    # one state, labels -1 (brake) a third of the time and 0 otherwise: the plain fit is their mean
    # -1/3; with weight k on overshoots it is -p k / (p k + 1 - p) = -2/3 for k = 4
    target = th.tensor([[-1.0], [0.0], [0.0]])
    for k, expected in ((1.0, -1.0 / 3.0), (4.0, -2.0 / 3.0)):
        m = th.zeros(1, requires_grad=True)
        optimiser = th.optim.SGD([m], lr=0.1)
        for _ in range(500):
            optimiser.zero_grad()
            cloning_loss(m.expand(3, 1), target, th.tensor([k])).backward()
            optimiser.step()
        assert float(m.detach()) == pytest.approx(expected, abs=1e-4)


def test_the_overshoot_weight_pulls_the_policy_below_the_labels():
    def run(weight) -> float:
        model = _model(2, cost_budget=0.7, cost_gradient_scope="state", demonstration_weight=50.0,
                       demonstration_overshoot_weight=weight, policy_delay=1, actor_learning_rate=3e-3)  # fmt: skip
        add_demonstrations(model, 200, env_kwargs={"config": CONFIG})
        model.learn(600)
        obs, act = model.demonstrations
        with th.no_grad():
            return float((model.actor(obs, deterministic=True) - act)[:, 0].mean())

    plain, weighted = run(1.0), run([20.0, 1.0])
    assert weighted < plain - 0.1  # below the driver's longitudinal labels on average (-0.21 against -0.05)


def test_an_overshoot_weight_of_one_is_the_plain_cloning_term():
    def run(weight) -> list[th.Tensor]:
        model = _model(1, cost_budget=0.7, demonstration_weight=5.0, demonstration_overshoot_weight=weight)
        add_demonstrations(model, 60, env_kwargs={"config": CONFIG})
        model.learn(30)
        return [p.detach().clone() for p in model.actor.parameters()]

    for x, y in zip(run(1.0), run([1.0, 1.0])):
        assert th.equal(x, y)


@pytest.mark.parametrize("bad", [0.0, -1.0, float("inf"), True, "4", [4.0], [4.0, 1.0, 1.0], [4.0, None]])
def test_a_bad_overshoot_weight_is_refused(bad):
    with pytest.raises(ValueError, match=r"demonstration_overshoot_weight must be a finite number > 0 or 2 of them"):
        _model(1, demonstration_overshoot_weight=bad)


def test_dart_noise_drives_the_noisy_action_and_clones_the_drivers_own():
    sigma = (0.3, 0.05)
    model = _model(2, cost_budget=0.7, cost_gradient_scope="state")
    add_demonstrations(model, 60, env_kwargs={"config": CONFIG}, seed=123, action_noise=list(sigma))
    labels = model.demonstrations[1].numpy().reshape(30, 2, 2)
    driven = model.replay_buffer.actions[:30]
    noise = driven - labels
    assert np.all(np.abs(driven) <= 1.0)
    inside = np.abs(driven) < 1.0  # not clipped
    for k in range(2):
        assert 0.5 * sigma[k] < noise[..., k][inside[..., k]].std() < 1.5 * sigma[k]
    # the same scenes driven by hand with the stored (noisy) actions: the driver's own action in
    # every state reached is the label, and the buffer holds the states reached
    for i in range(2):
        env = gym.make("multilane-v0", config=CONFIG)
        driver = make_scripted_driver("idm", env, follow_reference=True)
        obs, _ = env.reset(seed=123 + i)
        for t in range(30):
            np.testing.assert_allclose(model.replay_buffer.observations[t, i], obs, rtol=1e-5, atol=1e-6)
            label = model.policy.scale_action(np.asarray(driver(), dtype=np.float32))
            np.testing.assert_allclose(labels[t, i], label, rtol=1e-5, atol=1e-6)
            obs, *_ = env.step(model.policy.unscale_action(driven[t, i]))


def test_no_noise_is_the_drivers_action_as_it_is():
    runs = []
    for noise in (0.0, [0.0, 0.0]):
        model = _model(1)
        add_demonstrations(model, 20, env_kwargs={"config": CONFIG}, seed=7, action_noise=noise)
        runs.append(model.replay_buffer.actions[:20].copy())
        np.testing.assert_array_equal(model.replay_buffer.actions[:20, 0], model.demonstrations[1].numpy())
    np.testing.assert_array_equal(runs[0], runs[1])


@pytest.mark.parametrize("bad", [-0.1, float("nan"), float("inf"), True, "0.3", [0.3], [0.3, 0.1, 0.1], [0.3, "x"]])
def test_a_bad_demonstration_noise_is_refused(bad):
    with pytest.raises(ValueError, match=r"demonstration action noise must be a finite number >= 0 or 2 of them"):
        add_demonstrations(_model(1), 10, env_kwargs={"config": CONFIG}, action_noise=bad)

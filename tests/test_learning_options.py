"""Options of the learning issue: actor importance weights, the critic-step target schedule, DSACLag's loss."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch as th

import sb3_dsach
from sb3_dsach import DSAC, DSACH, DSACLag
from sb3_dsach.replay.prioritized import HierarchicalPrioritizedReplayBuffer
from sb3_dsach.wrappers import CostWrapper, PendulumCost

SMALL = dict(
    policy_kwargs=dict(net_arch=[32, 32]), learning_starts=64, batch_size=32, buffer_size=1_000, seed=0
)


def pendulum():
    return CostWrapper(gym.make("Pendulum-v1", max_episode_steps=50), PendulumCost(limit=1.0))


@pytest.fixture(scope="module")
def trained() -> DSACH:
    th.set_num_threads(1)
    model = DSACH(
        "MlpPolicy", pendulum(), replay_buffer_class=HierarchicalPrioritizedReplayBuffer,
        replay_buffer_kwargs=dict(default_event="normal"), **SMALL,
    )  # fmt: skip
    model.learn(200)
    return model


def test_dsach_actor_gradients_with_weights_are_the_weighted_objective(trained):
    obs = trained.replay_buffer.sample(32).observations
    w = th.rand(32) + 0.1
    w = w / w.mean()
    alpha = trained._ent_coef()
    th.manual_seed(3)
    g_r, g_c, _, _ = trained.actor_gradients(obs, alpha, weights=w)
    th.manual_seed(3)  # the same reparameterised actions
    actions, log_prob = trained.actor.action_log_prob(obs)
    params = list(trained.actor.parameters())
    loss_r = (w * (alpha * log_prob - trained.policy.reward_value(obs, actions))).mean()
    loss_c = (w * trained.policy.cost_value(obs, actions)).mean()
    ref_r = th.cat([g.reshape(-1) for g in th.autograd.grad(loss_r, params, retain_graph=True)])
    ref_c = th.cat([g.reshape(-1) for g in th.autograd.grad(loss_c, params)])
    th.testing.assert_close(g_r, ref_r)
    th.testing.assert_close(g_c, ref_c)
    # weights that are all 1 give the unweighted gradients exactly
    th.manual_seed(4)
    u_r, u_c, _, _ = trained.actor_gradients(obs, alpha)
    th.manual_seed(4)
    o_r, o_c, _, _ = trained.actor_gradients(obs, alpha, weights=th.ones(32))
    assert th.equal(u_r, o_r) and th.equal(u_c, o_c)


def test_the_actor_uses_the_batch_weights_normalised_to_mean_one(trained):
    batch = trained.replay_buffer.sample(32)
    w = trained._actor_weights(batch)
    raw = batch.weights.reshape(-1)
    th.testing.assert_close(w, raw / raw.mean())
    assert float(w.mean()) == pytest.approx(1.0, abs=1e-6)
    trained.actor_importance_weights = False
    try:
        assert trained._actor_weights(batch) is None
    finally:
        trained.actor_importance_weights = True


def test_dsac_actor_loss_is_importance_weighted():
    model = DSAC("MlpPolicy", pendulum(), **SMALL)
    obs = th.randn(16, 3)
    w = th.linspace(0.2, 1.8, 16)
    alpha = th.tensor(0.1)
    state = {k: v.clone() for k, v in model.actor.state_dict().items()}
    th.manual_seed(5)
    logs = model._actor_step(obs, alpha, w)
    model.actor.load_state_dict(state)
    th.manual_seed(5)
    actions, log_prob = model.actor.action_log_prob(obs)
    expected = (w * (alpha * log_prob - model.policy.reward_value(obs, actions))).mean()
    assert float(logs["actor_loss_reward"]) == pytest.approx(float(expected.detach()), rel=1e-5)


@pytest.mark.parametrize("schedule", ["actor", "critic"])
def test_target_update_schedule(schedule):
    model = DSAC("MlpPolicy", pendulum(), tau=1.0, policy_delay=2, target_update_schedule=schedule, **SMALL)
    model.learn(64)  # fill past learning_starts, no update yet
    critic_before = [p.clone() for p in model.critic_target.parameters()]
    actor_before = [p.clone() for p in model.actor_target.parameters()]
    model.train(1, 32)  # one critic step, no actor step (policy_delay 2)
    moved = not all(th.equal(a, b) for a, b in zip(critic_before, model.critic_target.parameters()))
    assert moved == (schedule == "critic")
    if schedule == "critic":  # tau = 1: the target is the critic
        for a, b in zip(model.critic.parameters(), model.critic_target.parameters()):
            assert th.equal(a, b)
    assert all(th.equal(a, b) for a, b in zip(actor_before, model.actor_target.parameters()))
    model.train(1, 32)  # the actor step: the actor target follows in both schedules
    for a, b in zip(model.actor.parameters(), model.actor_target.parameters()):
        assert th.equal(a, b)
    with pytest.raises(ValueError, match="target_update_schedule must be one of"):
        DSAC("MlpPolicy", pendulum(), target_update_schedule="often", **SMALL)
    with pytest.raises(ValueError, match="actor_importance_weights must be True or False, got 1"):
        DSAC("MlpPolicy", pendulum(), actor_importance_weights=1, **SMALL)


@pytest.mark.parametrize("schedule", ["actor", "critic"])
@pytest.mark.parametrize("interval", [1, 2])
def test_target_updates_count_and_tau_under_each_schedule(monkeypatch, schedule, interval):
    import sb3_dsach.dsac.dsac as dsac_module

    model = DSAC(
        "MlpPolicy", pendulum(), tau=0.3, policy_delay=3, target_update_interval=interval,
        target_update_schedule=schedule, **SMALL,
    )  # fmt: skip
    model.learn(64)  # fill past learning_starts
    critic_ids = {id(p) for p in model.critic_target.parameters()}
    actor_ids = {id(p) for p in model.actor_target.parameters()}
    calls = []

    def spy(params, target_params, tau):
        ids = {id(p) for p in target_params}
        calls.append((bool(ids & critic_ids), bool(ids & actor_ids), tau))

    monkeypatch.setattr(dsac_module, "polyak_update", spy)
    model._n_updates = model._n_actor_updates = 0
    model.train(12, 32)  # 12 critic steps, 4 actor steps
    critic_moves = sum(c for c, _, _ in calls)
    actor_moves = sum(a for _, a, _ in calls)
    assert {tau for *_, tau in calls} == {0.3}
    assert actor_moves == 4 // interval  # the actor target moves with the actor, both schedules
    assert critic_moves == (12 // interval if schedule == "critic" else 4 // interval)


@pytest.mark.parametrize("scale_entropy", [False, True])
def test_dsaclag_divides_only_the_q_terms_by_one_plus_lambda(scale_entropy):
    model = DSACLag("MlpPolicy", pendulum(), lagrangian_init=9.0, scale_entropy=scale_entropy, **SMALL)
    th.manual_seed(6)
    logs = model._actor_step(th.randn(16, 3), th.tensor(0.5))
    entropy, reward, cost = (
        float(logs[k]) for k in ("actor_loss_entropy", "actor_loss_reward", "actor_loss_cost")
    )
    assert abs(entropy) > 1e-3  # the entropy term matters in this check
    if scale_entropy:
        expected = (reward + 9.0 * cost) / 10.0
    else:
        expected = entropy + (reward - entropy + 9.0 * cost) / 10.0
    assert float(logs["actor_loss"]) == pytest.approx(expected, rel=1e-5)
    with pytest.raises(ValueError, match="scale_entropy must be True or False"):
        DSACLag("MlpPolicy", pendulum(), scale_entropy="yes", **SMALL)


def test_paper_configs_pin_the_old_replay_and_new_models_get_the_fixed_one():
    from sb3_dsach.workflow.training import prepare_hyperparams, read_hyperparams
    from sb3_dsach.zoo_configs import conf_file

    for algo in ("dsach", "dsac", "dsaclag"):
        kwargs = prepare_hyperparams(read_hyperparams(conf_file(algo), "multilane-v0")).algo_kwargs
        assert kwargs["replay_buffer_kwargs"] == dict(
            priority_indicator="squared_td", priority_exponent=1.0, type_share_exponent=0.5,
            importance_exponent=0.4, importance_exponent_final=None,
        )  # fmt: skip
        assert kwargs["actor_importance_weights"] is False
    model = DSACH("MlpPolicy", pendulum(), replay_buffer_class=HierarchicalPrioritizedReplayBuffer, **SMALL)
    buf = model.replay_buffer
    assert (buf.priority_indicator, buf.priority_exponent, buf.importance_exponent_final) == (
        "abs_td",
        0.6,
        1.0,
    )
    assert model.actor_importance_weights is True and model.target_update_schedule == "actor"


def test_learn_anneals_beta_with_the_training_progress():
    model = DSACH(
        "MlpPolicy", pendulum(), replay_buffer_class=HierarchicalPrioritizedReplayBuffer,
        replay_buffer_kwargs=dict(default_event="normal"), **SMALL,
    )  # fmt: skip
    model.learn(400)
    # the last train() call ran near the end of the 400 steps: beta close to 1
    assert 0.9 < model.replay_buffer.importance_exponent <= 1.0
    assert np.isfinite(model.logger.name_to_value["train/critic_loss"])


def test_tuned_entry_is_the_paper_entry_with_the_fixes_and_is_found_by_name():
    import yaml

    from sb3_dsach.workflow.training import prepare_hyperparams, read_hyperparams, resolve_conf_file
    from sb3_dsach.workflow.zoo import with_bundled_conf_file
    from sb3_dsach.zoo_configs import bundled_algorithms, conf_file

    paper = yaml.safe_load(conf_file("dsach").read_text())["multilane-v0"]
    tuned = yaml.safe_load(conf_file("dsach_tuned").read_text())["multilane-v0"]
    changed = {key for key in paper.keys() | tuned.keys() if paper.get(key, "absent") != tuned.get(key, "absent")}
    assert changed == {
        "cost_budget", "normalize_cost", "replay_buffer_kwargs", "actor_importance_weights",
        "target_update_schedule",
    }  # fmt: skip
    # found by name by both trainers, and not taken for an algorithm
    assert resolve_conf_file("dsach_tuned") == conf_file("dsach_tuned")
    assert with_bundled_conf_file(["--conf-file", "dsach_tuned"], "dsach") == [
        "--conf-file",
        str(conf_file("dsach_tuned")),
    ]
    assert with_bundled_conf_file(["--conf-file=dsach_tuned"], "dsach") == [f"--conf-file={conf_file('dsach_tuned')}"]
    assert bundled_algorithms() == ["dsac", "dsach", "dsaclag", "sac"]
    from sb3_dsach.zoo_configs import bundled_by_name

    assert bundled_by_name("dsach_tuned") == conf_file("dsach_tuned")
    for not_a_name in ("dsach_tuned.yml", "configs/dsach_tuned", "", "nope"):
        assert bundled_by_name(not_a_name) is None
    with pytest.raises(ValueError, match="--conf-file 'dsach_tunned' is neither a file nor a bundled config"):
        resolve_conf_file("dsach_tunned")
    # the model it builds: the fixed replay, the budget, critic-step targets
    kwargs = prepare_hyperparams(read_hyperparams(conf_file("dsach_tuned"), "multilane-v0")).algo_kwargs
    kwargs = {**kwargs, "buffer_size": 64, "learning_starts": 64, "policy_kwargs": dict(net_arch=[16])}
    model = DSACH(env=pendulum(), **kwargs)
    buf = model.replay_buffer
    assert isinstance(buf, HierarchicalPrioritizedReplayBuffer)
    assert (buf.priority_indicator, buf.priority_exponent, buf.type_share_exponent) == ("abs_td", 0.6, 0.9)
    assert (model.cost_budget, model.normalize_cost, model.target_update_schedule) == (0.1, True, "critic")
    assert model.actor_importance_weights is True and model.harmonic_rho == 0.9 and model.policy_delay == 2


def test_safe_gap_entry_is_the_tuned_entry_with_the_env_cost_term_on():
    import yaml

    from sb3_dsach.workflow.training import prepare_hyperparams, read_hyperparams, resolve_conf_file
    from sb3_dsach.zoo_configs import conf_file

    tuned = yaml.safe_load(conf_file("dsach_tuned").read_text())["multilane-v0"]
    safe_gap = yaml.safe_load(conf_file("dsach_safe_gap").read_text())["multilane-v0"]
    changed = {key for key in tuned.keys() | safe_gap.keys() if tuned.get(key, "absent") != safe_gap.get(key, "absent")}
    assert changed == {"env_kwargs"}
    setup = prepare_hyperparams(read_hyperparams(resolve_conf_file("dsach_safe_gap"), "multilane-v0"))
    assert setup.env_kwargs == {"config": {"cost_weights": {"rho_sg": 5.0}}}
    env = gym.make("multilane-v0", **setup.env_kwargs)
    assert env.unwrapped.config["cost_weights"]["rho_sg"] == 5.0
    assert "c_safe_gap" in env.reset(seed=0)[1]["cost_terms"]


def test_demonstrations_entry_is_the_safe_gap_entry_with_the_shipped_agents_settings():
    import json

    import yaml

    from sb3_dsach.workflow.registry import algorithm_class
    from sb3_dsach.workflow.training import prepare_hyperparams, read_hyperparams, resolve_conf_file
    from sb3_dsach.zoo_configs import conf_file

    safe_gap = yaml.safe_load(conf_file("dsach_safe_gap").read_text())["multilane-v0"]
    entry = yaml.safe_load(conf_file("dsach_demonstrations").read_text())["multilane-v0"]
    changed = {key for key in safe_gap.keys() | entry.keys() if safe_gap.get(key, "absent") != entry.get(key, "absent")}
    assert changed == {"cost_budget", "cost_gradient_scope", "demonstration_weight", "demonstration_overshoot_weight", "env_kwargs"}
    card = json.loads((Path(sb3_dsach.__file__).parent / "pretrained" / "dsach_multilane.json").read_text())["hyperparams"]
    assert all(entry[key] == card[key] for key in changed - {"env_kwargs"})
    setup = prepare_hyperparams(read_hyperparams(resolve_conf_file("dsach_demonstrations"), "multilane-v0"))
    assert setup.env_kwargs == {"config": {"conflict_observation": True, "cost_weights": {"rho_sg": 60.0, "d_sg": 30.0}}}
    kwargs = {**setup.algo_kwargs, "buffer_size": 64, "learning_starts": 64, "policy_kwargs": dict(net_arch=[16])}
    model = algorithm_class("dsach")(env=gym.make("multilane-v0", **setup.env_kwargs), device="cpu", **kwargs)
    assert (model.cost_budget, model.cost_gradient_scope, model.demonstration_weight) == (0.7, "state", 20.0)
    assert model.observation_space.shape == (98,)


@pytest.mark.parametrize("base", ["dsac", "dsaclag"])
def test_tuned_baseline_entries_share_the_tuned_dsach_fixes(base):
    import yaml

    from sb3_dsach.workflow.registry import algorithm_class
    from sb3_dsach.workflow.training import prepare_hyperparams, read_hyperparams, resolve_conf_file
    from sb3_dsach.zoo_configs import conf_file

    paper = yaml.safe_load(conf_file(base).read_text())["multilane-v0"]
    tuned = yaml.safe_load(conf_file(f"{base}_tuned").read_text())["multilane-v0"]
    dsach_tuned = yaml.safe_load(conf_file("dsach_tuned").read_text())["multilane-v0"]
    changed = {key for key in paper.keys() | tuned.keys() if paper.get(key, "absent") != tuned.get(key, "absent")}
    assert changed == {"replay_buffer_kwargs", "actor_importance_weights", "target_update_schedule"}
    assert all(tuned[key] == dsach_tuned[key] for key in changed)
    kwargs = prepare_hyperparams(read_hyperparams(resolve_conf_file(f"{base}_tuned"), "multilane-v0")).algo_kwargs
    kwargs = {**kwargs, "buffer_size": 64, "learning_starts": 64, "policy_kwargs": dict(net_arch=[16])}
    model = algorithm_class(base)(env=pendulum(), **kwargs)
    assert model.replay_buffer.priority_indicator == "abs_td" and model.replay_buffer.priority_exponent == 0.6
    assert model.actor_importance_weights is True and model.target_update_schedule == "critic"


def test_omnisafe_lagrangian_entry_is_the_tuned_entry_with_omnisafes_multiplier():
    import yaml

    from sb3_dsach.workflow.training import prepare_hyperparams, read_hyperparams, resolve_conf_file
    from sb3_dsach.zoo_configs import conf_file

    tuned = yaml.safe_load(conf_file("dsaclag_tuned").read_text())["multilane-v0"]
    omnisafe = yaml.safe_load(conf_file("dsaclag_omnisafe").read_text())["multilane-v0"]
    changed = {key for key in tuned.keys() | omnisafe.keys() if tuned.get(key, "absent") != omnisafe.get(key, "absent")}
    assert changed == {"lagrangian_optimizer", "lagrangian_lr", "lagrangian_init", "lagrangian_window"}
    kwargs = prepare_hyperparams(read_hyperparams(resolve_conf_file("dsaclag_omnisafe"), "multilane-v0")).algo_kwargs
    kwargs = {**kwargs, "buffer_size": 64, "learning_starts": 64, "policy_kwargs": dict(net_arch=[16])}
    model = DSACLag(env=pendulum(), **kwargs)
    lam = model.lagrangian
    assert (lam.optimizer, lam.lr, lam.value, model._finished_episode_costs.maxlen) == ("adam", 0.001, 0.001, 50)

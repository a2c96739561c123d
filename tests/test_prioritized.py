import numpy as np
import pytest
from gymnasium import spaces

from sb3_dsach.replay.prioritized import EVENT_TYPES, HierarchicalPrioritizedReplayBuffer

#: the priorities of sb3_dsach <= 0.3 (and of zoo_configs/dsach.yml): pri = delta^2, alpha 1, beta fixed
SQUARED = dict(
    priority_indicator="squared_td", priority_exponent=1.0, type_share_exponent=0.5, importance_exponent_final=None
)
OBS = spaces.Box(-1, 1, (3,), np.float32)
ACT = spaces.Box(-1, 1, (2,), np.float32)


def make_buffer(events, size=None, **kwargs):
    buf = HierarchicalPrioritizedReplayBuffer(size or len(events), OBS, ACT, device="cpu", **kwargs)
    for i, event in enumerate(events):
        obs = np.full((1, 3), i, np.float32)
        buf.add(obs, obs + 0.5, np.zeros((1, 2)), np.array([float(i)]), np.array([False]), [{"cost": 0.1 * i, "event": event}])
    return buf


def test_rare_events_are_sampled_above_their_buffer_share():
    np.random.seed(0)
    events = ["collision"] * 10 + ["normal"] * 990
    buf = make_buffer(events, type_share_exponent=0.5)
    hits = sum((buf.sample(256).rewards.numpy().ravel() < 10).sum() for _ in range(40))
    share = hits / (40 * 256)
    # equal priorities, kappa = 0.5: P(collision) = sqrt(10) / (sqrt(10) + sqrt(990)) ~ 0.091 vs share 0.01
    assert share == pytest.approx(np.sqrt(10) / (np.sqrt(10) + np.sqrt(990)), abs=0.015)
    assert share > 5 * 0.01
    # the default kappa = 0.9: 10^0.9 / (10^0.9 + 990^0.9) ~ 0.016, 1.6x the share
    buf = make_buffer(events)
    np.testing.assert_allclose(buf.type_probabilities()[2], 10**0.9 / (10**0.9 + 990**0.9), rtol=1e-9)


def test_type_share_exponent_one_is_flat_prioritized_replay():
    buf = make_buffer(["collision"] * 10 + ["normal"] * 90, type_share_exponent=1.0)
    np.testing.assert_allclose(buf.type_probabilities(), [0.9, 0.0, 0.1, 0.0])


def test_priorities_change_sampling_within_a_type():
    np.random.seed(1)
    buf = make_buffer(["normal"] * 100, **SQUARED)
    buf.update_priorities(np.arange(100), np.r_[np.full(99, 1e-3), 10.0])  # slot 99 dominates
    rewards = np.concatenate([buf.sample(256).rewards.numpy().ravel() for _ in range(10)])
    assert np.mean(rewards == 99.0) > 0.9


def test_default_priority_is_the_absolute_td_error_to_the_power_0_6():
    np.random.seed(1)
    buf = make_buffer(["normal"] * 100, priority_eps=1e-12)
    td_squared = np.r_[np.full(99, 1e-3), 10.0]
    buf.update_priorities(np.arange(100), td_squared)
    expected = np.sqrt(td_squared) ** 0.6
    np.testing.assert_allclose(buf.trees[0][np.arange(100)], expected, rtol=1e-9)
    rewards = np.concatenate([buf.sample(256).rewards.numpy().ravel() for _ in range(20)])
    share = expected[-1] / expected.sum()  # about 0.10 (it was 0.99 with delta^2)
    assert np.mean(rewards == 99.0) == pytest.approx(share, abs=0.02)


def test_beta_is_annealed_from_its_initial_to_its_final_value():
    buf = make_buffer(["normal"] * 4, importance_exponent=0.4)
    assert buf.importance_exponent == 0.4 and buf.importance_exponent_final == 1.0
    buf.set_training_progress(0.5)
    assert buf.importance_exponent == pytest.approx(0.7)
    buf.set_training_progress(2.0)  # clipped to the end of training
    assert buf.importance_exponent == pytest.approx(1.0)
    buf.set_training_progress(0.0)
    assert buf.importance_exponent == pytest.approx(0.4)
    # the sampled weights use the annealed beta: (N P(i))^-beta over the batch's largest, P from the tree
    buf.update_priorities(np.arange(4), np.array([1.0, 2.0, 4.0, 8.0]))
    leaves = buf.trees[0][np.arange(4)]
    p_i = leaves / leaves.sum()
    for progress, beta in ((0.0, 0.4), (1.0, 1.0)):
        buf.set_training_progress(progress)
        np.random.seed(5)
        batch = buf.sample(64)
        expected = (4 * p_i[batch.indices]) ** -beta
        np.testing.assert_allclose(batch.weights.numpy().ravel(), expected / expected.max(), rtol=1e-5)
    assert len(set(batch.indices)) == 4
    fixed = make_buffer(["normal"] * 4, **SQUARED)
    fixed.set_training_progress(0.9)
    assert fixed.importance_exponent == 0.4
    with pytest.raises(ValueError, match="importance_exponent_final must lie in \\[0, 1\\] or be None, got 1.5"):
        make_buffer(["normal"], importance_exponent_final=1.5)
    with pytest.raises(ValueError, match="priority_indicator must be one of"):
        make_buffer(["normal"], priority_indicator="td")


def test_a_buffer_pickled_before_the_options_loads_with_its_old_priorities():
    import pickle

    buf = make_buffer(["normal"] * 4)
    for name in ("priority_indicator", "importance_exponent_initial", "importance_exponent_final"):
        del buf.__dict__[name]
    old = pickle.loads(pickle.dumps(buf))
    assert old.priority_indicator == "squared_td" and old.importance_exponent_final is None
    old.set_training_progress(1.0)
    assert old.importance_exponent == 0.4


def test_importance_weights_on_hand_made_buffer():
    np.random.seed(2)
    buf = make_buffer(
        ["normal", "normal", "collision", "braking"], priority_eps=1e-12, **{**SQUARED, "importance_exponent": 0.5}
    )
    buf.update_priorities(np.arange(4), np.array([1.0, 3.0, 2.0, 2.0]))
    # counts n = (2, 1, 1, 0), sums S = (4, 2, 2, 0), mean priorities (2, 2, 2): P(k) ∝ n^0.5 * 2
    p_type = np.array([np.sqrt(2), 1.0, 1.0]) / (np.sqrt(2) + 2)
    np.testing.assert_allclose(buf.type_probabilities(), [p_type[0], p_type[2], p_type[1], 0.0], rtol=1e-9)
    p_i = np.array([p_type[0] * 1 / 4, p_type[0] * 3 / 4, p_type[1], p_type[2]])
    expected = (4 * p_i) ** -0.5
    batch = buf.sample(64)
    slots = batch.indices
    assert set(slots) == {0, 1, 2, 3}
    w = batch.weights.numpy().ravel()
    np.testing.assert_allclose(w, expected[slots] / expected[slots].max(), rtol=1e-5)
    # the batch carries the costs and rewards of the slots it names
    np.testing.assert_allclose(batch.rewards.numpy().ravel(), slots.astype(np.float32))
    np.testing.assert_allclose(batch.costs.numpy().ravel(), 0.1 * slots, rtol=1e-5)


def test_overwritten_slots_leave_their_type():
    buf = make_buffer(["collision"] * 3 + ["normal"] * 5, size=4)
    # the 4 slots now hold normal transitions only
    assert buf.type_counts.tolist() == [4, 0, 0, 0]
    assert buf.trees[EVENT_TYPES.index("collision")].total == 0.0
    np.testing.assert_allclose(buf.type_probabilities(), [1, 0, 0, 0])
    assert np.all(buf.sample(32).rewards.numpy() >= 4)


def test_new_transitions_enter_with_max_priority():
    buf = make_buffer(["normal"] * 2, size=4, **SQUARED)
    buf.update_priorities(np.array([0]), np.array([50.0]))
    buf.add(np.zeros((1, 3)), np.zeros((1, 3)), np.zeros((1, 2)), np.zeros(1), np.array([False]), [{"cost": 0.0, "event": "normal"}])
    assert buf.trees[0][np.array([2])][0] == pytest.approx(50.0)


def test_bad_input_is_reported():
    buf = make_buffer(["normal"], size=4)
    obs = np.zeros((1, 3))
    with pytest.raises(KeyError, match="event"):
        buf.add(obs, obs, np.zeros((1, 2)), np.zeros(1), np.array([False]), [{"cost": 0.0}])
    with pytest.raises(ValueError, match="'crash'"):
        buf.add(obs, obs, np.zeros((1, 2)), np.zeros(1), np.array([False]), [{"cost": 0.0, "event": "crash"}])
    with pytest.raises(ValueError, match="finite"):
        buf.update_priorities(np.array([0]), np.array([np.nan]))
    with pytest.raises(ValueError, match="type_share_exponent"):
        make_buffer(["normal"], type_share_exponent=2.0)
    with pytest.raises(ValueError, match="empty"):
        HierarchicalPrioritizedReplayBuffer(4, OBS, ACT, device="cpu").sample(2)
    lenient = make_buffer(["normal"], size=4, default_event="normal")
    lenient.add(obs, obs, np.zeros((1, 2)), np.zeros(1), np.array([False]), [{"cost": 0.0}])
    assert lenient.type_counts[0] == 2


def test_a_refused_add_leaves_a_full_buffer_as_it_was():
    buf = make_buffer(["collision", "normal", "normal", "braking"], size=4)
    counts, totals = buf.type_counts.copy(), [tree.total for tree in buf.trees]
    obs = np.zeros((1, 3))
    for bad in ({"event": "normal"}, {"event": "normal", "cost": float("nan")}):
        with pytest.raises((KeyError, ValueError), match="cost"):
            buf.add(obs, obs, np.zeros((1, 2)), np.zeros(1), np.array([False]), [bad])
        assert buf.type_counts.tolist() == counts.tolist() and buf.pos == 0
        assert [tree.total for tree in buf.trees] == totals
    # the next good add overwrites slot 0 (the collision) once
    buf.add(obs, obs, np.zeros((1, 2)), np.zeros(1), np.array([False]), [{"cost": 0.0, "event": "normal"}])
    assert buf.type_counts.tolist() == [3, 1, 0, 0] and buf.trees[EVENT_TYPES.index("collision")].total == 0.0  # normal, braking


def test_multiple_envs_slots_map_to_env_columns():
    np.random.seed(3)
    buf = HierarchicalPrioritizedReplayBuffer(8, OBS, ACT, device="cpu", n_envs=2)
    for t in range(4):
        obs = np.array([[t, 0, 0], [t, 1, 0]], np.float32)
        infos = [{"cost": 0.0, "event": "normal"}, {"cost": 1.0, "event": "collision"}]
        buf.add(obs, obs, np.zeros((2, 2)), np.array([t, 10 + t]), np.array([False, False]), infos)
    batch = buf.sample(128)
    env_col = batch.observations.numpy()[:, 1]
    np.testing.assert_array_equal(env_col == 1, batch.costs.numpy().ravel() == 1.0)
    np.testing.assert_array_equal(batch.rewards.numpy().ravel() >= 10, env_col == 1)


@pytest.mark.parametrize("algo_name", ["DSAC", "DSACH", "DSACLag"])
def test_algorithms_train_with_hierarchical_replay_and_refresh_priorities(algo_name, tmp_path):
    import gymnasium as gym

    import sb3_dsach

    algo = getattr(sb3_dsach, algo_name)
    env = gym.make("multilane-v0")
    model = algo(
        "MlpPolicy",
        env,
        replay_buffer_class=HierarchicalPrioritizedReplayBuffer,
        policy_kwargs=dict(net_arch=[32, 32]),
        learning_starts=100,
        batch_size=64,
        buffer_size=1_000,
        train_freq=10,
        seed=0,
    )
    model.learn(400)
    buf = model.replay_buffer
    assert isinstance(buf, HierarchicalPrioritizedReplayBuffer)
    assert buf.type_counts.sum() == 400
    leaves = np.concatenate([tree[np.arange(buf.pos)] for tree in buf.trees]).reshape(len(EVENT_TYPES), -1).sum(0)
    # sampled transitions got their TD-error priority, so priorities are no longer all equal
    assert np.unique(np.round(leaves, 8)).size > 10
    model.save_replay_buffer(tmp_path / "buffer")
    model.load_replay_buffer(tmp_path / "buffer")
    restored = model.replay_buffer
    np.testing.assert_array_equal(restored.trees[0].tree, buf.trees[0].tree)
    assert restored.type_counts.tolist() == buf.type_counts.tolist()


def test_a_critic_step_weights_its_loss_and_refreshes_the_sampled_slots_from_the_reward_twins(monkeypatch):
    import gymnasium as gym

    import sb3_dsach.dsac.dsac as dsac_module
    from sb3_dsach import DSACH
    from sb3_dsach.wrappers import PendulumCostWrapper

    model = DSACH(
        "MlpPolicy",
        PendulumCostWrapper(gym.make("Pendulum-v1")),
        replay_buffer_class=HierarchicalPrioritizedReplayBuffer,
        replay_buffer_kwargs={"default_event": "normal"},
        policy_kwargs=dict(net_arch=[16]),
        learning_starts=50,
        batch_size=16,
        buffer_size=500,
        seed=0,
        device="cpu",
    )
    model.learn(150)  # the priorities differ by now, so do the importance weights
    buf, seen = model.replay_buffer, {}
    sample, loss, update = buf.sample, dsac_module.dsac_t_critic_loss, buf.update_priorities

    def spy_sample(*args, **kwargs):
        seen["batch"] = sample(*args, **kwargs)
        return seen["batch"]

    def spy_loss(mean, std, target_q, *args, **kwargs):
        seen["mean"], seen["target_q"], seen["weights"] = mean.detach().clone(), target_q, kwargs["weights"]
        return loss(mean, std, target_q, *args, **kwargs)

    def spy_update(indices, td_squared):
        seen["indices"], seen["td_squared"] = np.asarray(indices), td_squared
        return update(indices, td_squared)

    monkeypatch.setattr(buf, "sample", spy_sample)
    monkeypatch.setattr(dsac_module, "dsac_t_critic_loss", spy_loss)
    monkeypatch.setattr(buf, "update_priorities", spy_update)
    model.train(gradient_steps=1, batch_size=16)
    batch = seen["batch"]
    weights = batch.weights.reshape(-1)
    assert weights.std() > 0  # not a uniform batch
    np.testing.assert_array_equal(seen["weights"].numpy(), weights.numpy())  # the critic loss is weighted
    np.testing.assert_array_equal(seen["indices"], batch.indices)  # the sampled slots get the refresh
    # the indicator: the squared TD error of the reward twins only (DSACH's cost twins are left out)
    r = model.policy.reward_members
    target = np.broadcast_to(seen["target_q"].numpy(), seen["mean"].shape)
    by_hand = ((seen["mean"].numpy()[r] - target[r]) ** 2).mean(axis=0)
    np.testing.assert_allclose(seen["td_squared"].numpy(), by_hand, rtol=1e-5)
    all_twins = ((seen["mean"].numpy() - target) ** 2).mean(axis=0)
    assert not np.allclose(by_hand, all_twins)
    # each slot is in one type's tree; a slot drawn twice keeps its last draw's value
    last = {int(slot): i for i, slot in enumerate(batch.indices)}
    slots, rows = np.array(list(last)), np.array(list(last.values()))
    leaves = sum(tree[slots] for tree in buf.trees)
    np.testing.assert_allclose(leaves, (np.sqrt(by_hand[rows]) + buf.priority_eps) ** 0.6, rtol=1e-5)


def test_new_transitions_enter_with_the_largest_priority_in_priority_units():
    buf = make_buffer(["normal"] * 2, size=4)  # |delta|^0.6
    buf.update_priorities(np.array([0]), np.array([2500.0]))  # delta^2 = 2500: |delta| = 50
    assert buf.max_priority == pytest.approx((50.0 + buf.priority_eps) ** 0.6)
    buf.update_priorities(np.array([0]), np.array([1.0]))  # the slot falls, the running max stays
    buf.add(np.zeros((1, 3)), np.zeros((1, 3)), np.zeros((1, 2)), np.zeros(1), np.array([False]), [{"cost": 0.0, "event": "normal"}])
    assert buf.trees[0][np.array([2])][0] == pytest.approx(50.0**0.6, rel=1e-6)

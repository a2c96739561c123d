"""The (observation, action) pairs a model sees and chooses, episode by episode of the evaluation.

Used by ``precrash_critics.py`` (the critics' action values before each crash) and
``cost_value_quantiles.py`` (``Q_c`` over every driving step)::

    env = make_env("multilane-v0", evaluation_config())
    for records, pairs in recorded_episodes(model, env, held_out_seeds(10, 11_000_000)):
        ...  # records: rollout_episode's per-step records; pairs: [(obs, action), ...], one per step
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator

import numpy as np

from sb3_dsach.workflow.evaluation.rollout import rollout_episode
from sb3_dsach.workflow.reference_selection import ReferenceSelector


def recorded_episodes(
    model, env, seeds: Iterable[int]
) -> Iterator[tuple[list[dict], list[tuple[np.ndarray, np.ndarray]]]]:
    """Roll out ``model`` as ``evaluate`` does (deterministic policy, reference selection) on each seed.

    Yields per episode its records and the (observation, action) pair of every step, the
    observation as the policy saw it (after reference selection), both as float32 copies.
    """
    selector = ReferenceSelector(model, 10, 0.01, None)
    pairs: list[tuple[np.ndarray, np.ndarray]] = []

    def agent(obs):
        action = model.predict(obs, deterministic=True)[0]
        pairs.append((np.array(obs, dtype=np.float32), np.array(action, dtype=np.float32)))
        return action

    for episode, seed in enumerate(seeds):
        records = rollout_episode(env, agent, seed, episode, selector)
        yield records, pairs[:]
        pairs.clear()

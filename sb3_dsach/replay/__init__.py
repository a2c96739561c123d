"""Replay buffers that keep each transition's cost and event: uniform and hierarchical prioritized."""

from sb3_dsach.replay.cost_buffers import CostDictReplayBuffer, CostReplayBuffer, CostReplayBufferSamples
from sb3_dsach.replay.prioritized import HierarchicalPrioritizedReplayBuffer

__all__ = ["CostDictReplayBuffer", "CostReplayBuffer", "CostReplayBufferSamples", "HierarchicalPrioritizedReplayBuffer"]

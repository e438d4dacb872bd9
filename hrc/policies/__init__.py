"""Goal-conditioned hierarchical DQN policies (HRC.md §3)."""

from hrc.policies.config import PolicyConfig
from hrc.policies.hdqn import HierarchicalDQN
from hrc.policies.replay import ReplayBuffer
from hrc.policies.runner import HierarchicalRunner, SampleOutcome

__all__ = ["PolicyConfig", "HierarchicalDQN", "ReplayBuffer", "HierarchicalRunner", "SampleOutcome"]

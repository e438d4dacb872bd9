"""Goal-conditioned hierarchical DQN policies (HRC.md §3).

Names are imported on first use (PEP 562), so that reading a ``PolicyConfig`` — as every
CLI command and the app's cold path do — does not import torch.
"""

from importlib import import_module

_EXPORTS = {
    "PolicyConfig": "hrc.policies.config",
    "HierarchicalDQN": "hrc.policies.hdqn",
    "ReplayBuffer": "hrc.policies.replay",
    "HierarchicalRunner": "hrc.policies.runner",
    "SampleOutcome": "hrc.policies.runner",
}
__all__ = list(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'hrc.policies' has no attribute {name!r}")

"""Causal discovery of the subgoal structure (HRC.md §6): SSD, SSD-L0, SDI, transition
data and the intervention-data collector (HRC.md §3)."""

from hrc.discovery.data import TransitionData, load_npz, save_npz
from hrc.discovery.result import DiscoveryResult, Mechanisms
from hrc.discovery.base import DiscoveryMethod, MIN_ACTIVATIONS
from hrc.discovery.methods import METHOD_NAMES, get_method

__all__ = [
    "TransitionData", "load_npz", "save_npz", "DiscoveryResult", "Mechanisms", "DiscoveryMethod",
    "MIN_ACTIVATIONS", "METHOD_NAMES", "get_method",
    "collect_interventions", "CollectedData",
]


def __getattr__(name):
    # the collector needs hrc.envs; import it lazily so discovery works on files without it
    if name in ("collect_interventions", "CollectedData"):
        from hrc.discovery import collect
        return getattr(collect, name)
    raise AttributeError(name)

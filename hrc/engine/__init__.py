"""The HRC engine: configuration, typed events, Algorithm 1 (docs/method.md §3), checkpoints, run directories.

Names are imported on first use (PEP 562): ``hrc.engine.runs`` and ``hrc.engine.compare``
(read by the app and ``hrc compare``) then load without torch.
"""

from hrc.lazy import lazy_exports

_EVENTS = ("EVENT_TYPES", "Evaluated", "Event", "Finished", "GraphUpdated", "InterventionChosen",
           "InterventionSampled", "SubgoalsTrained", "event_from_dict")
_EXPORTS = {**{name: "hrc.engine.config" for name in ("HRCConfig", "RankingConfig", "RecoveryConfig")},
            "HRCEngine": "hrc.engine.engine", "EngineState": "hrc.engine.state",
            "CandidateStats": "hrc.engine.candidate_stats",
            **{name: "hrc.engine.events" for name in _EVENTS}}
__all__ = list(_EXPORTS)
__getattr__ = lazy_exports(__name__, _EXPORTS)

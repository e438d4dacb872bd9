"""The HRC engine: configuration, typed events, Algorithm 1 (HRC.md §3), checkpoints, run directories."""

from hrc.engine.config import HRCConfig
from hrc.engine.events import (EVENT_TYPES, Evaluated, Event, Finished, GraphUpdated, InterventionChosen,
                               InterventionSampled, SubgoalsTrained, event_from_dict)
from hrc.engine.engine import HRCEngine

__all__ = ["HRCConfig", "HRCEngine", "Event", "InterventionChosen", "InterventionSampled", "GraphUpdated",
           "SubgoalsTrained", "Evaluated", "Finished", "EVENT_TYPES", "event_from_dict"]

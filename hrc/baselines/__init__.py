"""Baselines on the same footing as HRC (same envs, seeds, system-probe units and run files).

* ``cdhrl``   — the engine with SDI discovery and the random rule (:mod:`hrc.baselines.cdhrl`);
* ``ppo``     — flat PPO on the final goal (Stable-Baselines3; :mod:`hrc.baselines.sb3`);
* ``dqn-her`` — flat DQN + Hindsight Experience Replay (Stable-Baselines3);
* ``hac``     — Hierarchical Actor-Critic on the EV goal space (:mod:`hrc.baselines.hac`).

Entry point: :func:`run_baseline` (the ``hrc baseline`` command calls it).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from hrc.baselines.common import BaselineConfig

ALGOS = ("cdhrl", "ppo", "dqn-her", "hac")
"""Valid ``--algo`` names."""


def run_baseline(config: BaselineConfig, out: str | Path | None = None, progress: bool = False) -> dict[str, Any]:
    """Train one baseline; write the run directory ``out`` (curve.csv, summary.json, events.jsonl) if given.

    ``out`` must not already hold a run (nothing is overwritten). ``progress``: show a tqdm bar.
    Returns the summary dict (also written to ``out/summary.json``).
    """
    config.validate()
    if config.algo == "ppo":
        from hrc.baselines.sb3 import train_ppo

        return train_ppo(config, out, progress)
    if config.algo == "dqn-her":
        from hrc.baselines.sb3 import train_dqn_her

        return train_dqn_her(config, out, progress)
    if config.algo == "hac":
        from hrc.baselines.hac import train_hac

        return train_hac(config, out, progress)
    from hrc.baselines.cdhrl import train_cdhrl

    return train_cdhrl(config, out, progress)


__all__ = ["ALGOS", "BaselineConfig", "run_baseline"]

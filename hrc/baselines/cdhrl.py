"""CDHRL (Hu et al., NeurIPS 2022) as a named configuration of the HRC engine.

HRC.md §4: the random ranking rule with SDI causal discovery *is* essentially CDHRL, so this
baseline is not new code: it is :class:`hrc.engine.HRCConfig` with ``rule="random"`` and
``discovery="sdi"``, run by the same engine, counted in the same system probes.
"""

from __future__ import annotations

from typing import Any

CDHRL_SETTINGS = {"rule": "random", "discovery": "sdi"}
"""The two settings that turn HRC into CDHRL."""


def cdhrl_config(**overrides: Any):
    """An ``HRCConfig`` for CDHRL; ``overrides`` set any other engine field (env, goal, seed, budget...).

    Overriding ``rule`` or ``discovery`` is refused: it would no longer be CDHRL.
    """
    from hrc.engine import HRCConfig

    clash = sorted(set(overrides) & set(CDHRL_SETTINGS))
    if clash:
        raise ValueError(f"cdhrl fixes {clash} ({CDHRL_SETTINGS}); use `hrc run` for other rules")
    return HRCConfig(**{**overrides, **CDHRL_SETTINGS})

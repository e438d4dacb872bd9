"""Subcommands of the engine package: ``hrc run`` and ``hrc compare``.

``hrc compare`` is registered by :mod:`hrc.engine.cli_compare`. ``hrc run`` (and ``--resume``)
belongs to the engine developer: add its parser where marked below.
"""

from __future__ import annotations

from hrc.engine import cli_compare


def register(sub) -> None:
    # --- hrc run: the engine developer registers it here (e.g. cli_run.register(sub)) ---
    cli_compare.register(sub)

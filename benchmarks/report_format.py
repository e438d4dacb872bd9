"""Number formats shared by the renderers of benchmarks/report.py and its companions, so every
generated table rounds the same way: counts with thousands separators, probes in millions,
ratios to two decimals, intervals in parentheses."""

from __future__ import annotations

from pathlib import Path


def int_(v) -> str:
    return "—" if v is None else f"{round(v):,}"


def m(v) -> str:
    return "—" if v is None else f"{v / 1e6:.2f} M"


def f2(v) -> str:
    return "—" if v is None else f"{v:.2f}"


def ci(interval, fmt=f2, sep="–") -> str:
    return "" if not interval else f" ({fmt(interval[0]).replace(' M', '')}{sep}{fmt(interval[1])})"


def world_name(spec: str) -> str:
    """A world spec as the tables name it: a file's stem, otherwise the spec itself."""
    kind, _, rest = spec.partition(":")
    if kind in ("recipes", "graph") and rest:
        return Path(rest.split(",")[0]).stem
    return spec


def bold(text: str, on: bool) -> str:
    return f"**{text}**" if on else text


def f1(v) -> str:
    return "—" if v is None else f"{v:.1f}"


def seed_text(seeds: list) -> str:
    if seeds and seeds == list(range(seeds[0], seeds[-1] + 1)) and len(seeds) > 2:
        return f"{seeds[0]}–{seeds[-1]}"
    return ", ".join(str(s) for s in seeds)


def command(data: dict) -> str:
    """The command recorded in the JSON (its provenance record; older files: their "command")."""
    return (data.get("provenance") or {}).get("command") or data.get("command") or "not recorded"

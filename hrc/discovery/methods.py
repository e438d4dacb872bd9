"""The registry of discovery methods: ``get_method("ssd" | "ssd-l0" | "sdi", **options)``."""

from __future__ import annotations

from hrc.discovery.base import DiscoveryMethod

METHOD_NAMES = ("ssd", "ssd-l0", "sdi")


def get_method(name: str, **options) -> DiscoveryMethod:
    """A fresh discovery method by name; ``options`` go to its constructor (e.g. ``seed`` for SDI)."""
    key = str(name).lower()
    if key == "ssd":
        from hrc.discovery.ssd import SSD
        return SSD(**options)
    if key in ("ssd-l0", "ssd_l0", "ssdl0"):
        from hrc.discovery.ssd import SSDL0
        return SSDL0(**options)
    if key == "sdi":
        from hrc.discovery.sdi import SDI
        return SDI(**options)
    raise ValueError(f"unknown discovery method {name!r}; choose one of {', '.join(METHOD_NAMES)}")

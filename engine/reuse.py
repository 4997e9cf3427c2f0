"""Per-process caches of what many runs share: the bridge model (with its modal basis) and the
exact static envelope of a vehicle on it.

A sweep, a study's work units and the explorer's runs ask for the same few bridges and vehicles
again and again; building them once per process is what keeps a speed change down to the time
integration. The cached objects are the ones :func:`engine.bridge.build_bridge_model` and
:func:`engine.factors.static_envelope` return, so the numbers are identical; callers must not
modify them.
"""

from __future__ import annotations

from functools import lru_cache

from .bridge import Bridge, BridgeModel, build_bridge_model
from .factors import StaticEnvelope, static_envelope
from .vehicle import Vehicle


@lru_cache(maxsize=8)
def shared_model(bridge: Bridge) -> BridgeModel:
    """The finite-element model of ``bridge`` (SI units), built once per process."""
    return build_bridge_model(bridge)


@lru_cache(maxsize=16)
def shared_static_envelope(bridge: Bridge, vehicle: Vehicle) -> StaticEnvelope:
    """The static moment envelope (N·m, sagging positive) of ``vehicle`` crawling over ``bridge``, once per process."""
    return static_envelope(shared_model(bridge), vehicle)

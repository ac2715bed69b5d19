"""Physics-based rig simulator: Jeffcott rotor (Bai et al. 2000, eqs. 17-23), faults, sensors.

Public entry points: :func:`simulate` (one recording), :func:`simulate_protocol` (the paper's
all-conditions / restarts set), and the rig parameters in :mod:`host.sim.rigs`.  The simulator
proper (numba, scipy) loads on first use, so the rig tables cost nothing to import.
"""

from .rigs import CONDITIONS, PHYSICS, PROFILES, RIGS, VARIATIONS, RigSpec, get_rig

__all__ = ["CONDITIONS", "PHYSICS", "PROFILES", "RIGS", "VARIATIONS", "RigSpec", "SpeedProfile",
           "get_rig", "protocol_runs", "simulate", "simulate_protocol"]

_FROM_PROTOCOL = ("SpeedProfile", "protocol_runs", "simulate", "simulate_protocol")


def __getattr__(name: str):
    if name in _FROM_PROTOCOL:
        from . import protocol
        return getattr(protocol, name)
    raise AttributeError(f"module 'host.sim' has no attribute {name!r}")

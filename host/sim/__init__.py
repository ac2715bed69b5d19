"""Physics-based rig simulator: Jeffcott rotor (Bai et al. 2000, eqs. 17-23), faults, sensors.

Public entry points: :func:`simulate` (one recording), :func:`simulate_protocol` (the paper's
all-conditions / restarts set), and the rig parameters in :mod:`host.sim.rigs`.
"""

from .protocol import SpeedProfile, protocol_runs, simulate, simulate_protocol
from .rigs import CONDITIONS, RIGS, RigSpec, get_rig

__all__ = ["CONDITIONS", "RIGS", "RigSpec", "SpeedProfile", "get_rig", "protocol_runs",
           "simulate", "simulate_protocol"]

"""Second, independent rig physics: a ROSS finite-element rotor (docs/simulator-ross.md).

:func:`motion` returns the shaft motion at the probe plane for one run on the caller's internal
grid; host.sim.protocol does the sensors after it. The FE model and its modal reduction are
in :mod:`ross_rotor`, the forces in :mod:`ross_faults`, the integrator in :mod:`ross_integrate`.
ROSS itself is imported on the first call, never at import time.
"""

from __future__ import annotations

import numpy as np

from . import faults, sensors
from .rigs import RigSpec

__all__ = ["INTERNAL_RATE_HZ", "motion", "reference"]

INTERNAL_RATE_HZ = 4000.0
"""20 x 200 Hz: exact for the linear rotor (exponential integrator); 160 points per 1X cycle."""


def reference(spec: RigSpec) -> np.ndarray:
    """Static disc position (x, y) of the healthy nominal rig, m: where the probes read zero."""
    from . import ross_rotor as rr
    kb = tuple(float(k) for k in spec.rotor.k_bearing)
    cb = rr.bearing_damping(spec.name, spec.rotor)
    model = rr.modal_model(spec.name, spec.rotor, kb, kb, cb, cb)
    return (model.b @ model.static(np.zeros(8)))[4:6]


def motion(spec: RigSpec, condition: str, severity: float, draws: faults.Draws,
           t: np.ndarray, w_ref: np.ndarray,
           rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Disc displacement relative to the healthy static equilibrium (n, 2) in um, and phi.

    phi = phi0 + trapezoidal integral of ``w_ref``; the rotor matrices are taken at the mean
    speed, the forces follow phi. Raises host.errors.MissingExtra without ROSS.
    """
    from . import ross_faults as rf
    from . import ross_integrate as ri
    from . import ross_rotor as rr
    rr.import_ross()
    if condition not in spec.conditions:
        raise ValueError(f"rig {spec.name!r} has no condition {condition!r}; "
                         f"choose from {', '.join(spec.conditions)}")
    t = np.asarray(t, float)
    w_ref = np.asarray(w_ref, float)
    h = float(t[1] - t[0])
    phi = draws.phi0 + np.r_[0.0, np.cumsum(0.5 * h * (w_ref[1:] + w_ref[:-1]))]
    s = rf.severity_of(severity, draws)
    kb_a, kb_b, cb_a, cb_b = rf.bearing_set(spec, condition, s, draws)
    model = rr.modal_model(spec.name, spec.rotor, kb_a, kb_b, cb_a, cb_b)
    speed = float(np.mean(w_ref))
    kick_step, kick_ns = rf.kicks(spec, condition, severity, draws, phi, rng)
    forces = rf.point_forces(spec, condition, s, draws, phi, w_ref, h, rng)
    p = rf.nonlinear_params(spec, condition, s, draws, model, kb_b[1], cb_b[1])
    lift = np.zeros(8)
    lift[rf.Y_D] = p[rf.N0]
    q0 = model.static(forces.mean(axis=0) + lift)
    x0 = np.r_[q0, np.zeros_like(q0)]
    disc = ri.integrate(model, speed, t, w_ref, forces, p, x0, kick_step, kick_ns)[:, 4:6]
    rel = (disc - reference(spec)) * 1e6
    if condition == "faulty-bearing":
        fa = spec.faults
        rel[:, 1] -= sensors.housing_response(kick_step, kick_ns, len(t), h, fa.brg_housing_hz,
                                              fa.brg_housing_zeta, fa.brg_housing_um_per_ns)
    return rel, phi

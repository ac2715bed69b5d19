"""Features that carry the keyphasor's phase: left out of training when the keyphasor is
synthesised (CWRU has no tachometer: host.importers makes its pulses from the nominal RPM with
an arbitrary zero, host.recording.keyphasor_synthesised).

Which window features need a *real* keyphasor?  A synthesised one runs at the nominal speed
with a zero of its own, so what depends on the angle's magnitude-free part -- its zero and its
drift against the true shaft -- means nothing, and what depends only on the speed still does:

* left out: the DT model's forcing coefficients b1, b2 (b3, b4 with eq. 45's lags) of each
  probe, mean and std.  They are the 1X response's in-phase and quadrature parts against the
  keyphasor angle (dsp.rotor_models: theta_i = [-a1, -a2, b1, b2] on f1 = w^2 cos phi,
  f2 = w^2 sin phi): their means are a phase, rotated by the arbitrary zero, and their spread
  follows the drift between the nominal and the true speed.
* kept: the order amplitudes |mean(y e^{-jk phi})| (½X to 3X) and what follows from them (the
  non-synchronous RMS): a narrow-band magnitude at k times the nominal speed, which a window of
  1.2 s resolves to 0.8 Hz, so a speed known to a few rpm gives the same amplitude; CT's
  coefficients (omega0, xi and the unbalance magnitude e = |b| / A1, a modulus, eqs. 36-38); the
  DT poles a1, a2; the residual and probe statistics.

The firmware still computes every feature; the left-out ones are not offered to the DI
selection, so the tables never read them.
"""

from __future__ import annotations

from firmware_model.tables import FdiConfig, coefficient_names

__all__ = ["phase_features"]


def phase_features(cfg: FdiConfig) -> tuple[str, ...]:
    """Names of the window features that carry the keyphasor's phase (module docstring): the
    mean and std of each DT forcing coefficient; none for CT."""
    if cfg.model == "ct":
        return ()
    return tuple(f"{s}({c})" for c in coefficient_names(cfg.model, cfg.forcing_lags)
                 if c.startswith("b") for s in ("mean", "std"))

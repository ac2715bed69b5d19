"""Signal features of a decision window: what the tracked orders leave, and the model residual.

Two kinds of fault are invisible to the rotor model's coefficients and to the 1X / 2X vectors
at constant speed: broadband ones (a bearing defect rings the structure with impulses at the
ball-pass frequency) and those that move energy off the shaft orders (a rub at another speed).
A condition-monitoring engineer reads them as the *non-synchronous* remainder of the probe
signal; model-based diagnosis reads them as the *residual* of the identified model -- the other
half of model-based FDI besides the parameters (residual generation: Isermann, Fault-Diagnosis
Systems, 2006).

The window keeps, per probe i, Welford lanes of y_i and of the residual eps_i(k) = y(k) -
psi(k)^T theta(k-1) (the RLS a-priori prediction error, dsp.rls.rls_step; for the CT model in
the SVF-filtered signal's units) -- their mean and std are window features of their own: the
probe's DC position (shaft centreline) and spread, the residual's bias and RMS about its mean
-- and a range lane of eps_i (dsp.window_stats.range_update: its maximum and minimum).  At a
window end, per probe:

  nonsync_i   = sqrt(max(0, var_i - 1/2 sum_k A_ik^2))
      var_i the window's variance of y_i about its mean (population: std^2 (N-1)/N), A_ik the
      order amplitudes (dsp.orders): by Parseval, what is left of the probe's AC power after
      its tracked orders (½X, 1X, 2X, 3X) are removed.  The window is not a whole number of
      revolutions, so the orders' leakage leaves a small floor, the same on every window;
  crest(eps_i) = max(max_i - mu_i, mu_i - min_i) / sigma_i
      the crest factor of the residual about its mean (mu_i, sigma_i its window mean and std):
      ~2.5-3.5 for Gaussian noise over a few hundred samples, higher for an impulse train (the
      impulsiveness of a bearing defect).  About the mean, not about zero: the model has no
      DC term, so a shifted centreline (misalignment, looseness, a softer bearing) puts a bias
      into the residual that moments about zero would read as a low crest.

Schedule of :func:`signal_window`, per probe: nonsync 2 LDF + 2 MPYF (std^2 (N-1)/N), per order
1 LDF and 2 MPYF + 1 ADDF (A (-A/2) accumulated), CMPF + LDFcond (clamp at 2**-100), sqrt,
STF; crest
3 LDF, 2 SUBF, CMPF + LDFcond (the larger excursion), CMPF + LDFcond (sigma > 0), recip, MPYF,
LDFcond, STF.
"""

from __future__ import annotations

__all__ = ["SIGNAL_NAMES", "signal_window"]

_POWER_FLOOR = 2.0 ** -100
"""The non-synchronous power is clamped here, not at 0: sqrt(0) is 0 but its rsqrt's Newton
steps run on the saturated seed and count overflows (dsp.formats.elementary), which must stay a
health record.  sqrt(2**-100) = 2**-50 um: zero for any purpose."""
SIGNAL_NAMES = ("nonsync(y1)", "nonsync(y2)", "crest(eps1)", "crest(eps2)")
"""The window-end features of :func:`signal_window`, in its order."""


def signal_window(y_stds: list, amps: list, eps_means: list, eps_stds: list, eps_hi: list,
                  eps_lo: list, *, ar, n_window: int) -> list:
    """The four words of :data:`SIGNAL_NAMES` at a window end.

    Parameters
    ----------
    y_stds : list of 2 words
        The window's sample standard deviation of y1, y2 (dsp.window_stats.window_finish).
    amps : list of words
        The order amplitudes, dsp.orders.amplitude_names order (order-major, then probe).
    eps_means, eps_stds : lists of 2 words
        The window's mean and sample std of the residuals eps1, eps2.
    eps_hi, eps_lo : lists of 2 words
        The window's maximum and minimum of eps1, eps2 (range lanes).
    ar : Arith
        The number format.
    n_window : int
        N, the window's samples.
    """
    if not (len(y_stds) == len(eps_means) == len(eps_stds) == len(eps_hi) == len(eps_lo) == 2) \
            or len(amps) % 2:
        raise ValueError("signal_window needs two words per probe and amplitudes of both probes")
    zero, pop = ar.const(0.0), ar.const((n_window - 1) / n_window)
    nonsync = []
    for i, sw in enumerate(y_stds):
        s = ar.load(sw)
        power = ar.mul(ar.mul(s, s), pop)
        for aw in amps[i::2]:
            a = ar.load(aw)
            power = ar.mac(power, a, ar.mul(ar.const(-0.5), a))
        floor = ar.const(_POWER_FLOOR)
        power = ar.where(ar.lt(power, floor), floor, power)
        nonsync.append(ar.store(ar.sqrt(power)))
    crest = []
    for mw, sw, hw, lw in zip(eps_means, eps_stds, eps_hi, eps_lo):
        mu, sigma = ar.load(mw), ar.load(sw)
        up, down = ar.sub(ar.load(hw), mu), ar.sub(mu, ar.load(lw))
        peak = ar.where(ar.gt(down, up), down, up)
        some = ar.gt(sigma, zero)
        sigma = ar.where(some, sigma, ar.const(1.0))
        crest.append(ar.store(ar.where(some, ar.mul(peak, ar.recip(sigma)), zero)))
    return nonsync + crest

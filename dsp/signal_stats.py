"""Signal features of a decision window: what the tracked orders leave, the model residual and
the bearing band.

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

  nonsync_i   = sqrt(max(2**-100, mean(e_i^2)))
      e_i what the window's joint least-squares fit of the DC and the tracked orders (½X, 1X,
      2X, 3X) leaves of y_i (dsp.orders.order_fit, its eq. 5: var(y_i) minus the fitted
      waveform's power, from the same normal equations): the RMS of the probe's AC part that
      is not synchronous with the shaft -- exact over a window of any length, whatever the
      probe's gap;
  crest(eps_i) = max(max_i - mu_i, mu_i - min_i) / sigma_i
      the crest factor of the residual about its mean (mu_i, sigma_i its window mean and std):
      ~2.5-3.5 for Gaussian noise over a few hundred samples, higher for an impulse train (the
      impulsiveness of a bearing defect).  About the mean, not about zero: the model has no
      DC term, so a shifted centreline (misalignment, looseness, a softer bearing) puts a bias
      into the residual that moments about zero would read as a low crest.
  band_rms(y_i), kurt(y_i)
      the RMS and the kurtosis of the probe's 55-95 Hz band (dsp.band.band_window, its eqs.
      4-6, from the window's moment lanes of the band-pass output): where a rolling-element
      defect's impulses ring, which neither the model residual (of SVF-filtered signals) nor
      the window statistics see.

Schedule of :func:`signal_window`, per probe: nonsync LDF, CMPF + LDFcond (clamp at 2**-100),
sqrt, STF; crest
3 LDF, 2 SUBF, CMPF + LDFcond (the larger excursion), CMPF + LDFcond (sigma > 0), recip, MPYF,
LDFcond, STF; then dsp.band.band_window's.
"""

from __future__ import annotations

from dsp.band import BAND_NAMES, band_window
from dsp.orders import POWER_FLOOR

__all__ = ["SIGNAL_NAMES", "signal_window"]

SIGNAL_NAMES = ("nonsync(y1)", "nonsync(y2)", "crest(eps1)", "crest(eps2)") + BAND_NAMES
"""The window-end features of :func:`signal_window`, in its order."""


def signal_window(powers: list, eps_means: list, eps_stds: list, eps_hi: list, eps_lo: list,
                  moments: list, *, ar) -> list:
    """The eight words of :data:`SIGNAL_NAMES` at a window end.

    Parameters
    ----------
    powers : list of 2 words
        The residual power mean(e_i^2) of each probe's joint least-squares fit of its tracked
        orders and DC (dsp.orders.order_fit, eq. 5).
    eps_means, eps_stds : lists of 2 words
        The window's mean and sample std of the residuals eps1, eps2.
    eps_hi, eps_lo : lists of 2 words
        The window's maximum and minimum of eps1, eps2 (range lanes).
    moments : list of 8 words
        The band outputs' raw moments mean(b_i^j) (dsp.band.MOMENT_NAMES' order).
    ar : Arith
        The number format.
    """
    if not (len(powers) == len(eps_means) == len(eps_stds) == len(eps_hi) == len(eps_lo) == 2):
        raise ValueError("signal_window needs two words per probe")
    zero, floor = ar.const(0.0), ar.const(POWER_FLOOR)
    nonsync = []
    for pw in powers:
        power = ar.load(pw)
        nonsync.append(ar.store(ar.sqrt(ar.where(ar.lt(power, floor), floor, power))))
    crest = []
    for mw, sw, hw, lw in zip(eps_means, eps_stds, eps_hi, eps_lo):
        mu, sigma = ar.load(mw), ar.load(sw)
        up, down = ar.sub(ar.load(hw), mu), ar.sub(mu, ar.load(lw))
        peak = ar.where(ar.gt(down, up), down, up)
        some = ar.gt(sigma, zero)
        sigma = ar.where(some, sigma, ar.const(1.0))
        crest.append(ar.store(ar.where(some, ar.mul(peak, ar.recip(sigma)), zero)))
    return nonsync + crest + band_window(moments, ar=ar)

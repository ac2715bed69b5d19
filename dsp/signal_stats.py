"""Signal features of a decision window: what the tracked orders leave, and the model residual.

Two kinds of fault are invisible to the rotor model's coefficients and to the 1X / 2X vectors
at constant speed: broadband ones (a bearing defect rings the structure with impulses at the
ball-pass frequency) and those that move energy off the shaft orders (a rub at another speed).
A condition-monitoring engineer reads them as the *non-synchronous* remainder of the probe
signal; model-based diagnosis reads them as the *residual* of the identified model -- the other
half of model-based FDI besides the parameters (residual generation: Isermann, Fault-Diagnosis Systems, 2006).

Per probe i and window of N samples:

  nonsync_i = sqrt(max(0, var_i - 1/2 sum_k A_ik^2))
      var_i the window's variance of y_i about its mean (population: std^2 (N-1)/N), A_ik the
      order amplitudes (dsp.orders): by Parseval, what is left of the probe's AC power after
      its tracked orders (1X, 2X, 3X) are removed;
  rms(eps_i)  = sqrt(m2_i),          m2_i = mean of eps_i(k)^2
  kurt(eps_i) = m4_i / m2_i^2,       m4_i = mean of eps_i(k)^4
      eps_i(k) = y(k) - psi(k)^T theta(k-1), the RLS a-priori prediction error of probe i
      (dsp.rls.rls_step; for the CT model in the SVF-filtered signal's units).  Its RMS rises
      with anything the model does not explain; its kurtosis (3 for Gaussian noise, higher for
      an impulse train) with impulsiveness.  The moments are about zero, not about the window's
      mean: the a-priori error of a converged RLS has mean ~0, and it saves a lane.

Per sample (:func:`residual_powers`): eps^2 and eps^4 of both probes, stored; the window keeps
their running means (dsp.window_stats.mean_update).  Schedule: 2 LDF, 4 MPYF, 4 STF.
At a window end (:func:`signal_window`), per probe: nonsync 1 LDF + 2 MPYF (std^2 (N-1)/N), per
order 1 LDF, 1 MPYF, 1 SUBF (mac of -A^2/2 via A * (-A/2): 2 MPYF), CMPF + LDFcond, sqrt, STF;
rms sqrt, STF; kurt 1 MPYF (m2^2), CMPF, LDFcond, recip, MPYF, LDFcond, STF.
"""

from __future__ import annotations

__all__ = ["RESIDUAL_PRODUCTS", "SIGNAL_NAMES", "residual_powers", "signal_window"]

RESIDUAL_PRODUCTS = ("eps1^2", "eps1^4", "eps2^2", "eps2^4")
"""The per-sample residual powers, in :func:`residual_powers`' order."""
SIGNAL_NAMES = ("nonsync(y1)", "nonsync(y2)", "rms(eps1)", "rms(eps2)", "kurt(eps1)",
                "kurt(eps2)")
"""The window features of :func:`signal_window`, in its order."""


def residual_powers(eps1, eps2, *, ar) -> list:
    """The words eps_i^2, eps_i^4 (i = 1, 2) of one sample, from the a-priori error words."""
    out = []
    for e in (eps1, eps2):
        v = ar.load(e)
        sq = ar.mul(v, v)
        out += [ar.store(sq), ar.store(ar.mul(sq, sq))]
    return out


def signal_window(y_stds: list, amps: list, res_means: list, *, ar, n_window: int) -> list:
    """The six words of :data:`SIGNAL_NAMES` at a window end.

    Parameters
    ----------
    y_stds : list of 2 words
        The window's sample standard deviation of y1, y2 (dsp.window_stats.window_finish).
    amps : list of words
        The order amplitudes, dsp.orders.amplitude_names order (order-major, then probe).
    res_means : list of 4 words
        The window means of :func:`residual_powers`' products.
    ar : Arith
        The number format.
    n_window : int
        N, the window's samples.
    """
    if len(y_stds) != 2 or len(amps) % 2 or len(res_means) != len(RESIDUAL_PRODUCTS):
        raise ValueError("signal_window needs 2 stds, amplitudes of both probes and 4 means")
    zero, pop = ar.const(0.0), ar.const((n_window - 1) / n_window)
    nonsync = []
    for i, sw in enumerate(y_stds):
        s = ar.load(sw)
        power = ar.mul(ar.mul(s, s), pop)
        for aw in amps[i::2]:
            a = ar.load(aw)
            power = ar.mac(power, a, ar.mul(ar.const(-0.5), a))
        power = ar.where(ar.lt(power, zero), zero, power)
        nonsync.append(ar.store(ar.sqrt(power)))
    rms, kurt = [], []
    for m2w, m4w in zip(res_means[0::2], res_means[1::2]):
        m2 = ar.load(m2w)
        rms.append(ar.store(ar.sqrt(m2)))
        den = ar.mul(m2, m2)
        some = ar.gt(den, zero)
        den = ar.where(some, den, ar.const(1.0))
        kurt.append(ar.store(ar.where(some, ar.mul(ar.load(m4w), ar.recip(den)), zero)))
    return nonsync + rms + kurt

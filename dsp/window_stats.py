"""Windowed mean and standard deviation of a feature stream (Welford), once over
``dsp.formats.base``.

The DI method and the decision windows summarise each estimated quantity (paper section II) by
its mean and standard deviation over N samples.  Welford's update avoids the catastrophic
cancellation of sum(x^2) - N mean^2 and needs O(1) memory: per stream two words (mean, S) and
one integer count; both words are rounded (C3x RND) before they are stored, so the
truncating STF does not bias the running sums.  S is the running *mean* square deviation M2/n
(West's weighted form), not M2 itself, so it stays within the data's variance range instead of
growing N-fold -- that is what lets a fixed-point word hold it.  Windows are consecutive blocks
of N samples (tumbling): after the N-th sample :func:`window_finish` gives (mean, std) and the
state restarts.

    n    = n + 1
    d    = x - mean
    mean = mean + d * (1/n)           1/n by ar.recip(FLOAT n): the C3x has no divide
    S    = S + (d * (x - mean) - S) * (1/n)
    std  = sqrt(S * N/(N-1))          sample standard deviation (N/(N-1) a table constant)

Register / memory schedule of :func:`window_step` (C3x)
    memory: mean, S (words) per lane, n (integer word) shared by the lanes (a firmware's
    coefficients, a batch's streams); registers: x, d, 1/n, mean, S; no spills.  Per sample,
    once: ADDI, FLOAT, recip (:func:`window_inverse`); per lane (:func:`welford_update`): 3 LDF,
    3 MPYF, 2 ADDF, 3 SUBF, 2 RND, 2 STF; per moment lane (:func:`moment_update`): 5 LDF, 7 MPYF,
    4 ADDF, 4 SUBF, 4 RND, 4 STF.  window_finish: MPYF, CMPF, LDFcond, sqrt, STF.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dsp.svf import check_words

__all__ = ["WindowState", "window_init", "window_step", "window_advance", "window_inverse",
           "welford_update", "mean_update", "moment_update", "window_first", "range_update",
           "window_finish", "window_run", "range_run", "window_reference"]


@dataclass
class WindowState:
    """Welford accumulators of one window: count ``n`` (int), ``mean`` and ``s`` = M2/n words."""

    n_window: int
    n: int
    mean: object
    s: object


def _check_window(n_window) -> int:
    if isinstance(n_window, bool) or not isinstance(n_window, (int, np.integer)) or n_window < 2:
        raise ValueError(f"n_window must be an integer >= 2, got {n_window!r}")
    return int(n_window)


def window_init(*, n_window: int, ar, batch: tuple = ()) -> WindowState:
    """Empty window of ``n_window`` samples, ``ar`` words of shape ``batch``."""
    n_window = _check_window(n_window)
    zero = ar.encode(np.zeros(batch)) if batch else ar.encode(0.0)
    return WindowState(n_window, 0, zero, zero)


def window_step(state: WindowState, x, *, ar) -> WindowState:
    """Add one sample ``x`` (a word) to the window (Welford update).

    Parameters
    ----------
    state : WindowState
        The running window; updated in place and returned.
    x : word
        The new sample (words of every lane: the batch shares the count and 1/n).
    ar : Arith
        The number format.
    """
    check_words("x", x)
    inv_n = window_advance(state, ar=ar)
    state.mean, state.s = welford_update(state.mean, state.s, x, inv_n, ar=ar)
    return state


def window_advance(state: WindowState, *, ar):
    """Count the next sample in (n = n + 1) and return 1/n: once per sample for all lanes."""
    if state.n >= state.n_window:
        raise ValueError(f"window full ({state.n_window} samples): call window_finish first")
    state.n += 1
    return window_inverse(state.n, ar=ar)


def window_inverse(n, *, ar):
    """1/n (register) of the new count ``n`` (int or int array): ADDI (the count), FLOAT,
    recip -- the C3x has no divide."""
    ar.count("ADDI")
    return ar.recip(ar.float_(n))


def welford_update(mean_w, s_w, x, inv_n, *, ar) -> tuple:
    """One lane's update of :func:`window_step`: (mean, S) words after sample ``x`` given the
    new count's ``inv_n`` (from :func:`window_inverse`, shared by every lane).  Traced per
    lane into the compiled ISR's tape (firmware_model.compiled_isr)."""
    xv = ar.load(x)
    d, mean = _mean_step(xv, ar.load(mean_w), inv_n, ar)
    s = ar.load(s_w)
    s = ar.rnd(ar.mac(s, ar.sub(ar.mul(d, ar.sub(xv, mean)), s), inv_n))
    return ar.store(mean), ar.store(s)


def mean_update(mean_w, x, inv_n, *, ar):
    """A mean-only lane: the mean word after sample ``x`` -- the same bits as
    :func:`welford_update`'s mean, without S (for quantities whose spread is not a feature:
    the order products of dsp.orders)."""
    return ar.store(_mean_step(ar.load(x), ar.load(mean_w), inv_n, ar)[1])


def moment_update(means: list, x, inv_n, *, ar) -> list:
    """A moment lane: the words mean(x^j), j = 1..4, after sample ``x`` (dsp.band's raw
    moments) -- x loaded once, x^2 = x x, x^3 = x^2 x, x^4 = x^2 x^2 in registers (3 MPYF), then
    each mean as :func:`mean_update` updates it (the same bits for the first)."""
    if len(means) != 4:
        raise ValueError("a moment lane keeps four means")
    xv = ar.load(x)
    sq = ar.mul(xv, xv)
    powers = (xv, sq, ar.mul(sq, xv), ar.mul(sq, sq))
    return [ar.store(_mean_step(p, ar.load(m), inv_n, ar)[1]) for m, p in zip(means, powers)]


def window_first(n, *, ar):
    """Whether the new count ``n`` (int or int array) is the window's first sample: one CMPI
    per sample for every range lane."""
    ar.count("CMPI")
    return np.asarray(n) == 1


def range_update(hi_w, lo_w, x, first, *, ar) -> tuple:
    """A range lane: the window's running maximum and minimum words after sample ``x``; at the
    window's ``first`` sample both take x (so a restart needs no clearing).  Per bound: CMPF,
    two LDFcond, STF."""
    xv = ar.load(x)
    hi, lo = ar.load(hi_w), ar.load(lo_w)
    hi = ar.where(first, xv, ar.where(ar.gt(xv, hi), xv, hi))
    lo = ar.where(first, xv, ar.where(ar.lt(xv, lo), xv, lo))
    return ar.store(hi), ar.store(lo)


def _mean_step(xv, mean, inv_n, ar) -> tuple:
    """(d, new mean) registers: d = x - mean, mean + d / n rounded (RND before STF: no
    one-sided drift of the truncating store)."""
    d = ar.sub(xv, mean)
    return d, ar.rnd(ar.mac(mean, d, inv_n))


def window_finish(state: WindowState, *, ar) -> tuple:
    """(mean, std) words of a full window; the state restarts empty."""
    if state.n != state.n_window:
        raise ValueError(f"window holds {state.n} of {state.n_window} samples")
    var = ar.mul(ar.load(state.s), ar.const(state.n_window / (state.n_window - 1)))
    var = ar.where(ar.lt(var, ar.const(0.0)), ar.const(0.0), var)
    result = (state.mean, ar.store(ar.sqrt(var)))
    zero = ar.store(ar.const(0.0))
    state.n, state.mean, state.s = 0, zero, zero
    return result


def window_run(x, *, n_window: int, ar) -> tuple[np.ndarray, np.ndarray]:
    """Means and stds (float64 decodes) of consecutive ``n_window`` windows of x (K, *batch)
    computed in ``ar``."""
    x = np.asarray(x, dtype=np.float64)
    n_window = _check_window(n_window)
    if x.ndim < 1 or not np.all(np.isfinite(x)):
        raise ValueError("x must be a finite record with a leading time axis")
    state = window_init(n_window=n_window, ar=ar, batch=x.shape[1:])
    means, stds = [], []
    for k in range(x.shape[0] - x.shape[0] % n_window):
        window_step(state, ar.encode(x[k]), ar=ar)
        if state.n == n_window:
            m, s = window_finish(state, ar=ar)
            means.append(ar.decode(m))
            stds.append(ar.decode(s))
    return np.array(means), np.array(stds)


def range_run(x, *, n_window: int, ar) -> tuple[np.ndarray, np.ndarray]:
    """Maxima and minima (float64 decodes) of consecutive ``n_window`` windows of x (K, *batch)
    by :func:`range_update` in ``ar``."""
    x = np.asarray(x, dtype=np.float64)
    n_window = _check_window(n_window)
    hi = lo = ar.encode(np.zeros(x.shape[1:]))
    his, los = [], []
    for k in range(x.shape[0] - x.shape[0] % n_window):
        n = k % n_window + 1
        hi, lo = range_update(hi, lo, ar.encode(x[k]), window_first(n, ar=ar), ar=ar)
        if n == n_window:
            his.append(ar.decode(hi))
            los.append(ar.decode(lo))
    return np.array(his), np.array(los)


def window_reference(x, *, n_window: int) -> tuple[np.ndarray, np.ndarray]:
    """Textbook float64 mean and sample std of consecutive ``n_window`` blocks of x: the oracle."""
    x = np.asarray(x, dtype=np.float64)
    k = x.shape[0] - x.shape[0] % n_window
    blocks = x[:k].reshape((k // n_window, n_window) + x.shape[1:])
    return blocks.mean(axis=1), blocks.std(axis=1, ddof=1)

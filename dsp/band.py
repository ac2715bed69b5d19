"""The bearing band lane: a band-pass biquad per probe, and the band's RMS and kurtosis per window.

A rolling-element defect rings the structure with impulses at the ball-pass frequency; the
model residual (SVF-filtered) never sees that energy and the window statistics average it away.
Condition-monitoring practice reads it as the RMS and the kurtosis of a band above the shaft
orders [Randall, Vibration-based Condition Monitoring, 2011, ch. 5].  Per probe y, every sample:

    H(z) = g (1 - z^-2) / (1 + a1 z^-1 + a2 z^-2)                                      (1)

the first-order Butterworth band-pass :data:`BAND_HZ` (scipy.signal.butter(1, BAND_HZ,
'bandpass', fs=fs)) by the bilinear transform with both edges prewarped: with K = 2 fs,
W_i = K tan(pi f_i / fs), B = W_2 - W_1, W_0^2 = W_1 W_2 and D = K^2 + B K + W_0^2,

    g = B K / D,   a1 = 2 (W_0^2 - K^2) / D,   a2 = (K^2 - B K + W_0^2) / D;             (2)

gain 1 at the centre f_0 = (fs / pi) atan(sqrt(tan(pi f_1 / fs) tan(pi f_2 / fs))), zeros at DC
and at Nyquist exactly -- the numerator's taps are g and -g, so a probe's gap (hundreds of
micrometres) leaves no output in any number format.  The coefficients are computed from the
tables' ``fs`` when the firmware boots (:func:`band_design`, as the SVF's tables are from its
cutoff: dsp.svf.svf_design), so the tables image carries nothing new.  It runs in direct
form II transposed, each probe's output b and two state words:

    b = g x + z1,   z1' = z2 - a1 b,   z2' = (-a2) b - g x                               (3)

(g x computed once; -a2 is the stored coefficient).  The states carry the input's DC image
(z1 = z2 = -g x at rest), the output none.  It runs from the first sample on, so its start-up
transient (a gap switched on at sample 0: b(0) = g x(0)) has died out long before the settling
time ends (the poles' radius sqrt(a2) ~ 0.4 at 200 Hz: 2**-50 in 40 samples).

Over each window the raw moments m_j = mean(b^j), j = 1..4, are running means
(dsp.window_stats.moment_update), and at the window end (:func:`band_window`):

    band_rms = sqrt(max(2**-100, m_2))                                                  (4)
    var = m_2 - m_1^2,   mu_4 = m_4 - 4 m_1 m_3 + 6 m_1^2 m_2 - 3 m_1^4
         = m_4 + m_1 (m_1 (6 m_2 - 3 m_1^2) - 4 m_3)                                     (5)
    kurt = mu_4 / var^2    (Pearson's: 3 for Gaussian noise, 1.5 for a sine; 0 for a silent
                            band, var <= :data:`VAR_FLOOR`)                              (6)

-- the RMS about zero (the band has no DC), the kurtosis about the window mean (population
moments, scipy.stats.kurtosis(fisher=False, bias=True)).  The band output has no DC, so |m_1|
is far below the band's spread and (5) cancels nothing of size.

Schedule (C3x).  :func:`band_step` per probe: LDF x, MPYF g x, LDF z1, ADDF, MPYF a1 b, LDF z2,
SUBF, MPYF -a2 b, SUBF, 3 STF (z1, z2, b).  :func:`band_window` per probe: 4 LDF; rms CMPF +
LDFcond (the floor), sqrt, STF; kurt 6 MPYF, 1 SUBF (var), 2 SUBF + 1 ADDF (5), CMPF + LDFcond
(var > floor), recip, 2 MPYF, LDFcond (0 when silent), STF.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dsp.orders import POWER_FLOOR
from dsp.svf import check_words

__all__ = ["BAND_HZ", "BAND_NAMES", "MOMENT_NAMES", "VAR_FLOOR", "BandDesign", "BandCoeffs",
           "band_design", "band_coeffs", "band_init", "band_step", "band_run", "band_window"]

BAND_HZ = (55.0, 95.0)
"""The band's edges (Hz): above 2X of the kits' shaft speeds, below a 200 Hz system's Nyquist
limit -- where the outer-race impulses ring the pedestal (docs/kernels.md "Band lane")."""
BAND_NAMES = ("band_rms(y1)", "band_rms(y2)", "kurt(y1)", "kurt(y2)")
"""The window-end features of :func:`band_window`, in its order."""
MOMENT_NAMES = tuple(f"b{i}^{j}" for i in (1, 2) for j in (1, 2, 3, 4))
"""The window's moment lanes: mean(b_i^j) per probe i, j = 1..4 (dsp.window_stats.moment_update)."""
VAR_FLOOR = 2.0 ** -40
"""A band whose variance is at or below this (um^2; an RMS of 1e-6 um) is silent: kurt 0, as
the residual's crest is 0 for a zero std (dsp.signal_stats)."""


@dataclass(frozen=True)
class BandDesign:
    """Float64 design of (1)-(2): sample rate, band edges (Hz), g, a1, a2."""

    fs: float
    low: float
    high: float
    g: float
    a1: float
    a2: float

    @property
    def centre(self) -> float:
        """f_0 (Hz), where |H| = 1."""
        t = math.sqrt(math.tan(math.pi * self.low / self.fs) * math.tan(math.pi * self.high
                                                                        / self.fs))
        return self.fs / math.pi * math.atan(t)


@dataclass(frozen=True)
class BandCoeffs:
    """The design's coefficients g, a1 and -a2 as ``ar`` words (host side, as an assembler)."""

    design: BandDesign
    g: object
    a1: object
    na2: object


def band_design(fs: float, band: tuple = BAND_HZ) -> BandDesign:
    """The band-pass (1) of ``band`` (Hz) at sample rate ``fs`` by (2); ValueError unless
    0 < low < high < fs / 2."""
    low, high = (float(f) for f in band)
    if not (fs > 0 and 0.0 < low < high < fs / 2):
        raise ValueError(f"the band {low:g}-{high:g} Hz needs a sample rate above "
                         f"{2 * high:g} Hz, got {fs:g}")
    k = 2.0 * fs
    w1, w2 = (k * math.tan(math.pi * f / fs) for f in (low, high))
    bw, w0sq = w2 - w1, w1 * w2
    d = k * k + bw * k + w0sq
    return BandDesign(fs, low, high, bw * k / d, 2.0 * (w0sq - k * k) / d,
                      (k * k - bw * k + w0sq) / d)


def band_coeffs(design: BandDesign, *, ar) -> BandCoeffs:
    """Quantize the design's g, a1, -a2 to ``ar``'s words."""
    return BandCoeffs(design, ar.encode(design.g), ar.encode(design.a1), ar.encode(-design.a2))


def band_init(*, ar, batch: tuple = ()) -> list:
    """Zero state (z1, z2) of one probe's biquad: words of ``ar`` of shape ``batch``."""
    zero = ar.encode(np.zeros(batch)) if batch else ar.encode(0.0)
    return [zero, zero]


def band_step(state: list, x, co: BandCoeffs, *, ar) -> tuple[list, object]:
    """One sample of (3): (new state words [z1, z2], the output word b) from the input word
    ``x`` (the probe's displacement as the acquisition stored it)."""
    check_words("state", state, length=2)
    xv = ar.load(x)
    gx = ar.mul(ar.load(co.g), xv)
    b = ar.add(gx, ar.load(state[0]))
    z1 = ar.sub(ar.load(state[1]), ar.mul(ar.load(co.a1), b))
    z2 = ar.sub(ar.mul(ar.load(co.na2), b), gx)
    return [ar.store(z1), ar.store(z2)], ar.store(b)


def band_run(x, co: BandCoeffs, *, ar) -> np.ndarray:
    """The band outputs (float64 decodes, shape of x) of a record x (K, *batch) in ``ar``."""
    x = np.asarray(x, dtype=np.float64)
    state = band_init(ar=ar, batch=x.shape[1:])
    out = np.empty_like(x)
    for k in range(x.shape[0]):
        state, b = band_step(state, ar.encode(x[k]), co, ar=ar)
        out[k] = ar.decode(b)
    return out


def band_window(moments: list, *, ar) -> list:
    """The four words of :data:`BAND_NAMES` from the window's moment words (4) -- (6):
    ``moments`` the 8 words of :data:`MOMENT_NAMES`' order (m_1..m_4 of probe 1, then 2)."""
    if len(moments) != len(MOMENT_NAMES):
        raise ValueError(f"band_window needs {len(MOMENT_NAMES)} moment words")
    floor, var_floor, zero = ar.const(POWER_FLOOR), ar.const(VAR_FLOOR), ar.const(0.0)
    rms, kurt = [], []
    for i in (0, 1):
        m1, m2, m3, m4 = (ar.load(w) for w in moments[4 * i:4 * i + 4])
        rms.append(ar.store(ar.sqrt(ar.where(ar.lt(m2, floor), floor, m2))))
        sq = ar.mul(m1, m1)
        var = ar.sub(m2, sq)
        inner = ar.sub(ar.mul(ar.const(6.0), m2), ar.mul(ar.const(3.0), sq))
        inner = ar.sub(ar.mul(m1, inner), ar.mul(ar.const(4.0), m3))
        mu4 = ar.mac(m4, m1, inner)
        some = ar.gt(var, var_floor)
        inv = ar.recip(ar.where(some, var, ar.const(1.0)))
        kurt.append(ar.store(ar.where(some, ar.mul(ar.mul(mu4, inv), inv), zero)))
    return rms + kurt

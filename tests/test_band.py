"""The bearing band lane (dsp.band, dsp.window_stats.moment_update) against scipy and closed forms.

Oracles: scipy.signal.butter(1, BAND_HZ, 'bandpass', fs) for the coefficients, scipy.signal.freqz
for the frequency response, scipy.signal.lfilter for the filter's output, numpy's mean of b^2 and
scipy.stats.kurtosis(fisher=False) (Pearson, population moments) for the window features, and
|H(f)| A / sqrt(2) for the band RMS of a tone A cos(2 pi f t).

Bound of the biquad in a format (first-order running error, as the SVF's in
tests/test_kernel_accuracy.py).  The state s = (z1, z2) and output obey s[k+1] = A s[k] + B x[k],
b[k] = z1[k] + g x[k], A = [[-a1, 1], [-a2, 0]], B = g [-a1, -1 - a2] (eq. 3 with b substituted).
Each step rounds g x, b, a1 b, z1', (-a2) b, z2' once (u_op; the three stores u_store) and the
coefficients g, a1, -a2 and the input word by u_coef each, so the computed state obeys s^[k+1] =
A s^[k] + B x[k] + delta[k], |delta[k]| <= (2 u_coef + 2 u_op) (|g x| + |z1| + 2 |a1 b| + |a2 b|
+ |z2|) + u_store (|z1'| + |z2'|) componentwise, and |b^ - b| <= (|z1 err| + u (|g x| + |b|)):
max |e_b| <= (1 + ||C||) G max |delta| + 2 (u_coef + u_op) max(|g x| + |b|) + u_store max |b|,
G = sum_j ||A^j||_inf (the state's l1 gain), the magnitudes from the float64 trajectory.  Fixed
point Qm.n: every rounding is <= 1 LSB absolute: |delta| <= 2**-n (6 + |s| + |x| ...) bounded by
8 LSB per step plus the coefficients' LSB times the drive.
"""

import math

import numpy as np
import pytest
import scipy.signal
import scipy.stats

from dsp.band import (
    BAND_HZ,
    BAND_NAMES,
    MOMENT_NAMES,
    band_coeffs,
    band_design,
    band_run,
    band_window,
)
from dsp.formats import make_arith
from dsp.window_stats import moment_update, window_inverse

FS, N = 200.0, 200
FLOAT_UNITS = {"float64": (2.0 ** -53, 2.0 ** -53, 2.0 ** -53),      # u_coef/u_in, u_op, u_store
               "ieee32": (2.0 ** -24, 2.0 ** -24, 2.0 ** -24),
               "c3x": (2.0 ** -24, 2.0 ** -31, 2.0 ** -23)}
FORMATS = sorted(FLOAT_UNITS) + ["q12.20"]


def _scipy(fs=FS):
    return scipy.signal.butter(1, BAND_HZ, btype="bandpass", fs=fs)


@pytest.mark.parametrize("fs", [200.0, 500.0, 2000.0, 12000.0])
def test_design_is_scipys_butterworth_band_pass(fs):
    b, a = _scipy(fs)
    d = band_design(fs)
    np.testing.assert_allclose([d.g, 0.0, -d.g], b, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose([1.0, d.a1, d.a2], a, rtol=1e-12)


def test_frequency_response_against_freqz():
    """Gain 1 at the centre, -3 dB at both edges, stop band at DC, 25 Hz (1X of the kit) and
    Nyquist, as scipy.signal.freqz computes the response of scipy's own design; the kernel's
    impulse response (float64) is lfilter's."""
    d = band_design(FS)
    b, a = _scipy()
    freqs = [0.0, 25.0, BAND_HZ[0], d.centre, BAND_HZ[1], 99.999]
    _, h = scipy.signal.freqz(b, a, worN=freqs, fs=FS)
    gain = np.abs(h)
    assert gain[3] == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(gain[[2, 4]], 1 / math.sqrt(2), rtol=1e-9)
    assert gain[0] < 1e-12 and gain[5] < 1e-3 and gain[1] < 0.32
    ar = make_arith("float64")
    impulse = np.zeros(64)
    impulse[0] = 1.0
    got = band_run(impulse, band_coeffs(d, ar=ar), ar=ar)
    np.testing.assert_allclose(got, scipy.signal.lfilter(b, a, impulse), rtol=1e-12,
                               atol=1e-15)
    # the same response measured through the kernel: a steady tone at the centre keeps its size
    t = np.arange(4000) / FS
    out = band_run(np.cos(2 * np.pi * d.centre * t), band_coeffs(d, ar=ar), ar=ar)
    assert np.abs(out[2000:]).max() == pytest.approx(1.0, rel=1e-6)


def _bound(fmt, d, x, b_ref):
    """The first-order running-error bound of the module docstring."""
    g, a1, a2 = d.g, d.a1, d.a2
    z1 = b_ref - g * x
    z2 = -g * x - a2 * b_ref
    drive = np.abs(g * x) + np.abs(z1) + 2 * np.abs(a1 * b_ref) + np.abs(a2 * b_ref) + np.abs(z2)
    amat = np.array([[-a1, 1.0], [-a2, 0.0]])
    gain, p = 0.0, np.eye(2)
    for _ in range(5000):
        gain += np.abs(p).sum(axis=1).max()
        p = amat @ p
        if np.abs(p).max() < 1e-20:
            break
    if fmt in FLOAT_UNITS:
        u_c, u_op, u_st = FLOAT_UNITS[fmt]
        delta = (2 * u_c + 2 * u_op) * drive + u_st * (np.abs(z1) + np.abs(z2))
        out = 2 * (u_c + u_op) * np.max(np.abs(g * x) + np.abs(b_ref)) + u_st * np.max(
            np.abs(b_ref))
    else:
        lsb = 2.0 ** -int(fmt.split(".")[1])
        delta = lsb * (8 + drive)
        out = lsb * (3 + np.max(np.abs(x)))
    return 2 * gain * float(np.max(delta)) + float(out)


@pytest.mark.parametrize("fmt", FORMATS)
def test_biquad_in_every_format_within_its_running_error_bound(fmt):
    """Impulses on a 300 um gap and Gaussian noise (the bearing signature on an eddy-current
    probe's DC): every format's output within the derived bound of float64's, which is
    lfilter's; the gap leaves nothing at rest."""
    rng = np.random.default_rng(3)
    x = 300.0 + rng.normal(0.0, 0.5, (600, 8)) + np.where(np.arange(600)[:, None] % 37 == 0,
                                                          20.0, 0.0)
    d = band_design(FS)
    b, a = _scipy()
    want = scipy.signal.lfilter(b, a, x, axis=0)
    ar = make_arith(fmt)
    got = band_run(x, band_coeffs(d, ar=ar), ar=ar)
    err = float(np.max(np.abs(got - want)))
    bound = _bound(fmt, d, x, want)
    print(f"\nBITACC band {fmt} max={err:.3e} bound={bound:.3e}")
    assert err <= bound
    assert not ar.events


def _window(fmt, b1, b2):
    """band_window of one window of band outputs b1, b2 (N,) through the moment lanes."""
    ar = make_arith(fmt)
    means = [[ar.encode(0.0)] * 4 for _ in range(2)]
    for n in range(len(b1)):
        inv = window_inverse(n + 1, ar=ar)
        means = [moment_update(m, ar.encode(v[n]), inv, ar=ar) for m, v in zip(means, (b1, b2))]
    words = band_window(means[0] + means[1], ar=ar)
    return dict(zip(BAND_NAMES, (float(ar.decode(w)) for w in words)))


def test_band_rms_of_a_tone_is_its_closed_form():
    """A cos(2 pi f t) through the band: after the transient the output is A |H(f)| cos(...),
    whose RMS over whole periods is A |H(f)| / sqrt(2); 40 Hz (in the skirt) and the centre."""
    d = band_design(FS)
    b, a = _scipy()
    t = np.arange(600) / FS
    for f, amp in ((40.0, 7.0), (d.centre, 3.0)):
        _, h = scipy.signal.freqz(b, a, worN=[f], fs=FS)
        ar = make_arith("float64")
        out = band_run(500.0 + amp * np.cos(2 * np.pi * f * t), band_coeffs(d, ar=ar), ar=ar)
        got = _window("float64", out[400:], out[400:])["band_rms(y1)"]
        # mean cos^2(w n + c) over N samples = 1/2 + sum_n cos(2 w n + 2 c) / (2N), and
        # |sum_n cos(2 w n + 2 c)| <= 1 / |sin w| (a geometric sum): the power within
        # 1 / (N |sin w|) relative, its sqrt half that; 40 Hz: 40 whole periods, exact
        tol = 1e-9 if f == 40.0 else 1 / (2 * N * abs(math.sin(2 * math.pi * f / FS)))
        assert got == pytest.approx(amp * abs(h[0]) / math.sqrt(2), rel=tol)


@pytest.mark.parametrize("fmt, rel", [("float64", 1e-10), ("c3x", 2e-4), ("q12.20", 2e-3)])
def test_kurtosis_of_an_impulse_train_is_scipys(fmt, rel):
    """Impulses every 40 samples on Gaussian noise (kurtosis ~ 16) and Gaussian noise alone
    (~ 3), both with a bias the kurtosis must not see (it is about the mean); float64 to a
    few N u, c3x to its running means' (N + 1) / 2 * 3 * 2**-23 relative (1e-4) times the
    raw-moment formula's amplification |m1| terms (small: the bias is 0.2 sigma)."""
    rng = np.random.default_rng(11)
    spikes = 0.05 * rng.normal(size=N) + np.where(np.arange(N) % 40 == 0, 2.0, 0.0) + 0.02
    noise = rng.normal(0.1, 0.5, N)
    got = _window(fmt, spikes, noise)
    assert got["kurt(y1)"] == pytest.approx(scipy.stats.kurtosis(spikes, fisher=False), rel=rel)
    assert got["kurt(y2)"] == pytest.approx(scipy.stats.kurtosis(noise, fisher=False), rel=rel)
    assert got["kurt(y1)"] > 10 and 2 < got["kurt(y2)"] < 4
    assert got["band_rms(y1)"] == pytest.approx(math.sqrt(np.mean(spikes ** 2)), rel=rel)


def test_silent_band_gives_zero_kurtosis_not_a_division_by_zero():
    for fmt in ("float64", "c3x"):
        got = _window(fmt, np.zeros(N), np.zeros(N))
        assert got["kurt(y1)"] == 0.0 and got["kurt(y2)"] == 0.0
        assert got["band_rms(y1)"] == pytest.approx(2.0 ** -50)


def test_moment_names_follow_the_window_end():
    assert MOMENT_NAMES[:4] == ("b1^1", "b1^2", "b1^3", "b1^4") and len(MOMENT_NAMES) == 8
    with pytest.raises(ValueError, match="sample rate above 190"):
        band_design(150.0)

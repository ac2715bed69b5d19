"""Order tracking (dsp.orders): 1X / 2X amplitudes from keyphasor-referenced products.

Reference signal: y1 = 30 cos(phi - 0.4) + 5 cos(2 phi + 1) + 2, y2 = 20 sin(phi - 0.4) +
3 cos(2 phi - 0.3) on a 25 Hz shaft sampled at 200 Hz; a window of 200 samples is 25 whole
revolutions, so the other orders and the offset average out exactly and the amplitudes are
30, 20, 5, 3 up to rounding.

Bounds.  float64: each product and mean update rounds once or twice (u = 2**-53), N = 200
updates: |error| <= 4 N u max|y| (Chan, Golub & LeVeque 1983 for the running mean).  Single
precision (c3x u = 2**-23 truncating, ieee32 u = 2**-24 nearest): sin/cos within 3 u (the
elementary routines' measured bound, tests/test_elementary.py), the double angle and the
product add 3 u, so each product is within 6 u max|y|; the running mean adds at most N u
max|y| in the worst case; the amplitude's squares, sqrt and doubling add 4 u of A.  Total:
(6 + N) u max|y| + 4 u A.
"""

import math
from collections import Counter

import numpy as np
import pytest

from dsp.formats import make_arith
from dsp.orders import (
    AMPLITUDE_NAMES,
    ORDERS_3X,
    ORDERS_SIGNAL,
    PRODUCT_NAMES,
    amplitude_names,
    order_amplitudes,
    order_products,
    product_names,
)
from dsp.window_stats import mean_update, window_inverse, window_run

FS, N = 200.0, 200
TRUE = np.array([30.0, 20.0, 5.0, 3.0])


def _signal():
    phi = np.mod(2 * math.pi * 25.0 * np.arange(N) / FS, 2 * math.pi)
    y1 = 30 * np.cos(phi - 0.4) + 5 * np.cos(2 * phi + 1.0) + 2.0
    y2 = 20 * np.sin(phi - 0.4) + 3 * np.cos(2 * phi - 0.3)
    return y1, y2, phi


def _amplitudes(fmt):
    ar = make_arith(fmt)
    y1, y2, phi = _signal()
    products = order_products(ar.encode(y1), ar.encode(y2), ar.encode(phi), ar=ar)
    means = [window_run(ar.decode(p), n_window=N, ar=ar)[0] for p in products]
    return np.array([float(ar.decode(a)[0]) for a in
                     order_amplitudes([ar.encode(m) for m in means], ar=ar)])


@pytest.mark.parametrize("fmt, u", [("float64", 2.0 ** -53), ("c3x", 2.0 ** -23),
                                    ("ieee32", 2.0 ** -24)])
def test_amplitudes_of_whole_revolutions(fmt, u):
    got = _amplitudes(fmt)
    y1, y2, _ = _signal()
    ymax = max(np.abs(y1).max(), np.abs(y2).max())
    bound = (4 * N * u * ymax) if fmt == "float64" else (6 + N) * u * ymax + 4 * u * TRUE
    assert np.all(np.abs(got - TRUE) <= bound), (got - TRUE, bound)


def test_names_follow_the_kernels_order():
    assert PRODUCT_NAMES == ("y1c1", "y1s1", "y2c1", "y2s1", "y1c2", "y1s2", "y2c2", "y2s2")
    assert AMPLITUDE_NAMES == ("amp(y1,1X)", "amp(y2,1X)", "amp(y1,2X)", "amp(y2,2X)")


def test_instruction_mix_is_the_documented_schedule():
    ar = make_arith("c3x")
    w = ar.encode(1.25)
    ar.reset_counts()
    phi = ar.load(w)                           # phi's LDF and the two routines
    ar.sin(phi)
    ar.cos(phi)
    routines = Counter(ar.counts)
    ar.reset_counts()
    order_products(w, w, w, ar=ar)
    own = Counter(ar.counts) - routines
    probe = make_arith("c3x")
    probe.const(2.0)
    const = Counter(probe.counts)
    assert own == Counter({"LDF": 2, "MPYF": 12, "SUBF": 1, "STF": 8}) + const   # y1, y2
    ar.reset_counts()
    order_amplitudes([w] * 8, ar=ar)
    probe.reset_counts()
    probe.sqrt(probe.load(w))
    per = Counter({"LDF": 2, "MPYF": 3, "ADDF": 1, "STF": 1}) + const + \
        (Counter(probe.counts) - Counter({"LDF": 1}))
    assert Counter(ar.counts) == Counter({m: 4 * n for m, n in per.items()})


def test_mean_update_is_the_welford_mean():
    """The mean-only lane gives the bits of window_step's mean (the products' windows)."""
    for fmt in ("c3x", "float64"):
        ar = make_arith(fmt)
        x = np.random.default_rng(3).normal(size=50) * 7.0 + 3.0
        mean = ar.encode(0.0)
        for n, v in enumerate(x, start=1):
            mean = mean_update(mean, ar.encode(v), window_inverse(n, ar=ar), ar=ar)
        want = window_run(x, n_window=50, ar=ar)[0][0]
        assert float(ar.decode(mean)) == float(want)


def test_amplitudes_need_eight_twelve_or_sixteen_means():
    with pytest.raises(ValueError, match="8, 12 or 16 product means"):
        order_amplitudes([0.0] * 6, ar=make_arith("float64"))


@pytest.mark.parametrize("fmt, u", [("float64", 2.0 ** -53), ("c3x", 2.0 ** -23)])
def test_third_order_by_angle_addition(fmt, u):
    """3X from cos 3phi = c2 c - s2 s, sin 3phi = s2 c + c2 s: the 3X amplitudes of a signal
    with a known 3X part (the oracle: the amplitudes written into it), the 1X / 2X ones as
    before.  Bound as test_amplitudes_of_whole_revolutions, with 3 u more for the angle
    addition's two products and sum."""
    ar = make_arith(fmt)
    y1, y2, phi = _signal()
    y1, y2 = y1 + 4.0 * np.cos(3 * phi + 0.7), y2 + 1.5 * np.sin(3 * phi)
    products = order_products(ar.encode(y1), ar.encode(y2), ar.encode(phi), ar=ar,
                              orders=ORDERS_3X)
    assert len(products) == len(product_names(ORDERS_3X)) == 12
    means = [window_run(ar.decode(p), n_window=N, ar=ar)[0] for p in products]
    got = np.array([float(ar.decode(a)[0]) for a in
                    order_amplitudes([ar.encode(m) for m in means], ar=ar)])
    true = np.concatenate([TRUE, [4.0, 1.5]])
    ymax = max(np.abs(y1).max(), np.abs(y2).max())
    bound = (4 * N * u * ymax) if fmt == "float64" else (9 + N) * u * ymax + 4 * u * true
    assert np.all(np.abs(got - true) <= bound), (got - true, bound)
    assert amplitude_names(ORDERS_3X)[4:] == ("amp(y1,3X)", "amp(y2,3X)")


def test_other_order_sets_refused():
    with pytest.raises(ValueError, match="orders must be"):
        order_products(0.0, 0.0, 0.0, ar=make_arith("float64"), orders=(1,))


@pytest.mark.parametrize("fmt, u", [("float64", 2.0 ** -53), ("c3x", 2.0 ** -23)])
def test_half_order_from_the_revolution_parity(fmt, u):
    """½X: the keyphasor's half angle phi/2 + pi p (p the revolution parity,
    dsp.keyphasor.half_angle) gives a subharmonic's amplitude over whole revolution pairs.
    Oracle: the amplitudes written into the signal.  The half angle adds its own sin/cos (3 u)
    and the product (1 u) to the bound of test_amplitudes_of_whole_revolutions.  The window is
    20 whole pairs of turns (320 samples of 8 per turn), so every other order averages out
    exactly and the absent 2X, 3X come out at rounding level."""
    ar = make_arith(fmt)
    n = 320                                              # 40 turns = 20 whole pairs
    turn, step = np.divmod(np.arange(n), 8)              # 8 samples per turn (25 Hz at 200 Hz)
    phi = 2 * math.pi * step / 8                         # as the keyphasor: 0 at each pulse
    half = phi / 2 + math.pi * (turn % 2)
    y1 = 30 * np.cos(phi - 0.4) + 6 * np.cos(half + 0.3)
    y2 = 20 * np.sin(phi - 0.4) + 2.5 * np.sin(half)
    products = order_products(ar.encode(y1), ar.encode(y2), ar.encode(phi), ar=ar,
                              orders=ORDERS_SIGNAL, half=ar.encode(half))
    assert len(products) == len(product_names(ORDERS_SIGNAL)) == 16
    means = [window_run(ar.decode(p), n_window=n, ar=ar)[0] for p in products]
    got = np.array([float(ar.decode(a)[0]) for a in
                    order_amplitudes([ar.encode(m) for m in means], ar=ar)])
    true = np.array([6.0, 2.5, 30.0, 20.0, 0.0, 0.0, 0.0, 0.0])
    ymax = max(np.abs(y1).max(), np.abs(y2).max())
    bound = (4 * n * u * ymax) if fmt == "float64" else (10 + n) * u * ymax + 4 * u * true
    assert np.all(np.abs(got - true) <= bound + 1e-9), (got - true, bound)
    assert amplitude_names(ORDERS_SIGNAL)[:2] == ("amp(y1,0.5X)", "amp(y2,0.5X)")
    with pytest.raises(ValueError, match="half angle"):
        order_products(0.0, 0.0, 0.0, ar=ar, orders=ORDERS_SIGNAL)

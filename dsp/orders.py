"""Order tracking: the probes' ½X, 1X, 2X and 3X components, synchronous with the shaft (keyphasor),
by a joint least-squares fit over each window.

A probe signal's order-k component is A_k cos(k phi - alpha_k), phi the keyphasor angle
(dsp.keyphasor): the amplitude of the 1X, 2X vectors a condition-monitoring system reads from a
keyphasor-referenced probe [API 670; Bently, Fundamentals of Rotating Machinery Diagnostics,
ch. 5].  They are the features the paper's rotor model cannot give at constant speed (there a
1X response satisfies y'' = -Omega^2 y exactly and the forcing gain is not identified,
docs/results.md).  An eddy-current probe reports its gap -- hundreds of micrometres -- plus the
vibration, and a window of N samples is not a whole number of revolutions, so demodulating
y e^{-jk phi} alone leaks the gap and the other orders into every amplitude.  Instead each
window fits, per probe, the model

    y(n) = a_0 + sum_k (a_k cos(k phi_n) + b_k sin(k phi_n)) + e(n)          (1)

by least squares over the basis b = [1, cos k phi, sin k phi] (k in ``orders``):
A_k = sqrt(a_k^2 + b_k^2), and the residual power mean(e^2) is what the tracked orders leave
(dsp.signal_stats: the non-synchronous RMS).  The normal equations are window means:

    G = mean(b b^T),   r = mean(y b),   G [a_0 a b]^T = r.                         (2)

G needs no product per sample: with psi the base angle (phi, or the ½X half angle theta =
phi / 2 + pi p of dsp.keyphasor.half_angle, of which every tracked order is a whole multiple
n = 2k), angle addition reduces every product of the basis to one harmonic,

    cos m psi cos n psi = (cos (m - n) psi + cos (m + n) psi) / 2
    sin m psi sin n psi = (cos (m - n) psi - cos (m + n) psi) / 2                  (3)
    cos m psi sin n psi = (sin (m + n) psi + sin (n - m) psi) / 2,

so the window keeps the means C_h, S_h of cos h psi, sin h psi over the harmonics h of
:func:`harmonics` -- the tracked n, their sums and differences (½X..3X: h = 1..8, 10, 12; 1X, 2X:
1..4) -- shared by both probes. The DC is taken out before anything is multiplied: each probe
keeps its value at the window's first sample (plus :data:`NUDGE`), o_i, and the products are of
y' = y - o_i, exact in floating point (both words carry the probe's gap: Sterbenz), a few times
the vibration in size whatever the gap (no 1000 um gap times cos in a fixed-point word). The
constant of (1) absorbs o_i, so the fit is the same. Eliminating a_0 (the first Cholesky step,
pivot 1) leaves the centred system of order D = 2 K (K orders),

    G~_uv = mean(b_u b_v) - m_u m_v,   r~_u = mean(y' b_u) - mean(y') m_u,          (4)

m_u = mean(b_u) (a C_n or S_n), solved by Cholesky with a pivot floor (dsp.cholesky:
:data:`PIVOT_FLOOR`; a basis function that keeps less than 2**-10 of its power after the
earlier ones are projected out -- an order aliased onto another, or no angle at all -- gets
coefficient 0).  With z = L^-1 r~ (forward substitution),

    mean(e^2) = var(y') - ||z||^2,   var(y') = mean(y'^2) - mean(y')^2               (5)

(x^T G x = r^T G^-1 r = ||L^-1 r||^2 for the fitted waveform's power), then x = L^-T z.

Per sample (:func:`order_offsets`, :func:`order_lanes`): o_i = y_i + NUDGE at the window's
first sample (ADDF, LDFcond, STF each); sin and cos of phi (the chain's registers, dsp.chain)
and with ½X of the half angle (its own routines); every other harmonic by angle addition from
two known ones (the largest known h <= n / 2 and n - h; 4 MPYF, 1 ADDF, 1 SUBF); y'_i (SUBF),
y'_i^2 with ``residual``, y'_i cos n psi, y'_i sin n psi: each lane word stored (STF) for the
window's running mean (dsp.window_stats.mean_update). At a window end (:func:`order_fit`): the
entries of (4) from the harmonic means as the factorisation reads them (an ADDF or SUBF, the
MPYF by 1/2, the MPYF and SUBF of the centring), per probe the right-hand side (MPYF, SUBF
each), dsp.cholesky's factorisation once and its substitutions per probe, per amplitude 2 MPYF
+ ADDF, the floor (CMPF, LDFcond: sqrt(0)'s rsqrt would count overflows), sqrt, STF; with
``residual`` per probe (5): 2 MPYF, 1 + D SUBF. """
from __future__ import annotations

from dsp.cholesky import backward, cholesky, forward

__all__ = ["ORDERS", "ORDERS_3X", "ORDERS_SIGNAL", "PIVOT_FLOOR", "NUDGE", "POWER_FLOOR",
           "AMPLITUDE_NAMES", "harmonics", "lane_names", "amplitude_names", "fit_scratch_words",
           "order_offsets",
           "order_lanes", "order_fit"]

ORDERS = (1, 2)
"""The orders tracked by default (tables with ``orders``)."""
ORDERS_3X = (1, 2, 3)
"""1X, 2X and 3X."""
ORDERS_SIGNAL = (0.5, 1, 2, 3)
"""The orders tracked with the signal features (tables with ``signal``): ½X (a subharmonic of
looseness and rub) from the keyphasor's half angle (dsp.keyphasor.half_angle), then 1X-3X."""
PIVOT_FLOOR = 2.0 ** -10
"""Cholesky pivots at or below this (of a basis function's power, at most 1/2) drop the basis
function from the window's fit (dsp.cholesky)."""
NUDGE = 2.0 ** -8
"""Added to the first sample's y for the DC reference (in the probe's unit): any reference
gives the same fit (the constant of (1) absorbs it), and this one keeps the first sample's y'
off an exact zero, whose rounded running means would raise the C3x's underflow flag (RND of
0) on every lane of every window."""
POWER_FLOOR = 2.0 ** -100
"""Powers are clamped here before a sqrt, not at 0: sqrt(0) is 0 but its rsqrt's Newton steps
run on the saturated seed and count overflows (dsp.formats.elementary), which must stay a
health record.  sqrt(2**-100) = 2**-50 um: zero for any purpose."""


def _check(orders: tuple) -> None:
    if orders not in (ORDERS, ORDERS_3X, ORDERS_SIGNAL):
        raise ValueError(f"orders must be {ORDERS}, {ORDERS_3X} or {ORDERS_SIGNAL}, got "
                         f"{orders!r}")


def _multiples(orders: tuple) -> tuple[int, ...]:
    """Each order as a whole multiple n of the base angle (the half angle with ½X)."""
    return tuple(int(2 * k) for k in orders) if 0.5 in orders else tuple(orders)


def _base(orders: tuple) -> int:
    """Base-angle multiples per order: 2 with ½X (psi = theta), else 1 (psi = phi)."""
    return 2 if 0.5 in orders else 1


def harmonics(orders: tuple = ORDERS) -> tuple[int, ...]:
    """The harmonics h of the base angle whose window means C_h, S_h the Gram matrix (3) needs:
    the tracked multiples, their pairwise sums and their nonzero differences."""
    _check(orders)
    n = _multiples(orders)
    return tuple(sorted(set(n) | {a + b for a in n for b in n}
                        | {abs(a - b) for a in n for b in n if a != b}))


def _order(h: int, orders: tuple) -> str:
    return f"{h / _base(orders):g}"


def lane_names(orders: tuple = ORDERS, *, residual: bool = False) -> tuple[str, ...]:
    """The per-sample lane words of :func:`order_lanes`, in its order: cos, sin of every
    harmonic (named by its order: cos1.5 = cos 1.5 phi), then per probe y', (y'^2 with
    ``residual``) and y' cos, y' sin of each tracked order."""
    out = [f"{f}{_order(h, orders)}" for h in harmonics(orders) for f in ("cos", "sin")]
    for i in (1, 2):
        out += [f"y{i}"] + ([f"y{i}sq"] if residual else [])
        out += [f"y{i}{f}{k:g}" for k in orders for f in ("c", "s")]
    return tuple(out)


def amplitude_names(orders: tuple = ORDERS) -> tuple[str, ...]:
    """The amplitude features, in :func:`order_fit`'s order (order-major, then probe)."""
    return tuple(f"amp(y{i},{k:g}X)" for k in orders for i in (1, 2))


AMPLITUDE_NAMES = amplitude_names(ORDERS)


def fit_scratch_words(orders: tuple = ORDERS, *, residual: bool = False) -> int:
    """Words :func:`order_fit` stores before its amplitudes (dsp.cholesky's schedule): L's
    strict lower triangle and the D pivots' 1 / L_jj, per probe z (x over it), and with
    ``residual`` the two powers."""
    d = 2 * len(orders)
    return d * (d - 1) // 2 + d + 2 * d + (2 if residual else 0)


def order_offsets(offsets: list, y1, y2, first, *, ar) -> list:
    """The probes' DC references o_1, o_2 (words) after this sample: y_i + :data:`NUDGE` at
    the window's ``first`` sample (bool or bool array), else kept -- LDF, ADDF, LDF, LDFcond,
    STF each."""
    nudge = ar.const(NUDGE)
    return [ar.store(ar.where(first, ar.add(ar.load(y), nudge), ar.load(o)))
            for o, y in zip(offsets, (y1, y2))]


def _rotate(a: tuple, b: tuple, ar) -> tuple:
    """(cos, sin) of the sum of two angles from theirs: 4 MPYF, SUBF, ADDF."""
    (ca, sa), (cb, sb) = a, b
    return ar.sub(ar.mul(ca, cb), ar.mul(sa, sb)), ar.mac(ar.mul(sa, cb), ca, sb)


def order_lanes(y1, y2, offsets: list, phi, *, ar, orders: tuple = ORDERS,
                residual: bool = False, half=None, sc=None) -> list:
    """The lane words of one sample, in :func:`lane_names` order.

    Parameters
    ----------
    y1, y2 : words
        The probe displacements (as the acquisition stored them).
    offsets : list of 2 words
        The window's DC references (:func:`order_offsets`, already updated for this sample).
    phi : word
        The keyphasor angle, reduced modulo 2 pi (as the keyphasor stored it).
    ar : Arith
        The number format.
    orders : tuple
        :data:`ORDERS` (1X, 2X), :data:`ORDERS_3X` (1X, 2X, 3X) or :data:`ORDERS_SIGNAL` (½X,
        1X, 2X, 3X).
    residual : bool
        Also y'^2 per probe (the window's power, for the fit's residual).
    half : word, optional
        The ½X angle phi/2 + pi p (dsp.keyphasor.half_angle), needed by ``ORDERS_SIGNAL``: its
        own sin and cos.
    sc : tuple, optional
        (sin phi, cos phi) registers already computed (the chain's, dsp.chain): then ``phi`` is
        neither loaded nor passed through sin and cos.
    """
    _check(orders)
    if (0.5 in orders) != (half is not None):
        raise ValueError("the half angle goes with the ½X order, and only with it")
    s, c = sc if sc is not None else (ar.sin(p := ar.load(phi)), ar.cos(p))
    known = {_base(orders): (c, s)}
    if half is not None:
        h = ar.load(half)
        known[1] = (ar.cos(h), ar.sin(h))
    for n in harmonics(orders):
        if n not in known:
            a = max(m for m in known if m <= n // 2 and n - m in known)
            known[n] = _rotate(known[a], known[n - a], ar)
    words = [ar.store(v) for n in harmonics(orders) for v in known[n]]
    for y, o in zip((y1, y2), offsets):
        yd = ar.sub(ar.load(y), ar.load(o))
        words.append(ar.store(yd))
        if residual:
            words.append(ar.store(ar.mul(yd, yd)))
        words += [ar.store(ar.mul(yd, f)) for n in _multiples(orders) for f in known[n]]
    return words


def order_fit(means: list, *, ar, orders: tuple = ORDERS, residual: bool = False) -> tuple:
    """(amplitudes, residual powers) of a window from its lanes' means (words in
    :func:`lane_names` order): the amplitude words A_k of both probes in
    :func:`amplitude_names` order, and with ``residual`` the two words mean(e_i^2) of (5)
    (else an empty list)."""
    names = lane_names(orders, residual=residual)
    if len(means) != len(names):
        raise ValueError(f"expected {len(names)} lane means for orders {orders}, got "
                         f"{len(means)}")
    at = dict(zip(names, means))
    base = _base(orders)
    harm = {h: (at[f"cos{_order(h, orders)}"], at[f"sin{_order(h, orders)}"])
            for h in harmonics(orders)}
    basis = [(n, f) for n in _multiples(orders) for f in (0, 1)]      # 0: cos, 1: sin
    half = ar.const(0.5)

    def mean_of(n: int, f: int):
        """mean cos n psi (f 0) or sin n psi (f 1) as a register; None for sin 0."""
        if n == 0:
            return ar.const(1.0) if f == 0 else None
        return ar.load(harm[n][f])

    def entry(u: int, v: int):
        """G~_uv of (4), by (3)."""
        (nu, fu), (nv, fv) = basis[u], basis[v]
        if fu == fv:                       # cos cos, sin sin: C(|nu - nv|) +- C(nu + nv)
            dif, tot = mean_of(abs(nu - nv), 0), mean_of(nu + nv, 0)
            pair = ar.add(dif, tot) if fu == 0 else ar.sub(dif, tot)
        else:                              # cos m sin n: S(m + n) + S(n - m)
            m, n = (nu, nv) if fu == 0 else (nv, nu)
            tot, dif = mean_of(m + n, 1), mean_of(abs(n - m), 1)
            pair = tot if dif is None else ar.add(tot, dif) if n > m else ar.sub(tot, dif)
        prod = ar.mul(mean_of(nu, fu), mean_of(nv, fv))
        return ar.sub(ar.mul(half, pair), prod)

    d = len(basis)
    lower, inv = cholesky(entry, d, ar=ar, floor=PIVOT_FLOOR)
    coef, powers = [], []
    for i in (1, 2):
        ybar = ar.load(at[f"y{i}"])
        rhs = [ar.sub(ar.load(at[f"y{i}{'cs'[f]}{n / base:g}"]), ar.mul(ybar, mean_of(n, f)))
               for n, f in basis]
        z = forward(lower, inv, rhs, ar=ar)
        if residual:
            power = ar.sub(ar.load(at[f"y{i}sq"]), ar.mul(ybar, ybar))
            for w in z:
                zj = ar.load(w)
                power = ar.sub(power, ar.mul(zj, zj))
            powers.append(ar.store(power))
        coef.append(backward(lower, inv, z, ar=ar))
    floor = ar.const(POWER_FLOOR)
    amps = []
    for j in range(len(orders)):
        for x in coef:
            a, b = ar.load(x[2 * j]), ar.load(x[2 * j + 1])
            sq = ar.mac(ar.mul(a, a), b, b)
            amps.append(ar.store(ar.sqrt(ar.where(ar.lt(sq, floor), floor, sq))))
    return amps, powers

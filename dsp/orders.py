"""Order tracking: the probes' ½X, 1X, 2X and 3X components, synchronous with the shaft (keyphasor).

A probe signal's order-k component is y_k(t) = A_k cos(k phi(t) - alpha_k), phi the keyphasor
angle (dsp.keyphasor).  Over a window of whole revolutions the means of the products

    y cos(k phi) -> (A_k / 2) cos(alpha_k),    y sin(k phi) -> (A_k / 2) sin(alpha_k)

(the other orders and the broadband part average out), so A_k = 2 sqrt(Mc^2 + Ms^2): the
amplitude of the 1X and 2X vectors a condition-monitoring system reads from a keyphasor-
referenced probe [API 670; Bently, Fundamentals of Rotating Machinery Diagnostics, ch. 5].
They are the features the paper's rotor model cannot give at constant speed: there a 1X
response satisfies y'' = -Omega^2 y exactly, so the CT regression explains y by y'' alone and
the forcing gain (hence e) is not identified (docs/results.md).  A window of N samples is not a
whole number of revolutions; the leakage of the other orders into the means is O(1 / (Omega N
T)) of their amplitude, the same on every window, which the network learns.

Per sample (:func:`order_products`): sin(phi), cos(phi) (dsp.formats.elementary routines),
cos 2phi = c^2 - s^2, sin 2phi = 2 s c, with 3X cos 3phi = c2 c - s2 s, sin 3phi = s2 c + c2 s
(angle addition: no third sin/cos call), and the 4 per order products, stored -- the window keeps
their running means (dsp.window_stats.mean_update).  At a window end (:func:`order_amplitudes`): one
amplitude per order and probe.  Schedule: registers phi, y1, y2, s, c, c2, s2 (c3, s3) and one
product; 3 LDF, 12 MPYF, 1 SUBF, 8 STF, the sin and cos routines (3X: 4 MPYF, 1 SUBF, 1 ADDF,
4 MPYF, 4 STF more); window end per amplitude 2 LDF, 2 MPYF, 1 ADDF (mac), sqrt, 1 MPYF, 1 STF.
"""

from __future__ import annotations

__all__ = ["ORDERS", "ORDERS_3X", "ORDERS_SIGNAL", "PRODUCT_NAMES", "AMPLITUDE_NAMES",
           "product_names", "amplitude_names", "order_products", "order_amplitudes"]

ORDERS = (1, 2)
"""The orders tracked by default (tables with ``orders``)."""
ORDERS_3X = (1, 2, 3)
"""1X, 2X and 3X (3X by angle addition)."""
ORDERS_SIGNAL = (0.5, 1, 2, 3)
"""The orders tracked with the signal features (tables with ``signal``): ½X (a subharmonic of
looseness and rub) from the keyphasor's half angle (dsp.keyphasor.half_angle), then 1X-3X."""


def product_names(orders: tuple = ORDERS) -> tuple[str, ...]:
    """The per-sample products, in :func:`order_products`' order (y1 cos phi, y1 sin phi, ...)."""
    return tuple(f"y{i}{f}{k:g}" for k in orders for i in (1, 2) for f in ("c", "s"))


def amplitude_names(orders: tuple = ORDERS) -> tuple[str, ...]:
    """The window features, in :func:`order_amplitudes`' order."""
    return tuple(f"amp(y{i},{k:g}X)" for k in orders for i in (1, 2))


PRODUCT_NAMES = product_names(ORDERS)
AMPLITUDE_NAMES = amplitude_names(ORDERS)


def order_products(y1, y2, phi, *, ar, orders: tuple = ORDERS, half=None, sc=None) -> list:
    """The words y_i cos(k phi), y_i sin(k phi) (k in ``orders``, i = 1, 2) of one sample.

    Parameters
    ----------
    y1, y2 : words
        The probe displacements (as the acquisition stored them).
    phi : word
        The keyphasor angle, reduced modulo 2 pi (as the keyphasor stored it).
    ar : Arith
        The number format.
    orders : tuple
        :data:`ORDERS` (1X, 2X), :data:`ORDERS_3X` (1X, 2X, 3X) or :data:`ORDERS_SIGNAL` (½X,
        1X, 2X, 3X).
    half : word, optional
        The ½X angle phi/2 + pi p (dsp.keyphasor.half_angle), needed by ``ORDERS_SIGNAL``: its
        own sin and cos.
    sc : tuple, optional
        (sin phi, cos phi) registers already computed (the chain's, dsp.chain): then ``phi`` is
        neither loaded nor passed through sin and cos.
    """
    if orders not in (ORDERS, ORDERS_3X, ORDERS_SIGNAL):
        raise ValueError(f"orders must be {ORDERS}, {ORDERS_3X} or {ORDERS_SIGNAL}, got "
                         f"{orders!r}")
    if (orders == ORDERS_SIGNAL) != (half is not None):
        raise ValueError("the half angle goes with the ½X order, and only with it")
    s, c = sc if sc is not None else (ar.sin(p := ar.load(phi)), ar.cos(p))
    c2 = ar.sub(ar.mul(c, c), ar.mul(s, s))
    s2 = ar.mul(ar.const(2.0), ar.mul(s, c))
    basis = [(c, s), (c2, s2)]
    if orders != ORDERS:
        basis.append((ar.sub(ar.mul(c2, c), ar.mul(s2, s)), ar.mac(ar.mul(s2, c), c2, s)))
    if half is not None:
        h = ar.load(half)
        basis.insert(0, (ar.cos(h), ar.sin(h)))
    y = (ar.load(y1), ar.load(y2))
    return [ar.store(ar.mul(yi, f)) for ck, sk in basis for yi in y for f in (ck, sk)]


def order_amplitudes(means: list, *, ar) -> list:
    """The amplitude words 2 sqrt(Mc^2 + Ms^2) from the product means (words, in
    :func:`product_names` order: 8 for 1X / 2X, 12 with 3X, 16 with ½X)."""
    if len(means) not in (8, 12, 16):
        raise ValueError(f"expected 8, 12 or 16 product means, got {len(means)}")
    out = []
    for mc, ms in zip(means[0::2], means[1::2]):
        a, b = ar.load(mc), ar.load(ms)
        out.append(ar.store(ar.mul(ar.const(2.0), ar.sqrt(ar.mac(ar.mul(a, a), b, b)))))
    return out

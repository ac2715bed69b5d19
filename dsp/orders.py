"""Order tracking: the probes' 1X and 2X components, synchronous with the shaft (keyphasor).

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

Per sample (:func:`order_products`): sin(phi), cos(phi) (dsp.elementary routines), cos 2phi =
c^2 - s^2, sin 2phi = 2 s c, and the eight products, stored -- the window keeps their running
means (dsp.window_stats.mean_update).  At a window end (:func:`order_amplitudes`): the four
amplitudes.  Schedule: registers phi, y1, y2, s, c, c2, s2 and one product; 3 LDF, 12 MPYF, 1 SUBF,
8 STF, the sin and cos routines; window end per amplitude 2 LDF, 2 MPYF, 1 ADDF (mac), sqrt,
1 MPYF, 1 STF.
"""

from __future__ import annotations

__all__ = ["ORDERS", "PRODUCT_NAMES", "AMPLITUDE_NAMES", "order_products", "order_amplitudes"]

ORDERS = (1, 2)
PRODUCT_NAMES = tuple(f"y{i}{f}{k}" for k in ORDERS for i in (1, 2) for f in ("c", "s"))
"""The per-sample products, in :func:`order_products`' order (y1 cos phi, y1 sin phi, ...)."""
AMPLITUDE_NAMES = tuple(f"amp(y{i},{k}X)" for k in ORDERS for i in (1, 2))
"""The window features, in :func:`order_amplitudes`' order."""


def order_products(y1, y2, phi, *, ar) -> list:
    """The eight words y_i cos(k phi), y_i sin(k phi) (k = 1, 2; i = 1, 2) of one sample.

    Parameters
    ----------
    y1, y2 : words
        The probe displacements (as the acquisition stored them).
    phi : word
        The keyphasor angle, reduced modulo 2 pi (as the keyphasor stored it).
    ar : Arith
        The number format.
    """
    phi = ar.load(phi)
    s, c = ar.sin(phi), ar.cos(phi)
    c2 = ar.sub(ar.mul(c, c), ar.mul(s, s))
    s2 = ar.mul(ar.const(2.0), ar.mul(s, c))
    y = (ar.load(y1), ar.load(y2))
    return [ar.store(ar.mul(yi, f)) for ck, sk in ((c, s), (c2, s2)) for yi in y
            for f in (ck, sk)]


def order_amplitudes(means: list, *, ar) -> list:
    """The four amplitude words 2 sqrt(Mc^2 + Ms^2) from the eight product means (words, in
    :data:`PRODUCT_NAMES` order)."""
    if len(means) != len(PRODUCT_NAMES):
        raise ValueError(f"expected {len(PRODUCT_NAMES)} product means, got {len(means)}")
    out = []
    for mc, ms in zip(means[0::2], means[1::2]):
        a, b = ar.load(mc), ar.load(ms)
        out.append(ar.store(ar.mul(ar.const(2.0), ar.sqrt(ar.mac(ar.mul(a, a), b, b)))))
    return out

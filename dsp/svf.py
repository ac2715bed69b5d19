"""State variable filter (SVF): paper eq. (12) and Fig. 2, written once over ``dsp.formats.base``.

The SVF is an n-th order low-pass ``F(s) = 1 / (f0 + f1 s + ... + fn s^n)`` realised in state
form so that its states are the filtered signal and its first n-1 time derivatives (Young 1981,
paper ref. 23).  The prototype is Butterworth with cutoff ``cutoff`` rad/s (the paper: 4th order,
2*pi*200 rad/s); it is discretized at the sample rate ``fs`` *exactly* for a zero-order-hold
input (matrix exponential; docs/errata.md) or, optionally, by the
bilinear (Tustin) rule or exactly for a piecewise-linear input (first-order hold, 'foh').  FOH
removes most of the hold's error on the derivative states (docs/kernels.md: at 2 kHz with the
200 Hz SVF the identified xi bias drops from +6.4% to +0.2%) for n more output rows per sample.

Scaling.  The states are held in normalised time tau = cutoff * t:
``x[j] = y_F^(j) / cutoff**j``, so every coefficient and state is O(1) whatever the cutoff -- a
fixed-point word can hold them, and the derivative of order j is ``x[j] * deriv_scale[j]``.

Discrete form (as ``scipy.signal.dlsim``): at sample k the outputs are
``out[k] = C x[k] + D u[k]`` and the state advances ``x[k+1] = Ad x[k] + Bd u[k]``.  For ZOH,
C = I and D = 0, so the outputs *are* the stored state words and cost nothing.

Register / memory schedule of :func:`svf_step` (C3x)
    memory: n state words (ping-pong buffer: the new state goes to the other buffer, so no state
    is overwritten while still needed), the coefficient table (Ad, Bd[, C, D]) as words;
    registers: u (1), accumulator (1), product (1) -- 3 of 8, no spills.  Per row i:
    ``acc = Bd[i]*u; acc += Ad[i, j]*x[j]`` (MPYF with both operands from memory, ADDF), STF.
    Counts per call (ZOH): n*(n+1) MPYF, n*n ADDF, n*(2n+1) LDF, n STF.
    Bilinear and FOH add the output rows: n*(n+1) MPYF, n*n ADDF, n*(2n+1) LDF, n STF.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "SvfDesign", "SvfCoeffs", "svf_design", "svf_coeffs", "svf_init", "svf_step", "svf_run",
    "svf_reference", "check_words", "DEFAULT_CUTOFF",
]

DEFAULT_CUTOFF = 2.0 * np.pi * 200.0
_METHODS = ("zoh", "bilinear", "foh")


@dataclass(frozen=True)
class SvfDesign:
    """Float64 design of the SVF (host side).

    Attributes
    ----------
    order, cutoff, fs, method : the design parameters.
    f : (order+1,) prototype denominator f0..fn in normalised time (f0 = fn = 1).
    a_d, b_d : discrete state matrices, x[k+1] = a_d x[k] + b_d u[k].
    c_d, d_d : output matrices (None for ZOH: the outputs are the states).
    deriv_scale : (order,) ``cutoff**j``: y_F^(j) = x[j] * deriv_scale[j].
    """

    order: int
    cutoff: float
    fs: float
    method: str
    f: np.ndarray
    a_d: np.ndarray
    b_d: np.ndarray
    c_d: np.ndarray | None
    d_d: np.ndarray | None
    deriv_scale: np.ndarray


@dataclass(frozen=True)
class SvfCoeffs:
    """The design quantized to one number format: tables of memory words (``ar.encode``)."""

    design: SvfDesign
    a: tuple
    b: tuple
    c: tuple | None
    d: tuple | None


def check_words(name: str, words, *, length: int | None = None) -> None:
    """Raise ValueError naming ``name`` if ``words`` is mis-shaped or holds a non-finite value.

    ``words`` is one word or a sequence of ``length`` words; each word is a scalar or an array
    of one batch shape.  Integer words (c3x, fixed) are finite by construction.
    """
    seq = list(words) if length is not None else [words]
    if length is not None and len(seq) != length:
        raise ValueError(f"{name}: expected {length} words, got {len(seq)}")
    shapes = {np.shape(w) for w in seq}
    if len(shapes) > 1:
        raise ValueError(f"{name}: words of different batch shapes {sorted(shapes)}")
    for w in seq:
        a = np.asarray(w)
        if a.dtype.kind == "f" and not np.all(np.isfinite(a)):
            raise ValueError(f"{name}: non-finite value")
        if a.dtype.kind not in "fiu":
            raise ValueError(f"{name}: not a numeric word (dtype {a.dtype})")


def svf_design(*, order: int = 4, cutoff: float = DEFAULT_CUTOFF, fs: float = 200.0,
               method: str = "zoh") -> SvfDesign:
    """Design the Butterworth SVF of eq. (12) and discretize it at ``fs``.

    Parameters
    ----------
    order : int
        Filter order n >= 1; states give derivatives 0..n-1.
    cutoff : float
        Butterworth cutoff in rad/s (paper: 2*pi*200).
    fs : float
        Sample rate in Hz.
    method : {'zoh', 'bilinear', 'foh'}
        Exact zero-order-hold discretization (matrix exponential), Tustin, or exact
        first-order hold (scipy.signal.cont2discrete).

    Returns
    -------
    SvfDesign
    """
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order < 1:
        raise ValueError(f"order must be an integer >= 1, got {order!r}")
    if not np.isfinite(cutoff) or cutoff <= 0:
        raise ValueError(f"cutoff must be finite and > 0 rad/s, got {cutoff!r}")
    if not np.isfinite(fs) or fs <= 0:
        raise ValueError(f"fs must be finite and > 0 Hz, got {fs!r}")
    if method not in _METHODS:
        raise ValueError(f"method must be one of {_METHODS}, got {method!r}")
    import scipy.signal  # here, not at import: loading scipy slows every command's start
    n = int(order)
    _, den = scipy.signal.butter(n, 1.0, analog=True)     # highest power first, monic
    f = np.asarray(den[::-1], dtype=np.float64)            # f0 .. fn
    a_c = np.zeros((n, n))
    a_c[:-1, 1:] = np.eye(n - 1)
    a_c[-1, :] = -f[:-1] / f[-1]
    b_c = np.zeros(n)
    b_c[-1] = f[0] / f[-1]                                 # unit DC gain
    h = float(cutoff) / float(fs)                          # the step in normalised time
    if method == "zoh":
        a_d, b_d = _zoh(a_c, b_c, h)
        c_d = d_d = None
    else:
        a_d, b2, c2, d2, _ = scipy.signal.cont2discrete(
            (a_c, b_c[:, None], np.eye(n), np.zeros((n, 1))), h, method=method)
        b_d, c_d, d_d = b2[:, 0], c2, d2[:, 0]
    return SvfDesign(n, float(cutoff), float(fs), method, f, a_d, b_d, c_d, d_d,
                     float(cutoff) ** np.arange(n))


def _zoh(a_c: np.ndarray, b_c: np.ndarray, h: float):
    """Exact ZOH: expm([[A, B], [0, 0]] h) = [[Ad, Bd], [0, I]]."""
    import scipy.linalg
    n = a_c.shape[0]
    m = np.zeros((n + 1, n + 1))
    m[:n, :n], m[:n, n] = a_c * h, b_c * h
    e = scipy.linalg.expm(m)
    return e[:n, :n], e[:n, n]


def svf_coeffs(design: SvfDesign, *, ar) -> SvfCoeffs:
    """Quantize the design's tables to ``ar``'s memory words (host side, as an assembler)."""
    def table(m):
        return tuple(tuple(ar.encode(float(v)) for v in row) for row in m)
    c = None if design.c_d is None else table(design.c_d)
    d = None if design.d_d is None else tuple(ar.encode(float(v)) for v in design.d_d)
    return SvfCoeffs(design, table(design.a_d), tuple(ar.encode(float(v)) for v in design.b_d),
                     c, d)


def svf_init(coeffs: SvfCoeffs, *, ar, batch: tuple = ()) -> list:
    """Zero state of ``coeffs``' filter: ``order`` words of ``ar``, each of shape ``batch``."""
    zero = ar.encode(np.zeros(batch)) if batch else ar.encode(0.0)
    return [zero for _ in range(coeffs.design.order)]


def _rows(ar, mat, vec, x, u):
    """[store(vec[i]*u + sum_j mat[i][j]*x[j]) for each row i] -- acc, product, u in registers."""
    out = []
    for row, vi in zip(mat, vec):
        acc = ar.mul(ar.load(vi), u)
        for mij, xj in zip(row, x):
            acc = ar.mac(acc, ar.load(mij), ar.load(xj))
        out.append(ar.store(acc))
    return out


def svf_step(state: list, u, coeffs: SvfCoeffs, *, ar) -> tuple[list, list]:
    """One sample of the SVF.

    Parameters
    ----------
    state : list of words
        x[k], ``order`` words (normalised derivatives of the filtered signal).
    u : register value
        The input sample (already loaded or computed in a register).
    coeffs : SvfCoeffs
        Tables in ``ar``'s words.
    ar : Arith
        The number format.

    Returns
    -------
    (new_state, outputs) : x[k+1] and the outputs at k (words; for ZOH ``outputs is state``).
    """
    check_words("state", state, length=coeffs.design.order)
    if coeffs.c is None:
        outputs = state
    else:
        outputs = _rows(ar, coeffs.c, coeffs.d, state, u)
    return _rows(ar, coeffs.a, coeffs.b, state, u), outputs


def svf_run(x, coeffs: SvfCoeffs, *, ar) -> np.ndarray:
    """Filter a record ``x`` (shape (K,) or (K, batch...)) with ``coeffs`` in ``ar``.

    Returns the outputs (K, order, ...) as float64 decodes of the words (observation only).
    """
    x = np.asarray(x, dtype=np.float64)
    if x.ndim < 1 or x.shape[0] < 1:
        raise ValueError(f"x must have a leading time axis, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError("x: non-finite sample")
    state = svf_init(coeffs, ar=ar, batch=x.shape[1:])
    out = np.empty((x.shape[0], coeffs.design.order) + x.shape[1:])
    for k in range(x.shape[0]):
        u = ar.load(ar.encode(x[k]))
        state, o = svf_step(state, u, coeffs, ar=ar)
        out[k] = [ar.decode(w) for w in o]
    return out


def svf_reference(x, design: SvfDesign) -> np.ndarray:
    """Plain float64 SVF of record ``x`` (K,) by scipy.signal.dlsim on ``design``: the oracle.

    Returns the outputs (K, order) in the kernel's normalised units.
    """
    import scipy.signal
    x = np.asarray(x, dtype=np.float64)
    n = design.order
    c = np.eye(n) if design.c_d is None else design.c_d
    d = np.zeros((n, 1)) if design.d_d is None else design.d_d[:, None]
    _, y, _ = scipy.signal.dlsim((design.a_d, design.b_d[:, None], c, d, 1.0), x)
    return y

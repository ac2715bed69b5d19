"""Features: the window features of recordings, as the firmware computes them, and their names.

:func:`extract` asks the firmware model for them in one call
(firmware_model.target.window_features): the path ``rotorfdi run`` takes -- acquisition and ADC,
keyphasor, SVF + RLS chain, coefficients, order products, window lanes, window ends -- in
whatever number format is given (float64 for training, c3x to see what the chip computes), so
training and recall agree on what a window is, bit for bit (tests/test_features.py).
:func:`coefficients` is the per-sample coefficient history (the paper's Fig. 9), from the same
kernels (dsp.keyphasor, dsp.chain, dsp.rotor_models through dsp.trace.compiled_chain).

Per-sample coefficients (paper Table I / section I):
  case 1 (ct): omega01, omega02 (rad/s), xi1, xi2, e (um; the mean of the two probes' estimates,
               eqs. 36-38 corrected, docs/errata.md)
  case 2 (dt): the ARX parameters theta_1, theta_2 (eqs. 45-47): a1, a2, b1, b2 per probe
               (b1, b2 of f1(k), f2(k)), or with ``forcing_lags`` eq. (45) as printed, a1, a2,
               b1..b4 (b1, b2 of f1(k), f1(k-1); b3, b4 of f2(k), f2(k-1)); docs/errata.md
Features are the mean and standard deviation of each coefficient over consecutive windows of N
samples, after a settling time that lets the keyphasor and the RLS converge; with ``orders``
the order amplitudes follow, and with ``signal`` (the default) the probes' DC position and
spread (mean, std of y1, y2), the model residual's bias and RMS (mean, std of eps1, eps2), the
3X amplitudes, the non-synchronous RMS, the residual's crest factor and the 55-95 Hz band's RMS
and kurtosis (dsp.signal_stats, dsp.band) -- all by the firmware's own routines.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from dsp import rotor_models as rm
from dsp.formats.base import Arith
from dsp.orders import ORDERS, ORDERS_SIGNAL, amplitude_names
from dsp.signal_stats import SIGNAL_NAMES
from dsp.trace.compiled_chain import ct_run, dt_run, keyphasor_run
from firmware_model.program import chain_config, ct_coefficients
from firmware_model.tables import SIGNAL_LANES, FdiConfig, coefficient_names
from host.recording import Recording, pulse_rows

if TYPE_CHECKING:
    from firmware_model.target import TargetConfig

__all__ = ["default_config", "SETTLE_S", "FeatureSet", "coefficient_names", "feature_names",
           "keyphasor_inputs", "coefficients", "window_offsets", "extract"]

SETTLE_S = 2.0
"""Seconds discarded at the start of a recording while the keyphasor and the RLS converge."""


def default_config(model: str = "ct", **settings) -> FdiConfig:
    """The project's default front end for a model case (any FdiConfig field can be given).

    svf_cutoff 2 pi 30 rad/s: the paper's literal 2 pi 200 at 200 Hz sampling gives biased
    coefficients (docs/design.md "SVF and sample rate"); 2 pi 30 identifies the rotor.  lam 0.995:
    the RLS memory is ~200 samples, so the estimates keep moving and their spread over a window
    is informative.  window 200 samples: the paper's recall sets (12 s in 10 sets, less the
    settling time).  rls_form 'ud': Bierman's factorised RLS, which c3x computes as float64
    does (docs/results.md).  DT without eq. (45)'s forcing lags (``forcing_lags`` False): the
    model identifiable at constant speed (docs/errata.md).  ``orders`` True: the
    order-tracked amplitudes join the paper's features (dsp.orders; the paper's coefficients
    alone cannot tell imbalance at constant speed, docs/results.md).  ``signal`` (default: as
    ``orders``): mean and std of the probes (DC position, spread) and of the model residuals,
    3X, the non-synchronous RMS, the residual's crest factor and the RMS and kurtosis of the
    probes' 55-95 Hz band (dsp.signal_stats, dsp.band: what a broadband fault such as a
    bearing defect changes).
    """
    lags, orders = settings.get("forcing_lags", False), settings.get("orders", True)
    signal = settings.get("signal", orders)
    base = dict(model=model, n_features=len(feature_names(model, lags, orders, signal)),
                window=200, forcing="none" if model == "ct" else "unbalance",
                svf_cutoff=2 * math.pi * 30.0, lam=0.995, p0=1e3, rls_form="ud", orders=orders,
                signal=signal)
    return FdiConfig(**{**base, **settings})


@dataclass
class FeatureSet:
    """Window features X (n, F) with their names, the label and recording of each row."""

    x: np.ndarray
    names: tuple[str, ...]
    labels: np.ndarray
    recording: np.ndarray


def feature_names(model: str, forcing_lags: bool = False, orders: bool = False,
                  signal: bool = False) -> tuple[str, ...]:
    """Names of the window features, in the firmware's order: mean and std of each coefficient
    (and with ``signal`` of y1, y2, eps1, eps2), then (``orders``) the order amplitudes (1X,
    2X; ½X first and 3X last with ``signal``), then (``signal``) dsp.signal_stats.SIGNAL_NAMES."""
    lanes = coefficient_names(model, forcing_lags) + (SIGNAL_LANES if signal else ())
    amps = amplitude_names(ORDERS_SIGNAL if signal else ORDERS) if orders else ()
    return (tuple(f"{s}({c})" for c in lanes for s in ("mean", "std")) + amps
            + (SIGNAL_NAMES if signal else ()))


def keyphasor_inputs(rec: Recording) -> tuple[np.ndarray, np.ndarray]:
    """Per-sample pulse flag and delta (s from the pulse to the sample instant)."""
    pulse, delta = np.zeros(rec.n, dtype=bool), np.zeros(rec.n)
    rows = pulse_rows(rec.keyphasor, rec.t0, rec.fs)
    inside = (rows >= 0) & (rows < rec.n)
    rows, times = rows[inside], rec.keyphasor[inside]
    pulse[rows] = True
    delta[rows] = np.clip(rec.t[rows] - times, 0.0, np.nextafter(1.0 / rec.fs, 0.0))
    return pulse, delta


def coefficients(recs: list[Recording], cfg: FdiConfig, ar: Arith) -> np.ndarray:
    """Per-sample Welford window lanes (K, B, L) of equal-length recordings, as ``ar`` computes
    them: the coefficients (C), with ``cfg.signal`` y1, y2, eps1, eps2.  (The order lanes are
    not per-sample quantities of their own: their DC reference restarts with each window,
    dsp.orders.)"""
    kp = [keyphasor_inputs(r) for r in recs]
    pulse, delta = np.stack([p for p, _ in kp], 1), np.stack([d for _, d in kp], 1)
    ang = keyphasor_run(pulse, delta, fs=cfg.fs, ar=ar)
    rec = {"y1": np.stack([r.y1 for r in recs], 1), "y2": np.stack([r.y2 for r in recs], 1),
           "phi": ang["phi"], "dphi": ang["dphi"], "ddphi": ang["ddphi"]}
    if cfg.model == "ct":
        _, theta, eps = ct_run(rec, chain_config(cfg), ar=ar, residuals=True)  # (K, 2, 4, B)
        coef = _ct_coefficients(theta, cfg, ar)
    else:
        _, theta, eps = dt_run(rec, chain_config(cfg), ar=ar, residuals=True)  # (K, 2, d, B)
        coef = np.moveaxis(theta.reshape(theta.shape[0], 2 * rm.dt_dim(cfg.forcing_lags), -1),
                           1, 2)
    if cfg.signal:
        coef = np.concatenate([coef, np.stack([rec["y1"], rec["y2"], eps[:, 0], eps[:, 1]],
                                              -1)], -1)
    return coef


def _ct_coefficients(theta: np.ndarray, cfg: FdiConfig, ar: Arith) -> np.ndarray:
    """(K, B, 5) coefficients from a theta history (K, 2, 4, B), by the firmware's routine."""
    thetas = [[ar.encode(theta[:, probe, j]) for j in range(rm.CT_DIM)] for probe in (0, 1)]
    words = ct_coefficients(thetas, omega_s=cfg.svf_cutoff, ar=ar)
    return np.stack([np.asarray(ar.decode(w), dtype=np.float64) for w in words], axis=-1)


def window_offsets(k: int, cfg: FdiConfig, hop: int | None) -> list[int]:
    """Where the window grids start after settling, in samples, for ``k`` samples left: 0
    alone (consecutive windows, ``hop`` None), or every ``hop`` below one window length."""
    return [0] if hop is None else list(range(0, min(cfg.window, k - cfg.window + 1), hop))


def extract(recs: list[Recording], cfg: FdiConfig, *, fmt: str = "float64",
            hop: int | None = None, settle_s: float = SETTLE_S,
            card: TargetConfig | None = None) -> FeatureSet:
    """Window features of labelled recordings (label = metadata 'condition'), as the firmware
    computes them: firmware_model.target.window_features, the path ``rotorfdi run`` takes --
    acquisition and ADC of ``card`` (default: the default card's hardware front end), keyphasor,
    chain, lanes, window ends -- in ``fmt``, after ``settle_s``.

    ``hop=None``: consecutive windows (the firmware's decision windows); an integer: windows
    starting every ``hop`` samples (training sets, e.g. the paper's 128 per condition), each
    offset o < N of step ``hop`` one more replay of the window grid shifted by o.
    """
    from firmware_model.target import TargetConfig, window_features  # numba: only here
    if not recs:
        raise ValueError("no recordings given")
    rows: dict[int, np.ndarray] = {}        # recording -> its windows, by length group
    by_length: dict[int, list[int]] = {}
    for i, r in enumerate(recs):
        if abs(r.fs - cfg.fs) > 1e-9 * cfg.fs:
            raise ValueError(f"recording {r.metadata.get('path', i)}: sample rate {r.fs} Hz, "
                             f"features configured for {cfg.fs} Hz")
        by_length.setdefault(r.n, []).append(i)
    card = replace(card or TargetConfig(), fmt=fmt, settle_s=settle_s)
    settle = int(round(settle_s * cfg.fs))
    for n, idx in sorted(by_length.items()):
        k = n - settle
        if k < cfg.window:
            raise ValueError(f"recordings of {n} samples are shorter than settling + one window")
        got = window_features([recs[i] for i in idx], cfg, config=card,
                              offsets=window_offsets(k, cfg, hop))
        rows.update((i, x) for i, (_, x) in zip(idx, got))
    return FeatureSet(np.concatenate(list(rows.values())),
                      feature_names(cfg.model, cfg.forcing_lags, cfg.orders, cfg.signal),
                      np.array([recs[i].metadata.get("condition", "unknown")
                                for i, x in rows.items() for _ in x]),
                      np.concatenate([np.full(len(x), i) for i, x in rows.items()]))

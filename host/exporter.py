"""Network-tables export: a float64 network description -> the firmware's binary image.

Every value array is quantized to target words by ``dsp.formats.make_arith(fmt).encode`` (c3x: TI
RND rounding to C3x singles; qM.N: dsp.formats.fixed, round half up, a value out of range is
refused; ieee32: nearest binary32; float64: as is) and laid out by ``firmware_model.tables``, the
ABI the loader reads.  The image is loaded back before it is returned, so an image the firmware
would refuse is never written.  Layout: ``docs/tables.md``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dsp.formats import make_arith
from dsp.sonfin_tables import SonfinNetwork
from firmware_model.errors import TableValueError
from firmware_model.loader import check_description, load_tables
from firmware_model.tables import (
    FdiConfig,
    FeatureSelection,
    InputScaling,
    build_image,
    fixed_words,
    format_fields,
    format_name,
    reciprocal_words,
    values_to_words,
    words_to_values,
)
from host.atomic_write import write_atomic

__all__ = ["export_tables", "write_image"]

_REL_TOL = 2.0 ** -20      # float formats round with relative error <= 2**-24; more is overflow


def export_tables(network: SonfinNetwork, *, config: FdiConfig, selection: FeatureSelection,
                  scaling: InputScaling, number_format: str, var_formats=()) -> bytes:
    """Build the tables image of a trained network for one number format.

    Parameters
    ----------
    network : SonfinNetwork
        The trained network (float64 arrays).
    config : FdiConfig
        Model case, front end and decision settings the network was trained with.
    selection : FeatureSelection
        Pipeline indices and names of the network's inputs, in input order.
    scaling : InputScaling
        Per-input ``offset`` and ``scale``, applied on target as ``(x - offset) * scale``.
    number_format : str
        'float64', 'ieee32', 'c3x' or a Q format such as 'q8.24' (with ``var_formats``: the
        working format).
    var_formats : sequence of firmware_model.tables.VarFormat
        Per-variable memory formats (firmware_model.per_variable names); each must hold its max |x|.

    Returns
    -------
    bytes
        The sealed image, already validated by ``firmware_model.loader.load_tables``.

    Raises
    ------
    TableError
        A value that does not fit the format (naming the array), or an inconsistent description.
    """
    fmt = format_name(*format_fields(number_format))
    check_description(config, selection, scaling, network)
    ar = make_arith(fmt)
    arrays = {"input_offset": scaling.offset, "input_scale": scaling.scale,
              "mf_centre": network.mf_centre, "mf_width": network.mf_width,
              "a0": network.consequent[:, :, 0],
              "terms": network.consequent[:, :, 1:][network.term_mask]}
    if network.lt is not None:
        arrays["lt"] = network.lt
    values = {name: _quantize(name, x, fmt, ar) for name, x in arrays.items()}
    values["mf_inv_width"] = _inverse_widths(values["mf_width"], fmt, ar)
    image = build_image(number_format=fmt, config=config, selection=selection,
                        network=network, values=values, input_asinh=scaling.asinh,
                        var_formats=tuple(var_formats))
    load_tables(image)
    return image


def write_image(path: str | Path, image_bytes: bytes) -> None:
    """Write an image to ``path`` whole (host.atomic_write: mode as the umask gives)."""
    write_atomic(path, image_bytes)


def _quantize(name: str, x, fmt: str, ar) -> np.ndarray:
    """float64 array -> memory words, refusing values the format cannot hold."""
    x = np.asarray(x, dtype=np.float64).ravel()
    before = ar.events["overflow"]
    with np.errstate(over="ignore"):
        words = ar.encode(x)
    _check_range(name, x, words, fmt, ar, ar.events["overflow"] - before)
    return values_to_words(words, fmt)


def _inverse_widths(width_words: np.ndarray, fmt: str, ar) -> np.ndarray:
    before = ar.events["overflow"]
    with np.errstate(over="ignore"):
        words = reciprocal_words(width_words, fmt, ar)
    inv = 1.0 / ar.decode(words_to_values(width_words, fmt))
    _check_range("mf_inv_width", inv, words_to_values(words, fmt), fmt, ar,
                 ar.events["overflow"] - before)
    return words


def _check_range(name: str, x: np.ndarray, words, fmt: str, ar, overflows: int) -> None:
    if fixed_words(fmt) is not None:
        bad = overflows > 0
    else:
        got = np.asarray(ar.decode(words), dtype=np.float64)
        with np.errstate(invalid="ignore"):
            err = np.abs(got - x) > _REL_TOL * np.abs(x)
        bad = np.any(~np.isfinite(got) | (err & (np.abs(x) >= 1.0)))
    if bad:
        big = float(x[np.argmax(np.abs(x))])
        raise TableValueError(name, f"does not fit {fmt} (largest magnitude {big:.6g})")

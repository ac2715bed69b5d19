"""The number formats: float64 (the reference), IEEE float32, bit-exact TMS320C3x and signed Q
fixed point, each behind the one interface of :class:`dsp.formats.base.Arith`.

``make_arith(name)`` builds one by name; the modules load on first use, so importing the package
costs nothing.  The C3x modules (``c3x``, ``c3x_arith``) are the chip's own format: the word and
register images, truncation on store, status flags and the C3x instruction names the formats count.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from dsp.formats.base import Arith

__all__ = ["make_arith", "FORMAT_NAMES"]

FORMAT_NAMES = ("float64", "ieee32", "c3x", "q<m>.<n> (e.g. q8.24)")


def make_arith(spec: str, **options) -> Arith:
    """Build a format from its name: 'float64', 'ieee32', 'c3x' or a Q format like 'q8.24'.

    ``options`` go to the format (for fixed: ``rounding``, ``overflow``).
    """
    key = spec.strip().lower()
    if key == "float64":
        from dsp.formats.ieee_arith import Float64Arith
        return Float64Arith()
    if key == "ieee32":
        from dsp.formats.ieee_arith import Ieee32Arith
        return Ieee32Arith()
    if key == "c3x":
        from dsp.formats.c3x_arith import C3xArith
        return C3xArith()
    if key.startswith("q"):
        from dsp.formats.fixed import QFormat
        from dsp.formats.fixed_arith import FixedArith
        return FixedArith(QFormat.parse(key), **options)
    raise ValueError(f"unknown number format {spec!r}; expected one of {', '.join(FORMAT_NAMES)}")

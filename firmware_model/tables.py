"""The network-tables image: the firmware's ABI, the one source of its layout.

One binary file holds the firmware's whole configuration: header (magic, ABI version, number
format, model case, front-end settings, counts, total length, CRC-32), a section directory, and
the sections (feature selection, input scaling, the SONFIN arrays, the string tables) in 32-bit
little-endian target words.  ``firmware_model.loader`` reads it, ``host.exporter`` writes it,
both through this module, so they cannot drift apart.  The byte-level specification, with every
field, is ``docs/tables.md``.

Value words by number format (``values_to_words`` / ``words_to_values``):
  c3x      one TMS320C3x single word per value (dsp.formats.c3x, TI RND rounding on export)
  ieee32   one IEEE-754 binary32 bit pattern per value
  float64  two words per value: the binary64 bit pattern, low word first
  qM.N     the raw two's-complement integer: sign-extended to one word if M+N <= 32, else the
           64-bit sign-extended raw as two words, low word first
"""

from __future__ import annotations

import struct
import unicodedata
import zlib
from collections import namedtuple
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from dsp import rotor_models as rm
from dsp.band import BAND_HZ
from dsp.formats.fixed import Normalised, QFormat
from dsp.orders import ORDERS, ORDERS_SIGNAL, amplitude_names
from dsp.rls import FORMS as RLS_FORMS
from dsp.signal_stats import SIGNAL_NAMES
from dsp.sonfin_tables import SonfinNetwork
from firmware_model.errors import (
    TableConfigError,
    TableFormatError,
    TableLimitError,
    TableValueError,
)

__all__ = [
    "MAGIC", "VERSION", "HEADER_BYTES", "DIR_ENTRY_BYTES", "CRC_OFFSET", "MAX_FEATURES",
    "MAX_INPUTS", "MAX_MF", "MAX_RULES", "MAX_OUTPUTS", "MAX_NAME_BYTES", "MAX_WINDOW",
    "MAX_SVF_ORDER", "MAX_ALARM_LATCH", "MAX_VARS", "VAR_FORMAT_WORDS", "VarFormat",
    "pack_var_formats", "unpack_var_formats", "LAM_MIN", "FORMAT_KINDS", "MODELS", "FORCINGS",
    "SVF_METHODS", "RLS_FORMS",
    "VALUE", "INT", "BITS", "STRINGS", "SECTIONS", "Section", "HEADER_FIELDS", "Header",
    "FdiConfig", "FeatureSelection", "InputScaling", "format_fields", "n_coefficients",
    "n_window_lanes", "tracked_orders", "n_window_features", "coefficient_names",
    "SIGNAL_LANES",
    "format_name", "words_per_value", "values_to_words", "words_to_values", "fixed_words",
    "pack_strings", "unpack_strings", "pack_bits", "unpack_bits", "reciprocal_words",
    "section_items", "build_image", "read_directory", "crc_of", "seal", "patch_header",
]

MAGIC = b"RFDI"
VERSION = 8              # 2: rls_form (was reserved0), forcing_lags; 3: orders (was reserved1);
                         # 4: signal, input_asinh (were reserved2); 5: var_names, var_formats;
                         # 6: var_formats' kind (bits 8-15 of q_word): normalised words;
                         # 7: ``signal`` adds the band lane's band_rms, kurt per probe;
                         # 8: adc_range_um (the probes' range at the ADC's full scale)
HEADER_BYTES = 112
DIR_ENTRY_BYTES = 16
CRC_OFFSET = 12          # the u32 CRC field; the CRC is computed with these 4 bytes zeroed

MAX_FEATURES = 256       # features the pipeline produces (selection indices are below this)
MAX_INPUTS = 64          # selected features = network inputs
MAX_MF = 4096            # membership functions
MAX_RULES = 4096
MAX_OUTPUTS = 32         # classes
MAX_NAME_BYTES = 64      # UTF-8 bytes of one feature name or label
MAX_WINDOW = 1 << 20     # samples per decision window
MAX_SVF_ORDER = 8
MAX_ALARM_LATCH = 1000   # consecutive fault windows before the alarm latches
MAX_VARS = 1024          # per-variable formats (firmware_model.per_variable names;
                         # the kit has <= 183)
VAR_FORMAT_WORDS = 4     # q_word, q_frac (i32 each), max |x| at training (binary64, low first)
LAM_MIN = 0.1            # forgetting factor floor (exclusive): nonsense below, P / lam overflows

FORMAT_KINDS = ("float64", "ieee32", "c3x", "fixed")
MODELS = ("ct", "dt")
FORCINGS = ("none", "literal", "unbalance")
SVF_METHODS = ("zoh", "bilinear", "foh")
VALUE, INT, BITS, STRINGS = 0, 1, 2, 3        # section kinds


@dataclass(frozen=True)
class Section:
    """One section: directory ``id``, ``name``, element ``kind``."""

    id: int
    name: str
    kind: int


SECTIONS = tuple(Section(i + 1, name, kind) for i, (name, kind) in enumerate((
    ("sel_index", INT), ("input_offset", VALUE), ("input_scale", VALUE),
    ("mf_input", INT), ("mf_centre", VALUE), ("mf_width", VALUE), ("mf_inv_width", VALUE),
    ("rule_mf", INT), ("a0", VALUE), ("term_mask", BITS), ("terms", VALUE), ("lt", VALUE),
    ("feature_names", STRINGS), ("labels", STRINGS),
    ("var_names", STRINGS), ("var_formats", INT))))
"""Every section, in image order; every version has all of them (``lt``, ``var_names`` and
``var_formats`` may be empty)."""

HEADER_FIELDS = (
    ("magic", "4s"), ("version", "H"), ("header_bytes", "H"), ("total_bytes", "I"),
    ("crc32", "I"), ("fmt_kind", "B"), ("q_word", "B"), ("q_frac", "b"),
    ("words_per_value", "B"), ("model", "B"), ("forcing", "B"), ("svf_method", "B"),
    ("svf_order", "B"), ("n_features", "H"), ("n_inputs", "H"), ("n_mf", "H"),
    ("n_rules", "H"), ("n_outputs", "H"), ("has_lt", "B"), ("rls_form", "B"),
    ("n_sections", "H"), ("alarm_latch", "H"), ("window", "I"), ("forcing_lags", "B"),
    ("orders", "B"), ("signal", "B"), ("input_asinh", "B"),
    ("fs", "d"), ("svf_cutoff", "d"), ("lam", "d"), ("p0", "d"), ("trace_max", "d"),
    ("omega_ref", "d"), ("speed_unit", "d"), ("adc_range_um", "d"))
"""(name, struct code) of every header field, in byte order, little-endian, no padding."""

_HEADER = struct.Struct("<" + "".join(code for _, code in HEADER_FIELDS))
_DIR = struct.Struct("<HBBIII")


class Header(namedtuple("_HeaderFields", [name for name, _ in HEADER_FIELDS])):
    """The 112-byte header, field for field (docs/tables.md)."""

    __slots__ = ()

    @classmethod
    def unpack(cls, data: bytes) -> Header:
        """Parse the first HEADER_BYTES bytes (no checks)."""
        return cls._make(_HEADER.unpack_from(data, 0))

    def pack(self) -> bytes:
        """The header's bytes."""
        return _HEADER.pack(*self)


@dataclass(frozen=True)
class FdiConfig:
    """Front-end and decision settings, checked on construction.

    ``forcing`` is 'none' for the CT model, 'literal' or 'unbalance' for DT (eq. 45).
    ``svf_cutoff``, ``omega_ref`` in rad/s; ``trace_max`` bounds trace P (0: no bound);
    ``speed_unit`` is rad/s per unit of the speed word; ``n_features`` counts the features
    the pipeline produces for this model case; ``rls_form`` is the RLS implementation
    (dsp.rls.FORMS: 'conventional' P, or Bierman's 'ud' factors); ``forcing_lags`` (DT only)
    adds eq. (45)'s f(k-1) regressors (d = 6 per probe instead of 4, dsp.rotor_models);
    ``orders`` adds the four order-tracked 1X / 2X amplitudes (dsp.orders) after the
    coefficients' mean/std features; ``signal`` (needs ``orders``) adds the signal features:
    mean and std of y1, y2 (the probes' DC position and spread) and of the model residuals
    eps1, eps2 (four more window lanes), the ½X and 3X amplitudes, and per probe the
    non-synchronous RMS, the residual's crest factor and the 55-95 Hz band's RMS and
    kurtosis (dsp.signal_stats, dsp.band: fs above 190 Hz).
    ``adc_range_um``: the probe displacement (um) that reads the ADC's full scale, the card's
    input range set to the sensor the tables were trained on (firmware_model.adc.card_for);
    0 keeps the card's own (+-10 V at 7.87 V/mm: +-1270.6 um).
    """

    model: str
    n_features: int
    window: int
    forcing: str = "none"
    fs: float = 200.0
    svf_order: int = 4
    svf_cutoff: float = 2.0 * np.pi * 30.0
    svf_method: str = "zoh"
    lam: float = 1.0
    p0: float = 1e6
    trace_max: float = 0.0
    omega_ref: float = 2.0 * np.pi * 50.0
    speed_unit: float = 1.0
    alarm_latch: int = 3
    rls_form: str = "conventional"
    forcing_lags: bool = False
    orders: bool = False
    signal: bool = False
    adc_range_um: float = 0.0

    def __post_init__(self) -> None:
        _check_choices(self)
        _check_numbers(self)


@dataclass(frozen=True)
class FeatureSelection:
    """DI-selected features, in network-input order.

    ``indices`` into the pipeline's features, and their ``names``.
    """

    indices: tuple[int, ...]
    names: tuple[str, ...]


@dataclass(frozen=True)
class InputScaling:
    """Per-input scaling, on target ``(x - offset) * scale``, then with ``asinh``
    ``asinh((x - offset) * scale)`` (host.scaling 'baseline': a log scale of the distance from
    normal running, in noise units).

    ``offset`` and ``scale`` are float64 arrays of shape (n,).
    """

    offset: np.ndarray
    scale: np.ndarray
    asinh: bool = False

    def apply(self, x) -> np.ndarray:
        """Scale features x (N, n) or (n,) in float64, in the target's operation order."""
        x = np.asarray(x, dtype=np.float64)
        if x.shape[-1] != len(self.offset):
            raise ValueError(f"x has {x.shape[-1]} features, the scaling {len(self.offset)}")
        z = (x - self.offset) * self.scale
        return np.arcsinh(z) if self.asinh else z


@dataclass(frozen=True)
class VarFormat:
    """One variable's memory format: its ``name`` (firmware_model.per_variable), the Q format
    ``q`` its word has and the largest |x| the float64 firmware stored in it at training.
    ``normalised``: the word is a ``q.word``-bit mantissa with its own exponent
    (dsp.formats.fixed.Normalised; ``q`` is then the format the training max would have), for a
    variable one Q format of that word cannot hold."""

    name: str
    q: QFormat
    max_abs: float
    normalised: bool = False

    @property
    def memory(self):
        """What FixedArith stores the word as: ``q``, or dsp.formats.fixed.Normalised(q.word)."""
        return Normalised(self.q.word) if self.normalised else self.q

    def __str__(self) -> str:
        return f"{self.q.word}-bit mantissa + exponent" if self.normalised else str(self.q)

    @property
    def headroom(self) -> float | None:
        """Bits between max |x| and the format's top, m - 1 - log2 max|x| (None if 0)."""
        return None if self.max_abs == 0 else self.q.int_bits - 1 - float(np.log2(self.max_abs))

    def check(self) -> None:
        """TableValueError (field var_formats, naming the variable) unless ``q`` is a word of
        2..64 bits holding max |x|: |x| <= (2**(word-1) - 1) lsb."""
        if not (np.isfinite(self.max_abs) and self.max_abs >= 0):
            raise TableValueError("var_formats", f"{self.name}: max |x| {self.max_abs!r} is "
                                  "not finite and >= 0")
        top = float(np.ldexp(float(self.q.max_raw), -self.q.frac))
        if not self.normalised and self.max_abs > top:
            raise TableValueError("var_formats", f"{self.name}: max |x| {self.max_abs:.6g} at "
                                  f"training does not fit {self.q} (largest {top:.6g})")


def pack_var_formats(formats) -> tuple[np.ndarray, np.ndarray]:
    """(var_names words, var_formats words) of :class:`VarFormat` s, in order."""
    rows = [np.concatenate([np.array([f.q.word | int(f.normalised) << 8, f.q.frac],
                                     dtype="<i4").view("<u4"),
                            np.array([f.max_abs], dtype="<f8").view("<u4")]) for f in formats]
    words = np.concatenate(rows) if rows else np.zeros(0, dtype="<u4")
    return pack_strings([f.name for f in formats]), words.astype("<u4")


def unpack_var_formats(names: np.ndarray, words: np.ndarray, count: int) -> tuple:
    """Inverse of :func:`pack_var_formats`, each checked (:meth:`VarFormat.check`)."""
    out = []
    rows = np.ascontiguousarray(words, dtype="<u4").reshape(count, VAR_FORMAT_WORDS)
    for name, row in zip(unpack_strings(names, count, "var_names"), rows):
        field, q_frac = (int(v) for v in row[:2].view("<i4"))
        q_word, kind = field & 0xFF, field >> 8
        if not (2 <= q_word <= 64 and -128 <= q_frac <= 127 and kind in (0, 1)):
            raise TableValueError("var_formats", f"{name}: Q word {q_word}, kind {kind}, "
                                  f"frac {q_frac} (2..64 bits, kind 0 or 1, frac -128..127)")
        f = VarFormat(name, QFormat(q_word, q_frac), float(row[2:].copy().view("<f8")[0]),
                      bool(kind))
        f.check()
        out.append(f)
    if len({f.name for f in out}) != len(out):
        raise TableValueError("var_names", "holds a duplicate entry")
    return tuple(out)


# ---- number formats --------------------------------------------------------------------------

def format_fields(number_format: str) -> tuple[int, int, int]:
    """Header codes (fmt_kind, q_word, q_frac) of a format name."""
    key = number_format.strip().lower()
    if key in FORMAT_KINDS[:3]:
        return FORMAT_KINDS.index(key), 0, 0
    try:
        q = QFormat.parse(key)
    except ValueError as exc:
        raise TableFormatError("number_format", str(exc)) from None
    if not -128 <= q.frac <= 127:
        raise TableFormatError("q_frac", f"{q.frac} fraction bits do not fit the i8 field")
    return FORMAT_KINDS.index("fixed"), q.word, q.frac


def format_name(fmt_kind: int, q_word: int, q_frac: int) -> str:
    """Canonical format name of header codes (TableFormatError)."""
    if not 0 <= fmt_kind < len(FORMAT_KINDS):
        raise TableFormatError("fmt_kind", f"{fmt_kind} is no number format "
                               f"(0..{len(FORMAT_KINDS) - 1}: {', '.join(FORMAT_KINDS)})")
    if FORMAT_KINDS[fmt_kind] != "fixed":
        if q_word or q_frac:
            raise TableFormatError("q_word", f"must be 0 for {FORMAT_KINDS[fmt_kind]}")
        return FORMAT_KINDS[fmt_kind]
    if not 2 <= q_word <= 64:
        raise TableFormatError("q_word", f"{q_word} bits; a Q word has 2..64 bits")
    return f"q{q_word - q_frac}.{q_frac}"


def words_per_value(number_format: str) -> int:
    """Target words per value: 2 for float64 and Q over 32 bits."""
    kind, q_word, _ = format_fields(number_format)
    return 2 if FORMAT_KINDS[kind] == "float64" or q_word > 32 else 1


def values_to_words(values, number_format: str) -> np.ndarray:
    """Format words (``Arith.encode``) -> flat uint32 memory words."""
    kind = FORMAT_KINDS[format_fields(number_format)[0]]
    v = np.asarray(values).ravel()
    if kind == "float64":
        return v.astype("<f8").view("<u4")
    if kind == "ieee32":
        return v.astype("<f4").view("<u4")
    if kind == "c3x" or words_per_value(number_format) == 1:
        return (v.astype(np.int64) & 0xFFFFFFFF).astype("<u4")
    return v.astype("<i8").view("<u4")


def words_to_values(words: np.ndarray, number_format: str):
    """Flat uint32 memory words -> format words (``Arith.load``)."""
    kind = FORMAT_KINDS[format_fields(number_format)[0]]
    w = np.ascontiguousarray(words, dtype="<u4")
    if kind == "float64":
        return w.view("<f8").astype(np.float64)
    if kind == "ieee32":
        return w.view("<f4").astype(np.float32)
    if kind == "c3x":
        return w.astype(np.int64)
    raw = w.view("<i4") if words_per_value(number_format) == 1 else w.view("<i8")
    return raw.astype(np.int64)


def fixed_words(number_format: str) -> QFormat | None:
    """The QFormat of a fixed format name, None for the float formats."""
    kind, q_word, q_frac = format_fields(number_format)
    return QFormat(q_word, q_frac) if FORMAT_KINDS[kind] == "fixed" else None


# ---- strings and bits ------------------------------------------------------------------------

def pack_strings(strings) -> np.ndarray:
    """Strings as u16 length + UTF-8 bytes, zero-padded to words."""
    out = bytearray()
    for s in strings:
        raw = _check_name(s)
        out += struct.pack("<H", len(raw)) + raw
    out += bytes(-len(out) % 4)
    return np.frombuffer(bytes(out), dtype="<u4").copy()


def unpack_strings(words: np.ndarray, count: int, field: str) -> tuple[str, ...]:
    """Inverse of :func:`pack_strings` (TableValueError if malformed)."""
    raw, pos, out = np.ascontiguousarray(words, dtype="<u4").tobytes(), 0, []
    for k in range(count):
        if pos + 2 > len(raw):
            raise TableValueError(field, f"string {k} runs past the section end")
        n = struct.unpack_from("<H", raw, pos)[0]
        if not 1 <= n <= MAX_NAME_BYTES or pos + 2 + n > len(raw):
            raise TableValueError(field, f"string {k} has a bad length {n}")
        try:
            text = raw[pos + 2:pos + 2 + n].decode("utf-8")
        except UnicodeDecodeError:
            raise TableValueError(field, f"string {k} is not valid UTF-8") from None
        out.append(_valid_text(text, f"{field}[{k}]"))
        pos += 2 + n
    if len(raw) - pos >= 4 or any(raw[pos:]):
        raise TableValueError(field, "bytes after the last string are not zero padding")
    return tuple(out)


def pack_bits(mask: np.ndarray) -> np.ndarray:
    """Bools (C order) -> words: bit k is word k//32, bit k%32."""
    flat = np.asarray(mask, dtype=bool).ravel()
    pad = np.concatenate([flat, np.zeros(-flat.size % 32, dtype=bool)])
    return np.packbits(pad, bitorder="little").view("<u4").copy()


def unpack_bits(words: np.ndarray, count: int, field: str) -> np.ndarray:
    """Inverse of :func:`pack_bits` (TableValueError on padding bits)."""
    bits = np.unpackbits(np.ascontiguousarray(words, dtype="<u4").view(np.uint8),
                         bitorder="little").astype(bool)
    if bits[count:].any():
        raise TableValueError(field, "padding bits after the last mask bit are set")
    return bits[:count]


# ---- the reciprocal widths -------------------------------------------------------------------

def reciprocal_words(width_words: np.ndarray, number_format: str, ar) -> np.ndarray:
    """mf_inv_width words from mf_width words.

    1/w of each *stored* width w, rounded in float64, then ``ar.encode``-d; the loader
    recomputes it and insists on the same words.
    """
    width = ar.decode(words_to_values(width_words, number_format))
    with np.errstate(over="ignore", divide="ignore"):
        inv = 1.0 / width
        if not np.all(np.isfinite(inv)):
            raise TableValueError("mf_inv_width", "a width has no finite reciprocal")
        return values_to_words(ar.encode(inv), number_format)


# ---- layout, building and the CRC ------------------------------------------------------------

def section_items(h: Header, n_terms: int, n_vars: int = 0) -> dict[str, int]:
    """Elements per section implied by the header counts.

    ``n_terms`` is the number of present consequent terms (set bits of term_mask), ``n_vars``
    the per-variable formats (var_names' item count).
    """
    n, m, r, o = h.n_inputs, h.n_mf, h.n_rules, h.n_outputs
    return {"sel_index": n, "input_offset": n, "input_scale": n, "mf_input": m,
            "mf_centre": m, "mf_width": m, "mf_inv_width": m, "rule_mf": r * n,
            "a0": o * r, "term_mask": o * r * n, "terms": n_terms, "lt": n * n * h.has_lt,
            "feature_names": n, "labels": o, "var_names": n_vars,
            "var_formats": VAR_FORMAT_WORDS * n_vars}


def build_image(*, number_format: str, config: FdiConfig, selection: FeatureSelection,
                network: SonfinNetwork, values: Mapping[str, np.ndarray],
                input_asinh: bool = False, var_formats=()) -> bytes:
    """Lay out and seal an image.

    ``values`` maps each value section to its memory words (uint32, already quantized);
    the int, bit and string sections are taken from ``selection`` and ``network``;
    ``var_formats``: the per-variable :class:`VarFormat` s (none: the working format only).
    """
    for f in var_formats:
        f.check()
    var_names, var_words = pack_var_formats(var_formats)
    sections = {**values,
                "sel_index": np.asarray(selection.indices, dtype="<i4").view("<u4"),
                "mf_input": network.mf_input.astype("<i4").view("<u4"),
                "rule_mf": network.rule_mf.astype("<i4").ravel().view("<u4"),
                "term_mask": pack_bits(network.term_mask),
                "feature_names": pack_strings(selection.names),
                "labels": pack_strings(network.labels),
                "var_names": var_names, "var_formats": var_words}
    header = _header_for(number_format, config, network)._replace(input_asinh=int(input_asinh))
    sections.setdefault("lt", np.zeros(0, dtype="<u4"))
    items = section_items(header, int(network.term_mask.sum()), len(var_formats))
    offset = HEADER_BYTES + DIR_ENTRY_BYTES * len(SECTIONS)
    directory, body = bytearray(), bytearray()
    for s in SECTIONS:
        words = np.ascontiguousarray(sections[s.name], dtype="<u4")
        directory += _DIR.pack(s.id, s.kind, 0, offset, words.size, items[s.name])
        body += words.tobytes()
        offset += 4 * words.size
    header = header._replace(total_bytes=offset)
    return seal(header.pack() + bytes(directory) + bytes(body))


def read_directory(data: bytes, n_sections: int) -> list[tuple[int, ...]]:
    """Directory entries (id, kind, 0, offset, n_words, n_items)."""
    return [_DIR.unpack_from(data, HEADER_BYTES + k * DIR_ENTRY_BYTES) for k in range(n_sections)]


def crc_of(data: bytes) -> int:
    """CRC-32 of ``data`` with the CRC field zeroed.

    zlib.crc32: CRC-32/ISO-HDLC, polynomial 0x04C11DB7 (reflected 0xEDB88320), initial and
    final XOR 0xFFFFFFFF.
    """
    crc = zlib.crc32(data[:CRC_OFFSET])
    crc = zlib.crc32(bytes(4), crc)
    return zlib.crc32(data[CRC_OFFSET + 4:], crc) & 0xFFFFFFFF


def seal(data: bytes) -> bytes:
    """``data`` with its CRC field set to its CRC."""
    return data[:CRC_OFFSET] + struct.pack("<I", crc_of(data)) + data[CRC_OFFSET + 4:]


def patch_header(data: bytes, **changes) -> bytes:
    """``data`` with header fields replaced, CRC recomputed."""
    header = Header.unpack(data)._replace(**changes)
    return seal(header.pack() + data[HEADER_BYTES:])


# ---- private helpers -------------------------------------------------------------------------

def _header_for(number_format: str, config: FdiConfig, network: SonfinNetwork) -> Header:
    kind, q_word, q_frac = format_fields(number_format)
    c = config
    return Header(
        MAGIC, VERSION, HEADER_BYTES, 0, 0, kind, q_word, q_frac, words_per_value(number_format),
        MODELS.index(c.model), FORCINGS.index(c.forcing), SVF_METHODS.index(c.svf_method),
        c.svf_order, c.n_features, network.n_inputs, len(network.mf_centre), network.n_rules,
        network.n_outputs, int(network.lt is not None), RLS_FORMS.index(c.rls_form),
        len(SECTIONS), c.alarm_latch, c.window, int(c.forcing_lags), int(c.orders),
        int(c.signal), 0,
        c.fs, c.svf_cutoff, c.lam, c.p0, c.trace_max, c.omega_ref, c.speed_unit,
        c.adc_range_um)


def _check_name(s) -> bytes:
    if not isinstance(s, str):
        raise TableValueError("names", f"{s!r} is not a string")
    raw = _valid_text(s, "names").encode("utf-8")
    if not 1 <= len(raw) <= MAX_NAME_BYTES:
        raise TableValueError("names", f"{s!r} is {len(raw)} UTF-8 bytes (1..{MAX_NAME_BYTES})")
    return raw


def _valid_text(text: str, field: str) -> str:
    if any(unicodedata.category(ch).startswith("C") for ch in text):
        raise TableValueError(field, f"{text!r} holds control or unassigned characters")
    return text


def _check_choices(c: FdiConfig) -> None:
    for name, allowed in (("model", MODELS), ("forcing", FORCINGS), ("svf_method", SVF_METHODS),
                          ("rls_form", RLS_FORMS)):
        if getattr(c, name) not in allowed:
            raise TableConfigError(name, f"{getattr(c, name)!r}, expected one of {allowed}")
    if (c.forcing == "none") != (c.model == "ct"):
        raise TableConfigError("forcing", f"{c.forcing!r} does not go with model {c.model!r} "
                               "(ct: 'none'; dt: 'literal' or 'unbalance')")
    for flag in ("forcing_lags", "orders", "signal"):
        if not isinstance(getattr(c, flag), (bool, np.bool_)):
            raise TableConfigError(flag, f"{getattr(c, flag)!r}, expected True or False")
    if c.signal and not c.orders:
        raise TableConfigError("signal", "the signal features need the order amplitudes "
                               "(orders True): the non-synchronous RMS removes them")
    if c.forcing_lags and c.model == "ct":
        raise TableConfigError("forcing_lags", "the forcing lags are a DT (eq. 45) option; "
                               "model 'ct' has none")


def _check_numbers(c: FdiConfig) -> None:
    ints = (("n_features", 1, MAX_FEATURES), ("window", 2, MAX_WINDOW),
            ("svf_order", 3 if c.model == "ct" else 1, MAX_SVF_ORDER),
            ("alarm_latch", 1, MAX_ALARM_LATCH))
    for name, lo, hi in ints:
        v = getattr(c, name)
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not lo <= v <= hi:
            err = TableLimitError if name == "n_features" else TableConfigError
            raise err(name, f"{v!r}, expected an integer in {lo}..{hi}")
    # lam > LAM_MIN: an RLS memory 1/(1 - lam) near one sample estimates nothing, and a tiny
    # lam (e.g. 4.9e-150) makes P / lam overflow float64 at the first sample (docs/reliability.md).
    floats = (("fs", 0.0, np.inf), ("svf_cutoff", 0.0, np.inf), ("lam", LAM_MIN, 1.0),
              ("p0", 0.0, np.inf), ("omega_ref", 0.0, np.inf), ("speed_unit", 0.0, np.inf))
    for name, lo, hi in floats:
        v = getattr(c, name)
        if not (_is_real(v) and np.isfinite(v) and lo < v <= hi):
            raise TableConfigError(name, f"{v!r}, expected finite, > {lo:g} and <= {hi:g}")
    for name in ("trace_max", "adc_range_um"):
        v = getattr(c, name)
        if not (_is_real(v) and np.isfinite(v) and v >= 0):
            raise TableConfigError(name, f"{v!r}, expected finite and >= 0")
    if c.signal and not c.fs > 2 * BAND_HZ[1]:
        raise TableConfigError("fs", f"{c.fs!r} Hz: the signal features' band lane "
                               f"({BAND_HZ[0]:g}-{BAND_HZ[1]:g} Hz, dsp.band) needs a sample "
                               f"rate above {2 * BAND_HZ[1]:g} Hz")


def _is_real(v) -> bool:
    return not isinstance(v, bool) and isinstance(v, (int, float, np.integer, np.floating))


CT_COEFFICIENTS = 5
"""omega01, omega02, xi1, xi2, e (eqs. 36-38 corrected)."""


def n_coefficients(fdi: FdiConfig) -> int:
    """Per-sample coefficients the firmware's pipeline estimates for the configuration: 5 (CT),
    2 d (DT: both probes' theta, d = dsp.rotor_models.dt_dim)."""
    return CT_COEFFICIENTS if fdi.model == "ct" else 2 * rm.dt_dim(fdi.forcing_lags)


_CT_NAMES = ("omega01", "omega02", "xi1", "xi2", "e")
_DT_NAMES = tuple(f"{p}_{i}" for i in (1, 2) for p in ("a1", "a2", "b1", "b2"))
_DT_LAG_NAMES = tuple(f"{p}_{i}" for i in (1, 2) for p in ("a1", "a2", "b1", "b2", "b3", "b4"))
SIGNAL_LANES = ("y1", "y2", "eps1", "eps2")
"""The window lanes ``signal`` adds after the coefficients."""


def coefficient_names(model: str, forcing_lags: bool = False) -> tuple[str, ...]:
    """Names of the per-sample coefficients of a model case (DT: with or without eq. 45's
    forcing lags)."""
    if model == "ct":
        return _CT_NAMES
    return _DT_LAG_NAMES if forcing_lags else _DT_NAMES


def n_window_lanes(fdi: FdiConfig) -> int:
    """Mean/std (Welford) lanes of the window: the coefficients, then with ``signal`` y1, y2
    and the residuals eps1, eps2."""
    return n_coefficients(fdi) + (4 if fdi.signal else 0)


def tracked_orders(fdi: FdiConfig) -> tuple:
    """The orders of dsp.orders the configuration tracks: () without ``orders``, 1X / 2X, or
    ½X / 1X / 2X / 3X with ``signal``."""
    return ORDERS_SIGNAL if fdi.signal else ORDERS if fdi.orders else ()


def n_window_features(fdi: FdiConfig) -> int:
    """Window features the firmware's pipeline gives for the configuration: mean and std of
    each window lane, then the order amplitudes when ``orders``, then with ``signal`` the four
    dsp.signal_stats features (10 / 14 / 34 CT, 16 / 20 / 40 DT)."""
    return (2 * n_window_lanes(fdi) + len(amplitude_names(tracked_orders(fdi)))
            + (len(SIGNAL_NAMES) if fdi.signal else 0))

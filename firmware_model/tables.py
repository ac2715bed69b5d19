"""The network-tables image: the firmware's ABI, the one source of its layout.

One binary file holds the firmware's whole configuration: header (magic, ABI version, number
format, model case, front-end settings, counts, total length, CRC-32), a section directory, and
the sections (feature selection, input scaling, the SONFIN arrays, the string tables) in 32-bit
little-endian target words.  ``firmware_model.loader`` reads it, ``host.exporter`` writes it,
both through this module, so they cannot drift apart.  The byte-level specification, with every
field, is ``docs/tables.md``.

Value words by number format (``values_to_words`` / ``words_to_values``):
  c3x      one TMS320C3x single word per value (dsp.c3x, TI RND rounding on export)
  ieee32   one IEEE-754 binary32 bit pattern per value
  float64  two words per value: the binary64 bit pattern, low word first
  qM.N     the raw two's-complement integer: sign-extended to one word if M+N <= 32, else the
           64-bit sign-extended raw as two words, low word first
"""

from __future__ import annotations

import struct
import unicodedata
import zlib
from dataclasses import astuple, dataclass, replace
from types import MappingProxyType
from typing import Mapping

import numpy as np

from dsp.chain import CtConfig, DtConfig
from dsp.fixed import QFormat
from dsp.sonfin_tables import SonfinNetwork
from firmware_model.errors import (TableConfigError, TableConsistencyError, TableFormatError,
                                   TableLimitError, TableValueError)

__all__ = [
    "MAGIC", "VERSION", "HEADER_BYTES", "DIR_ENTRY_BYTES", "CRC_OFFSET", "MAX_FEATURES",
    "MAX_INPUTS", "MAX_MF", "MAX_RULES", "MAX_OUTPUTS", "MAX_NAME_BYTES", "MAX_WINDOW",
    "MAX_SVF_ORDER", "MAX_ALARM_LATCH", "FORMAT_KINDS", "MODELS", "FORCINGS", "SVF_METHODS",
    "VALUE", "INT", "BITS", "STRINGS", "SECTIONS", "Section", "Header", "FdiConfig",
    "FeatureSelection", "InputScaling", "NetworkTables", "format_fields", "format_name",
    "words_per_value", "values_to_words", "words_to_values", "pack_strings", "unpack_strings",
    "pack_bits", "unpack_bits", "section_items", "fixed_words", "build_image", "read_directory",
    "check_description", "reciprocal_words", "crc_of",
    "seal", "patch_header",
]

MAGIC = b"RFDI"
VERSION = 1
HEADER_BYTES = 104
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

FORMAT_KINDS = ("float64", "ieee32", "c3x", "fixed")
MODELS = ("ct", "dt")
FORCINGS = ("none", "literal", "unbalance")
SVF_METHODS = ("zoh", "bilinear", "foh")
VALUE, INT, BITS, STRINGS = 0, 1, 2, 3        # section kinds


@dataclass(frozen=True)
class Section:
    """One section of the image: directory ``id``, ``name`` and element ``kind``."""

    id: int
    name: str
    kind: int


SECTIONS = tuple(Section(i + 1, name, kind) for i, (name, kind) in enumerate((
    ("sel_index", INT), ("input_offset", VALUE), ("input_scale", VALUE),
    ("mf_input", INT), ("mf_centre", VALUE), ("mf_width", VALUE), ("mf_inv_width", VALUE),
    ("rule_mf", INT), ("a0", VALUE), ("term_mask", BITS), ("terms", VALUE), ("lt", VALUE),
    ("feature_names", STRINGS), ("labels", STRINGS))))
"""Every section, in image order; version 1 always has all of them (``lt`` may be empty)."""

_HEADER = struct.Struct("<4sHHIIBBbBBBBBHHHHHBBHHII7d")
_DIR = struct.Struct("<HBBIII")


@dataclass(frozen=True)
class Header:
    """The 104-byte header, field for field (offsets and meaning: docs/tables.md)."""

    magic: bytes
    version: int
    header_bytes: int
    total_bytes: int
    crc32: int
    fmt_kind: int
    q_word: int
    q_frac: int
    words_per_value: int
    model: int
    forcing: int
    svf_method: int
    svf_order: int
    n_features: int
    n_inputs: int
    n_mf: int
    n_rules: int
    n_outputs: int
    has_lt: int
    reserved0: int
    n_sections: int
    alarm_latch: int
    window: int
    reserved1: int
    fs: float
    svf_cutoff: float
    lam: float
    p0: float
    trace_max: float
    omega_ref: float
    speed_unit: float

    @classmethod
    def unpack(cls, data: bytes) -> Header:
        """Parse the first HEADER_BYTES bytes (no checks)."""
        return cls(*_HEADER.unpack_from(data, 0))

    def pack(self) -> bytes:
        """The header's bytes."""
        return _HEADER.pack(*astuple(self))


@dataclass(frozen=True)
class FdiConfig:
    """The firmware's front end and decision settings; checked on construction.

    ``forcing`` is 'none' for the CT model, 'literal' or 'unbalance' for DT (eq. 45).
    ``svf_cutoff``, ``omega_ref`` in rad/s; ``trace_max`` bounds trace P (0: no bound);
    ``speed_unit`` is rad/s per unit of the speed word; ``n_features`` counts the features
    the pipeline produces for this model case.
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

    def __post_init__(self) -> None:
        _check_choices(self)
        _check_numbers(self)

    def chain_config(self) -> CtConfig | DtConfig:
        """The dsp.chain settings of this model case."""
        bound = self.trace_max or None
        if self.model == "ct":
            return CtConfig(fs=self.fs, cutoff=self.svf_cutoff, order=self.svf_order,
                            method=self.svf_method, lam=self.lam, p0=self.p0,
                            trace_max=bound, speed_unit=self.speed_unit)
        return DtConfig(fs=self.fs, forcing=self.forcing, omega_ref=self.omega_ref,
                        lam=self.lam, p0=self.p0, trace_max=bound, speed_unit=self.speed_unit)


@dataclass(frozen=True)
class FeatureSelection:
    """DI-selected features: pipeline ``indices`` and ``names``, in network-input order."""

    indices: tuple[int, ...]
    names: tuple[str, ...]


@dataclass(frozen=True)
class InputScaling:
    """Per-input scaling applied on target as ``(x - offset) * scale``; arrays of shape (n,)."""

    offset: np.ndarray
    scale: np.ndarray


@dataclass(frozen=True)
class NetworkTables:
    """A loaded, validated image: decoded float64 values plus the memory words per section.

    ``words[name]`` is the section exactly as it sits in target memory (read-only uint32).
    """

    number_format: str
    config: FdiConfig
    selection: FeatureSelection
    scaling: InputScaling
    network: SonfinNetwork
    words: Mapping[str, np.ndarray]
    crc32: int
    image_bytes: int

    def words_used(self) -> dict[str, int]:
        """Target words per section, for placing them in RAM0/RAM1 or external memory."""
        return {name: int(w.size) for name, w in self.words.items()}

    def target_words(self, name: str):
        """A value section as the format's words (what ``Arith.load`` takes)."""
        if _SECTION[name].kind != VALUE:
            raise KeyError(f"{name} is not a value section")
        return words_to_values(self.words[name], self.number_format)


_SECTION = MappingProxyType({s.name: s for s in SECTIONS})


# ---- number formats -----------------------------------------------------------------------

def format_fields(number_format: str) -> tuple[int, int, int]:
    """(fmt_kind, q_word, q_frac) header codes of a format name such as 'c3x' or 'q8.24'."""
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
    """The canonical format name of the header codes; TableFormatError if they name none."""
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
    """Target words one value takes: 2 for float64 and Q words over 32 bits, else 1."""
    kind, q_word, _ = format_fields(number_format)
    return 2 if FORMAT_KINDS[kind] == "float64" or q_word > 32 else 1


def values_to_words(values, number_format: str) -> np.ndarray:
    """Format words (what ``Arith.encode`` returns) -> flat uint32 memory words."""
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
    """Flat uint32 memory words -> format words (what ``Arith.decode``/``load`` take)."""
    kind = FORMAT_KINDS[format_fields(number_format)[0]]
    w = np.ascontiguousarray(words, dtype="<u4")
    if kind == "float64":
        return w.view("<f8").astype(np.float64)
    if kind == "ieee32":
        return w.view("<f4").astype(np.float32)
    if kind == "c3x":
        return w.astype(np.int64)
    return (w.view("<i4") if words_per_value(number_format) == 1 else w.view("<i8")).astype(np.int64)


def fixed_words(number_format: str) -> QFormat | None:
    """The QFormat of a fixed format name, None for the float formats."""
    kind, q_word, q_frac = format_fields(number_format)
    return QFormat(q_word, q_frac) if FORMAT_KINDS[kind] == "fixed" else None


# ---- strings and bits -----------------------------------------------------------------------

def pack_strings(strings) -> np.ndarray:
    """Each string as u16 byte length + UTF-8 bytes, zero-padded to whole words."""
    out = bytearray()
    for s in strings:
        raw = _check_name(s)
        out += struct.pack("<H", len(raw)) + raw
    out += bytes(-len(out) % 4)
    return np.frombuffer(bytes(out), dtype="<u4").copy()


def unpack_strings(words: np.ndarray, count: int, field: str) -> tuple[str, ...]:
    """Inverse of :func:`pack_strings`; TableValueError on any malformed entry or padding."""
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
    """Bool array (C order) -> words, bit k in word k // 32 at bit k % 32, zero-padded."""
    flat = np.asarray(mask, dtype=bool).ravel()
    pad = np.concatenate([flat, np.zeros(-flat.size % 32, dtype=bool)])
    return np.packbits(pad, bitorder="little").view("<u4").copy()


def unpack_bits(words: np.ndarray, count: int, field: str) -> np.ndarray:
    """Inverse of :func:`pack_bits`; TableValueError if a padding bit is set."""
    bits = np.unpackbits(np.ascontiguousarray(words, dtype="<u4").view(np.uint8),
                         bitorder="little").astype(bool)
    if bits[count:].any():
        raise TableValueError(field, "padding bits after the last mask bit are set")
    return bits[:count]


# ---- checks shared by the exporter and the loader ---------------------------------------------

def check_description(config: FdiConfig, selection: FeatureSelection, scaling: InputScaling,
                      network: SonfinNetwork) -> None:
    """Raise a TableError unless selection, scaling and network fit together and the config."""
    n, idx = network.n_inputs, selection.indices
    if len(idx) != n or len(selection.names) != n:
        raise TableConsistencyError("sel_index", f"{len(idx)} indices and {len(selection.names)}"
                                    f" names for a network of {n} inputs")
    bad = [i for i in idx if not 0 <= i < config.n_features]
    if bad:
        raise TableValueError("sel_index", f"feature {bad[0]} is not below n_features "
                              f"{config.n_features}")
    for field, items in (("sel_index", idx), ("feature_names", selection.names),
                         ("labels", network.labels)):
        if len(set(items)) != len(items):
            raise TableValueError(field, "holds a duplicate entry")
    for field, v in (("input_offset", scaling.offset), ("input_scale", scaling.scale)):
        if np.shape(v) != (n,) or not np.all(np.isfinite(v)):
            raise TableValueError(field, f"expected {n} finite values")
    if np.any(np.asarray(scaling.scale) == 0):
        raise TableValueError("input_scale", "a zero scale would erase its input")


def reciprocal_words(width_words: np.ndarray, number_format: str, ar) -> np.ndarray:
    """mf_inv_width words: 1/w of each stored width w, rounded in float64, then encoded."""
    width = ar.decode(words_to_values(width_words, number_format))
    with np.errstate(over="ignore", divide="ignore"):
        inv = 1.0 / width
        if not np.all(np.isfinite(inv)):
            raise TableValueError("mf_inv_width", "a width has no finite reciprocal")
        return values_to_words(ar.encode(inv), number_format)


# ---- layout, building and the CRC --------------------------------------------------------

def section_items(h: Header, n_terms: int) -> dict[str, int]:
    """Elements of each section (values, ints, bits or strings) given the counts and ``n_terms``.

    ``n_terms`` is the number of present consequent terms (set bits of term_mask).
    """
    n, m, r, o = h.n_inputs, h.n_mf, h.n_rules, h.n_outputs
    return {"sel_index": n, "input_offset": n, "input_scale": n, "mf_input": m,
            "mf_centre": m, "mf_width": m, "mf_inv_width": m, "rule_mf": r * n,
            "a0": o * r, "term_mask": o * r * n, "terms": n_terms, "lt": n * n * h.has_lt,
            "feature_names": n, "labels": o}


def build_image(*, number_format: str, config: FdiConfig, selection: FeatureSelection,
                network: SonfinNetwork, values: Mapping[str, np.ndarray]) -> bytes:
    """The sealed image; ``values`` maps each value section to its memory words (uint32)."""
    sections = {**values,
                "sel_index": np.asarray(selection.indices, dtype="<i4").view("<u4"),
                "mf_input": network.mf_input.astype("<i4").view("<u4"),
                "rule_mf": network.rule_mf.astype("<i4").ravel().view("<u4"),
                "term_mask": pack_bits(network.term_mask),
                "feature_names": pack_strings(selection.names),
                "labels": pack_strings(network.labels)}
    header = _header_for(number_format, config, network)
    sections.setdefault("lt", np.zeros(0, dtype="<u4"))
    items = section_items(header, int(network.term_mask.sum()))
    offset = HEADER_BYTES + DIR_ENTRY_BYTES * len(SECTIONS)
    directory, body = bytearray(), bytearray()
    for s in SECTIONS:
        words = np.ascontiguousarray(sections[s.name], dtype="<u4")
        directory += _DIR.pack(s.id, s.kind, 0, offset, words.size, items[s.name])
        body += words.tobytes()
        offset += 4 * words.size
    header = replace(header, total_bytes=offset)
    return seal(header.pack() + bytes(directory) + bytes(body))


def read_directory(data: bytes, n_sections: int) -> list[tuple[int, ...]]:
    """The directory entries (id, kind, reserved, offset, n_words, n_items), unchecked."""
    return [_DIR.unpack_from(data, HEADER_BYTES + k * DIR_ENTRY_BYTES) for k in range(n_sections)]


def crc_of(data: bytes) -> int:
    """zlib CRC-32 (ISO-HDLC, poly 0x04C11DB7 reflected) of ``data`` with the CRC field zeroed."""
    crc = zlib.crc32(data[:CRC_OFFSET])
    crc = zlib.crc32(bytes(4), crc)
    return zlib.crc32(data[CRC_OFFSET + 4:], crc) & 0xFFFFFFFF


def seal(data: bytes) -> bytes:
    """``data`` with its CRC field set to its CRC (a tool for writers and corpus generators)."""
    return data[:CRC_OFFSET] + struct.pack("<I", crc_of(data)) + data[CRC_OFFSET + 4:]


def patch_header(data: bytes, **changes) -> bytes:
    """``data`` with header fields replaced and the CRC recomputed (builds test images)."""
    header = replace(Header.unpack(data), **changes)
    return seal(header.pack() + data[HEADER_BYTES:])


# ---- private helpers ------------------------------------------------------------------------

def _header_for(number_format: str, config: FdiConfig, network: SonfinNetwork) -> Header:
    kind, q_word, q_frac = format_fields(number_format)
    c = config
    return Header(
        MAGIC, VERSION, HEADER_BYTES, 0, 0, kind, q_word, q_frac, words_per_value(number_format),
        MODELS.index(c.model), FORCINGS.index(c.forcing), SVF_METHODS.index(c.svf_method),
        c.svf_order, c.n_features, network.n_inputs, len(network.mf_centre), network.n_rules,
        network.n_outputs, int(network.lt is not None), 0, len(SECTIONS), c.alarm_latch,
        c.window, 0, c.fs, c.svf_cutoff, c.lam, c.p0, c.trace_max, c.omega_ref, c.speed_unit)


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
    for name, allowed in (("model", MODELS), ("forcing", FORCINGS), ("svf_method", SVF_METHODS)):
        if getattr(c, name) not in allowed:
            raise TableConfigError(name, f"{getattr(c, name)!r}, expected one of {allowed}")
    if (c.forcing == "none") != (c.model == "ct"):
        raise TableConfigError("forcing", f"{c.forcing!r} does not go with model {c.model!r} "
                               "(ct: 'none'; dt: 'literal' or 'unbalance')")


def _check_numbers(c: FdiConfig) -> None:
    ints = (("n_features", 1, MAX_FEATURES), ("window", 2, MAX_WINDOW),
            ("svf_order", 3 if c.model == "ct" else 1, MAX_SVF_ORDER),
            ("alarm_latch", 1, MAX_ALARM_LATCH))
    for name, lo, hi in ints:
        v = getattr(c, name)
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not lo <= v <= hi:
            err = TableLimitError if name == "n_features" else TableConfigError
            raise err(name, f"{v!r}, expected an integer in {lo}..{hi}")
    floats = (("fs", 0.0, np.inf), ("svf_cutoff", 0.0, np.inf), ("lam", 0.0, 1.0),
              ("p0", 0.0, np.inf), ("omega_ref", 0.0, np.inf), ("speed_unit", 0.0, np.inf))
    for name, lo, hi in floats:
        v = getattr(c, name)
        if not (np.isfinite(v) and lo < v <= hi):
            raise TableConfigError(name, f"{v!r}, expected finite, > {lo:g} and <= {hi:g}")
    if not (np.isfinite(c.trace_max) and c.trace_max >= 0):
        raise TableConfigError("trace_max", f"{c.trace_max!r}, expected finite and >= 0")

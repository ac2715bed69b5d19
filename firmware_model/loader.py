"""Load and validate a network-tables image (the boot loader's checks, docs/tables.md).

:func:`load_tables` checks, in this order, and stops at the first failure with a
:class:`~firmware_model.errors.TableError` subclass naming the field: magic, truncation of the
header, ABI version and header size, declared total length against the image length, CRC-32,
reserved fields, number format, counts against the documented limits (before anything is sized
from them), model case and front-end settings, the section directory against the counts, the
section contents (indices, finite values, Q ranges, strings, padding), the SONFIN network's own
consistency, and finally what the caller expects (model case, feature count).

The loader never mutates anything: it returns a new frozen :class:`NetworkTables` whose arrays
are read-only, so a rejected image leaves the firmware exactly as it was.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Mapping

import numpy as np

from dsp.formats import make_arith
from dsp.sonfin_tables import SonfinNetwork
from firmware_model.errors import (
    TableConfigError,
    TableConsistencyError,
    TableCrcError,
    TableError,
    TableFormatError,
    TableLimitError,
    TableMagicError,
    TableMismatchError,
    TableSizeError,
    TableTruncatedError,
    TableValueError,
    TableVersionError,
)
from firmware_model.tables import (
    BITS,
    DIR_ENTRY_BYTES,
    FORCINGS,
    HEADER_BYTES,
    MAGIC,
    MAX_FEATURES,
    MAX_INPUTS,
    MAX_MF,
    MAX_NAME_BYTES,
    MAX_OUTPUTS,
    MAX_RULES,
    MAX_VARS,
    MODELS,
    RLS_FORMS,
    SECTIONS,
    STRINGS,
    SVF_METHODS,
    VALUE,
    VAR_FORMAT_WORDS,
    VERSION,
    FdiConfig,
    FeatureSelection,
    Header,
    InputScaling,
    crc_of,
    fixed_words,
    format_name,
    n_window_features,
    read_directory,
    reciprocal_words,
    section_items,
    unpack_bits,
    unpack_strings,
    unpack_var_formats,
    words_per_value,
    words_to_values,
)

__all__ = ["NetworkTables", "load_tables", "load_file", "check_description",
           "pipeline_features"]

def pipeline_features(config: FdiConfig) -> int:
    """Window features the firmware's pipeline gives for ``config`` (tables.n_window_features:
    10 for CT, 16 for DT, 4 more with the order amplitudes)."""
    return n_window_features(config)

_TERMS = [s.name for s in SECTIONS].index("terms")
_VARS = [s.name for s in SECTIONS].index("var_names")
_KINDS = MappingProxyType({s.name: s.kind for s in SECTIONS})


@dataclass(frozen=True)
class NetworkTables:
    """A loaded, validated image: values and memory words.

    ``network`` and ``scaling`` hold the decoded float64 values (exactly the quantized ones);
    ``words[name]`` is each section as it sits in target memory (read-only uint32).
    """

    number_format: str
    config: FdiConfig
    selection: FeatureSelection
    scaling: InputScaling
    network: SonfinNetwork
    words: Mapping[str, np.ndarray]
    crc32: int
    image_bytes: int
    var_formats: tuple = ()
    """Per-variable memory formats (firmware_model.tables.VarFormat), in image order."""

    def formats(self) -> dict:
        """{variable name: QFormat or dsp.formats.fixed.Normalised} of :attr:`var_formats`
        (dsp.formats.fixed_arith.FixedArith)."""
        return {f.name: f.memory for f in self.var_formats}

    def words_used(self) -> dict[str, int]:
        """Target words per section, for RAM0/RAM1/external placement."""
        return {name: int(w.size) for name, w in self.words.items()}

    def target_words(self, name: str):
        """A value section as format words (what ``Arith.load`` takes)."""
        if _KINDS[name] != VALUE:
            raise KeyError(f"{name} is not a value section")
        return words_to_values(self.words[name], self.number_format)


def load_tables(data: bytes, *, model: str | None = None, n_features: int | None = None,
                pipeline: bool = False) -> NetworkTables:
    """Validate an image and decode it.

    Parameters
    ----------
    data : bytes
        The whole image.
    model : {'ct', 'dt'}, optional
        The model case the firmware runs; tables for the other one are refused.
    n_features : int, optional
        The features the firmware's pipeline produces; tables for another count are refused.
    pipeline : bool
        Refuse tables whose ``n_features`` is not :func:`pipeline_features` of their own
        configuration (what the firmware's boot accepts); ignored when ``n_features`` is given.

    Returns
    -------
    NetworkTables
        New, frozen, arrays read-only.

    Raises
    ------
    TableError
        A subclass naming the first bad field (see the module docstring for the order).
    """
    data = bytes(data)
    h = _frame(data)
    fmt = _number_format(h)
    _limits(h)
    config = _config(h)
    words = _sections(data, h)
    tables = _decode(h, fmt, config, words)
    if pipeline and n_features is None:
        n_features = pipeline_features(config)
    _expect(config, model, n_features)
    return tables


def load_file(path: str | Path, **expect) -> NetworkTables:
    """:func:`load_tables` of a file; errors name the file (OSError passes through)."""
    data = Path(path).read_bytes()
    try:
        return load_tables(data, **expect)
    except TableError as exc:
        raise exc.with_path(str(path)) from None


def check_description(config: FdiConfig, selection: FeatureSelection, scaling: InputScaling,
                      network: SonfinNetwork) -> None:
    """Check selection, scaling and network fit the config.

    Raises TableConsistencyError or TableValueError naming the section.
    """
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


# ---- header ----------------------------------------------------------------------------------

def _frame(data: bytes) -> Header:
    head = data[:len(MAGIC)]
    if head != MAGIC[:len(head)]:
        raise TableMagicError("magic", f"{head!r}, expected {MAGIC!r}: not a network-tables image")
    if len(data) < HEADER_BYTES:
        raise TableTruncatedError("header", f"image is {len(data)} bytes, the header alone is "
                                  f"{HEADER_BYTES}")
    h = Header.unpack(data)
    if h.version != VERSION:
        raise TableVersionError("version", f"{h.version}; this firmware reads version {VERSION}")
    if h.header_bytes != HEADER_BYTES:
        raise TableVersionError("header_bytes", f"{h.header_bytes}, version {VERSION} has "
                                f"{HEADER_BYTES}")
    if h.total_bytes > len(data):
        raise TableTruncatedError("total_bytes", f"header declares {h.total_bytes} bytes, the "
                                  f"image has {len(data)}")
    if h.total_bytes < len(data):
        raise TableSizeError("total_bytes", f"{len(data) - h.total_bytes} bytes after the "
                             f"declared end at {h.total_bytes}")
    crc = crc_of(data)
    if crc != h.crc32:
        raise TableCrcError("crc32", f"stored 0x{h.crc32:08X}, computed 0x{crc:08X}: the image "
                            "is damaged")
    if h.input_asinh not in (0, 1):
        raise TableConfigError("input_asinh", f"code {h.input_asinh}, expected 0 or 1")
    return h


def _number_format(h: Header) -> str:
    fmt = format_name(h.fmt_kind, h.q_word, h.q_frac)
    if h.words_per_value != words_per_value(fmt):
        raise TableFormatError("words_per_value", f"{h.words_per_value}, {fmt} takes "
                               f"{words_per_value(fmt)}")
    return fmt


def _limits(h: Header) -> None:
    for name, hi in (("n_features", MAX_FEATURES), ("n_inputs", MAX_INPUTS), ("n_mf", MAX_MF),
                     ("n_rules", MAX_RULES), ("n_outputs", MAX_OUTPUTS)):
        v = getattr(h, name)
        if not 1 <= v <= hi:
            raise TableLimitError(name, f"{v}, expected 1..{hi}")
    if h.n_inputs > h.n_features:
        raise TableLimitError("n_inputs", f"{h.n_inputs} selected of {h.n_features} features")
    if h.has_lt not in (0, 1):
        raise TableFormatError("has_lt", f"{h.has_lt}, expected 0 or 1")
    if h.n_sections != len(SECTIONS):
        raise TableSizeError("n_sections", f"{h.n_sections}, version {VERSION} has "
                             f"{len(SECTIONS)}")


def _config(h: Header) -> FdiConfig:
    codes = {}
    for name, names in (("model", MODELS), ("forcing", FORCINGS), ("svf_method", SVF_METHODS),
                        ("rls_form", RLS_FORMS)):
        code = getattr(h, name)
        if code >= len(names):
            raise TableConfigError(name, f"code {code}, expected 0..{len(names) - 1} "
                                   f"({', '.join(names)})")
        codes[name] = names[code]
    for flag in ("forcing_lags", "orders", "signal"):
        if getattr(h, flag) not in (0, 1):
            raise TableConfigError(flag, f"code {getattr(h, flag)}, expected 0 or 1")
    return FdiConfig(**codes, forcing_lags=bool(h.forcing_lags), orders=bool(h.orders),
                     signal=bool(h.signal), n_features=h.n_features,
                     window=h.window, fs=h.fs, svf_order=h.svf_order, svf_cutoff=h.svf_cutoff,
                     lam=h.lam, p0=h.p0, trace_max=h.trace_max, omega_ref=h.omega_ref,
                     speed_unit=h.speed_unit, alarm_latch=h.alarm_latch,
                     adc_range_um=h.adc_range_um)


# ---- sections --------------------------------------------------------------------------------

def _sections(data: bytes, h: Header) -> dict[str, np.ndarray]:
    offset = HEADER_BYTES + DIR_ENTRY_BYTES * len(SECTIONS)
    if h.total_bytes < offset:
        raise TableSizeError("total_bytes", f"{h.total_bytes} cannot hold the header and "
                             f"directory ({offset} bytes)")
    directory = read_directory(data, len(SECTIONS))
    n_terms, most = directory[_TERMS][5], h.n_outputs * h.n_rules * h.n_inputs
    if n_terms > most:
        raise TableSizeError("terms", f"{n_terms} consequent terms, at most {most} fit the mask")
    n_vars = directory[_VARS][5]
    if n_vars > MAX_VARS:
        raise TableLimitError("var_names", f"{n_vars} variables, at most {MAX_VARS}")
    items, out = section_items(h, n_terms, n_vars), {}
    for s, (sid, kind, reserved, off, n_words, n_items) in zip(SECTIONS, directory):
        if (sid, kind, reserved) != (s.id, s.kind, 0):
            raise TableSizeError(s.name, f"directory entry (id {sid}, kind {kind}, reserved "
                                 f"{reserved}), expected (id {s.id}, kind {s.kind}, 0)")
        if n_items != items[s.name]:
            raise TableSizeError(s.name, f"{n_items} items, the header counts imply "
                                 f"{items[s.name]}")
        if off != offset:
            raise TableSizeError(s.name, f"offset {off}, expected {offset} (contiguous)")
        _check_words(s, n_words, items[s.name], h.words_per_value)
        if off + 4 * n_words > h.total_bytes:
            raise TableSizeError(s.name, f"{n_words} words run past the image end")
        out[s.name] = np.frombuffer(data, dtype="<u4", count=n_words, offset=off)
        offset += 4 * n_words
    if offset != h.total_bytes:
        raise TableSizeError("total_bytes", f"{h.total_bytes}, the sections end at {offset}")
    return out


def _check_words(s, n_words: int, n_items: int, wpv: int) -> None:
    if s.kind == STRINGS:
        lo, hi = -(-3 * n_items // 4), -(-(2 + MAX_NAME_BYTES) * n_items // 4)
        if not lo <= n_words <= hi:
            raise TableSizeError(s.name, f"{n_words} words for {n_items} strings, expected "
                                 f"{lo}..{hi}")
        return
    want = {VALUE: n_items * wpv, BITS: -(-n_items // 32)}.get(s.kind, n_items)
    if n_words != want:
        raise TableSizeError(s.name, f"{n_words} words, the header counts imply {want}")


def _decode(h: Header, fmt: str, config: FdiConfig, words: dict) -> NetworkTables:
    ar = make_arith(fmt)
    vals = {s.name: _values(s.name, words[s.name], fmt, ar) for s in SECTIONS if s.kind == VALUE}
    n, r, o = h.n_inputs, h.n_rules, h.n_outputs
    network = _network(vals, words, n, r, o)
    want = reciprocal_words(words["mf_width"], fmt, ar)
    bad = np.flatnonzero(want != words["mf_inv_width"])
    if bad.size:
        raise TableConsistencyError("mf_inv_width", f"word {bad[0]} is not the {fmt} "
                                    f"reciprocal of mf_width[{bad[0]}]")
    selection = FeatureSelection(tuple(int(i) for i in _ints(words["sel_index"])),
                                 unpack_strings(words["feature_names"], n, "feature_names"))
    scaling = InputScaling(vals["input_offset"], vals["input_scale"], bool(h.input_asinh))
    check_description(config, selection, scaling, network)
    var_formats = unpack_var_formats(words["var_names"], words["var_formats"],
                                     words["var_formats"].size // VAR_FORMAT_WORDS)
    return NetworkTables(fmt, config, selection, scaling, network, MappingProxyType(words),
                         h.crc32, h.total_bytes, var_formats)


def _network(vals: dict, words: dict, n: int, r: int, o: int) -> SonfinNetwork:
    mask = unpack_bits(words["term_mask"], o * r * n, "term_mask").reshape(o, r, n)
    if mask.sum() != vals["terms"].size:
        raise TableConsistencyError("terms", f"{vals['terms'].size} consequent terms, term_mask "
                                    f"has {mask.sum()} bits set")
    consequent = np.zeros((o, r, 1 + n))
    consequent[:, :, 0] = vals["a0"].reshape(o, r)
    consequent[:, :, 1:][mask] = vals["terms"]
    labels = unpack_strings(words["labels"], o, "labels")
    try:
        return SonfinNetwork(
            mf_input=_ints(words["mf_input"]), mf_centre=vals["mf_centre"],
            mf_width=vals["mf_width"], rule_mf=_ints(words["rule_mf"]).reshape(r, n),
            consequent=_frozen(consequent), term_mask=_frozen(mask),
            labels=labels, lt=vals["lt"].reshape(n, n) if vals["lt"].size else None)
    except ValueError as exc:
        raise TableConsistencyError("network", str(exc)) from None


def _values(name: str, words: np.ndarray, fmt: str, ar) -> np.ndarray:
    raw = words_to_values(words, fmt)
    q = fixed_words(fmt)
    if q is not None:
        bad = np.flatnonzero((raw < q.min_raw) | (raw > q.max_raw))
        if bad.size:
            raise TableValueError(name, f"value {bad[0]} is not a sign-extended {fmt} word")
    with np.errstate(invalid="ignore"):      # a signalling NaN pattern must not warn
        bad = np.flatnonzero(~np.isfinite(raw))
    if bad.size:
        raise TableValueError(name, f"value {bad[0]} is not finite")
    return _frozen(np.asarray(ar.decode(raw), dtype=np.float64))


def _ints(words: np.ndarray) -> np.ndarray:
    return _frozen(words.view("<i4").astype(np.int64))


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


def _expect(config: FdiConfig, model: str | None, n_features: int | None) -> None:
    if model is not None and model != config.model:
        raise TableMismatchError("model", f"tables are for {config.model!r}, the firmware runs "
                                 f"{model!r}")
    if n_features is not None and n_features != config.n_features:
        raise TableMismatchError("n_features", f"tables are for {config.n_features} features, "
                                 f"the firmware's pipeline gives {n_features}")

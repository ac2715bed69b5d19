"""The tables loader refuses every bad image with its specific TableError (issue 8's list).

Bad images are made from a valid one by editing a field and, where the test is about that
field and not about damage, resealing the CRC (``tables.patch_header`` / ``tables.seal``), so
the loader gets past the CRC to the check under test.  The fuzz tests assert that nothing but a
TableError ever escapes.
"""

import struct

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_tables import export

from firmware_model import errors as E
from firmware_model import tables as T
from firmware_model.loader import load_file, load_tables

FUZZ = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@pytest.fixture(scope="module")
def image():
    return export("c3x")


@pytest.fixture(scope="module")
def image_f64():
    return export("float64")


def _section(image, name):
    """(byte offset, n_words) of a section."""
    k = [s.name for s in T.SECTIONS].index(name)
    entry = T.read_directory(image, len(T.SECTIONS))[k]
    return entry[3], entry[4]


def _set_word(image, name, index, word, *, reseal=True):
    off, _ = _section(image, name)
    data = bytearray(image)
    struct.pack_into("<I", data, off + 4 * index, word)
    return T.seal(bytes(data)) if reseal else bytes(data)


def _set_dir(image, name, column, value):
    """Directory entry field (0 id, 1 kind, 2 reserved, 3 offset, 4 n_words, 5 n_items)."""
    k = [s.name for s in T.SECTIONS].index(name)
    pos = T.HEADER_BYTES + k * T.DIR_ENTRY_BYTES + (0, 2, 3, 4, 8, 12)[column]
    fmt = "<" + "HBBIII"[column]
    data = bytearray(image)
    struct.pack_into(fmt, data, pos, value)
    return T.seal(bytes(data))


def _raises(cls, data, field, **expect):
    with pytest.raises(cls) as info:
        load_tables(data, **expect)
    err = info.value
    assert type(err) is cls, f"{type(err).__name__}: {err}"
    assert err.field == field and str(err).startswith(f"{field}: ") and "\n" not in str(err)
    return err


# ---- the valid image -------------------------------------------------------------------------

def test_valid_image_loads_and_expectations_that_hold_pass(image):
    t = load_tables(image, model="ct", n_features=10)
    assert t.config.model == "ct" and t.network.n_rules == 8


def test_a_rejected_image_leaves_the_previous_tables_untouched(image):
    firmware = {"tables": load_tables(image)}
    before = dict(firmware["tables"].words)
    buffer = bytearray(image[:-4])
    with pytest.raises(E.TableError):
        firmware["tables"] = load_tables(buffer)
    assert firmware["tables"].words.keys() == before.keys()
    assert all(np.array_equal(firmware["tables"].words[k], v) for k, v in before.items())
    assert bytes(buffer) == image[:-4]


# ---- framing: truncation, magic, version, length, CRC ----------------------------------------

def test_every_truncation_is_reported_as_truncated(image):
    for n in range(len(image)):
        with pytest.raises(E.TableTruncatedError):
            load_tables(image[:n])


def test_trailing_bytes_are_a_size_error(image):
    _raises(E.TableSizeError, image + bytes(4), "total_bytes")


@pytest.mark.parametrize("data", [b"\x7fELF" + bytes(200), b"RFDX" + bytes(200), b"R" * 3])
def test_wrong_magic(data):
    _raises(E.TableMagicError, data, "magic")


@pytest.mark.parametrize("field, value", [("version", T.VERSION + 1), ("version", 1),
                                          ("version", 0), ("header_bytes", 96),
                                          ("version", 2), ("version", 3),
                                          ("version", 4)])
def test_wrong_version_or_header_size(image, field, value):
    _raises(E.TableVersionError, T.patch_header(image, **{field: value}), field)


@pytest.mark.parametrize("field", ["signal", "input_asinh"])
def test_flag_bytes_other_than_0_or_1_are_refused(image, field):
    _raises(E.TableConfigError, T.patch_header(image, **{field: 2}), field)


def test_a_flipped_crc_field_bit_is_a_crc_error(image):
    data = bytearray(image)
    data[T.CRC_OFFSET] ^= 0x01
    err = _raises(E.TableCrcError, bytes(data), "crc32")
    assert "damaged" in str(err)


def test_a_flipped_body_bit_is_a_crc_error(image):
    for pos in (20, T.HEADER_BYTES + 5, len(image) - 1):
        data = bytearray(image)
        data[pos] ^= 0x80
        _raises(E.TableCrcError, bytes(data), "crc32")


def test_file_errors_name_the_file(tmp_path, image):
    path = tmp_path / "tables.bin"
    path.write_bytes(image[:-1])
    with pytest.raises(E.TableTruncatedError, match=r"^.*tables\.bin: total_bytes: "):
        load_file(path)


# ---- number format ---------------------------------------------------------------------------

@pytest.mark.parametrize("change, field", [
    ({"fmt_kind": 9}, "fmt_kind"), ({"fmt_kind": 3, "q_word": 70}, "q_word"),
    ({"q_word": 32}, "q_word"), ({"words_per_value": 2}, "words_per_value")])
def test_wrong_number_format_fields(image, change, field):
    _raises(E.TableFormatError, T.patch_header(image, **change), field)


def test_a_c3x_image_relabelled_float64_has_inconsistent_sizes(image):
    data = T.patch_header(image, fmt_kind=0, words_per_value=2)
    _raises(E.TableSizeError, data, "input_offset")


def test_a_c3x_image_relabelled_q_has_words_out_of_range(image):
    data = T.patch_header(image, fmt_kind=3, q_word=16, q_frac=12)
    _raises(E.TableValueError, data, "input_offset")


# ---- model case, feature count, configuration ------------------------------------------------

def test_tables_for_another_model_case(image):
    err = _raises(E.TableMismatchError, image, "model", model="dt")
    assert "'ct'" in str(err)


def test_tables_for_another_feature_count(image):
    _raises(E.TableMismatchError, image, "n_features", n_features=12)


@pytest.mark.parametrize("change, field", [
    ({"model": 2}, "model"), ({"forcing": 1}, "forcing"), ({"forcing": 9}, "forcing"),
    ({"svf_method": 3}, "svf_method"), ({"rls_form": 2}, "rls_form"),
    ({"rls_form": 255}, "rls_form"), ({"forcing_lags": 2}, "forcing_lags"),
    ({"forcing_lags": 1}, "forcing_lags"),            # the image is CT: no lags there
    ({"svf_order": 2}, "svf_order"), ({"lam": 1.01}, "lam"),
    ({"lam": 0.0}, "lam"), ({"lam": 4.9e-150}, "lam"), ({"p0": float("inf")}, "p0"),
    ({"fs": -200.0}, "fs"),
    ({"svf_cutoff": float("nan")}, "svf_cutoff"), ({"window": 1}, "window"),
    ({"window": T.MAX_WINDOW + 1}, "window"), ({"alarm_latch": 0}, "alarm_latch"),
    ({"trace_max": -1.0}, "trace_max"), ({"speed_unit": 0.0}, "speed_unit")])
def test_bad_configuration_fields(image, change, field):
    _raises(E.TableConfigError, T.patch_header(image, **change), field)


def test_dt_with_ct_forcing_code_is_refused(image):
    _raises(E.TableConfigError, T.patch_header(image, model=1), "forcing")


# ---- absurd and inconsistent counts ----------------------------------------------------------

@pytest.mark.parametrize("field, value", [
    ("n_rules", T.MAX_RULES + 1), ("n_rules", 0xFFFF), ("n_rules", 0),
    ("n_inputs", T.MAX_INPUTS + 1), ("n_outputs", T.MAX_OUTPUTS + 1), ("n_outputs", 0),
    ("n_mf", T.MAX_MF + 1), ("n_mf", 0), ("n_features", T.MAX_FEATURES + 1),
    ("n_inputs", 11)])
def test_absurd_counts_are_refused_before_sizing(image, field, value):
    _raises(E.TableLimitError, T.patch_header(image, **{field: value}), field)


@pytest.mark.parametrize("field, value, section", [
    ("n_rules", 7, "rule_mf"), ("n_rules", 9, "rule_mf"), ("n_inputs", 4, "sel_index"),
    ("n_mf", 14, "mf_input"), ("n_outputs", 5, "a0"), ("has_lt", 1, "lt"),
    ("n_sections", 12, "n_sections")])
def test_counts_inconsistent_with_the_sections(image, field, value, section):
    _raises(E.TableSizeError, T.patch_header(image, **{field: value}), section)


def test_has_lt_must_be_a_flag(image):
    _raises(E.TableFormatError, T.patch_header(image, has_lt=2), "has_lt")


def test_declared_length_that_does_not_match_the_sections(image):
    data = T.patch_header(image + bytes(8), total_bytes=len(image) + 8)
    _raises(E.TableSizeError, data, "total_bytes")
    _raises(E.TableSizeError, T.patch_header(image[:200], total_bytes=200), "total_bytes")


@pytest.mark.parametrize("name, column, delta", [
    ("mf_centre", 3, 4), ("mf_centre", 4, 1), ("mf_centre", 5, 1), ("labels", 0, 1),
    ("a0", 1, 1), ("rule_mf", 2, 1), ("labels", 4, 1000), ("terms", 5, 10 ** 6)])
def test_directory_entries_that_disagree_with_the_counts(image, name, column, delta):
    k = [s.name for s in T.SECTIONS].index(name)
    old = T.read_directory(image, len(T.SECTIONS))[k][column]
    field = "terms" if name == "terms" else name
    _raises(E.TableSizeError, _set_dir(image, name, column, old + delta), field)


# ---- section contents ------------------------------------------------------------------------

def test_non_finite_value_is_refused(image_f64):
    off, _ = _section(image_f64, "mf_centre")
    data = bytearray(image_f64)
    struct.pack_into("<d", data, off + 8, float("nan"))
    _raises(E.TableValueError, T.seal(bytes(data)), "mf_centre")


def test_fixed_word_that_is_not_sign_extended_is_refused():
    data = _set_word(export("q4.12"), "mf_centre", 0, 0x00010000)
    _raises(E.TableValueError, data, "mf_centre")


@pytest.mark.parametrize("name, index, word, cls, field", [
    ("sel_index", 0, 10, E.TableValueError, "sel_index"),
    ("sel_index", 1, 0, E.TableValueError, "sel_index"),
    ("mf_input", 0, 7, E.TableConsistencyError, "network"),
    ("rule_mf", 0, 14, E.TableConsistencyError, "network"),
    ("rule_mf", 0, 0xFFFFFFFF, E.TableConsistencyError, "network"),
    ("mf_width", 0, 0x80000000, E.TableConsistencyError, "network"),
    ("mf_width", 0, 0x00800000, E.TableConsistencyError, "network"),
    ("mf_inv_width", 2, 0x00000000, E.TableConsistencyError, "mf_inv_width"),
    ("input_scale", 1, 0x80000000, E.TableValueError, "input_scale"),
    ("term_mask", 7, 0xFFFFFFFF, E.TableValueError, "term_mask"),
    ("labels", 0, 0xFFFF0006, E.TableValueError, "labels"),
    ("labels", 0, 0x6E000000, E.TableValueError, "labels"),
    ("feature_names", 0, 0x41414141, E.TableValueError, "feature_names")])
def test_bad_section_contents(image, name, index, word, cls, field):
    _raises(cls, _set_word(image, name, index, word), field)


def test_a_term_mask_bit_without_its_term_is_inconsistent(image):
    t = load_tables(image)
    first = int(np.flatnonzero(t.network.term_mask.ravel())[0])
    words = t.words["term_mask"].copy()
    words[first // 32] ^= np.uint32(1 << (first % 32))
    _raises(E.TableConsistencyError, _set_word(image, "term_mask", first // 32,
                                               int(words[first // 32])), "terms")


def test_duplicate_labels_are_refused(image):
    off, n_words = _section(image, "labels")
    words = T.pack_strings(["normal"] * 6)
    assert words.size <= n_words
    data = bytearray(image)
    data[off:off + 4 * n_words] = np.concatenate(
        [words, np.zeros(n_words - words.size, "<u4")]).tobytes()
    _raises(E.TableValueError, T.seal(bytes(data)), "labels")


# ---- fuzzing: only TableError escapes --------------------------------------------------------

def _only_table_errors(data):
    try:
        load_tables(data)
    except E.TableError:
        pass


@FUZZ
@given(st.binary(max_size=600))
def test_fuzz_random_bytes(data):
    with pytest.raises(E.TableError):
        load_tables(data)


@FUZZ
@given(st.binary(min_size=T.HEADER_BYTES, max_size=2000))
def test_fuzz_random_bytes_with_a_valid_magic_and_version(data):
    head = T.MAGIC + struct.pack("<HH", T.VERSION, T.HEADER_BYTES) + struct.pack("<I", len(data))
    _only_table_errors(T.seal(head + data[len(head):]))


@FUZZ
@given(st.data())
def test_fuzz_single_byte_mutation_is_always_rejected(image, data):
    pos = data.draw(st.integers(0, len(image) - 1))
    value = data.draw(st.integers(0, 255).filter(lambda v: v != image[pos]))
    mutated = image[:pos] + bytes([value]) + image[pos + 1:]
    with pytest.raises(E.TableError):
        load_tables(mutated)


@FUZZ
@given(st.data())
def test_fuzz_resealed_mutations_raise_only_table_errors(image, data):
    mutated = bytearray(image)
    for _ in range(data.draw(st.integers(1, 4))):
        pos = data.draw(st.integers(0, len(image) - 1))
        mutated[pos] = data.draw(st.integers(0, 255))
    _only_table_errors(T.seal(bytes(mutated)))


@FUZZ
@given(st.data())
def test_fuzz_header_fields_raise_only_table_errors(image, data):
    header = T.Header.unpack(image)
    ints = [f for f, v in header._asdict().items() if isinstance(v, int) and f != "crc32"]
    field = data.draw(st.sampled_from(ints + ["fs", "lam", "p0", "svf_cutoff", "trace_max"]))
    if isinstance(getattr(header, field), float):
        value = data.draw(st.floats(allow_nan=True, allow_infinity=True))
    else:
        width = {"q_frac": (-128, 127)}.get(field)
        size = struct.calcsize("<" + _CODE[field])
        value = data.draw(st.integers(*(width or (0, 256 ** size - 1))))
    _only_table_errors(T.patch_header(image, **{field: value}))


_CODE = dict(T.HEADER_FIELDS)


# ---- per-variable formats (version 5; kind: version 6) ---------------------------------------

@pytest.fixture(scope="module")
def image_vars():
    from dsp.formats.fixed import QFormat
    return export_vars("q24.40", (T.VarFormat("io.y1", QFormat(32, 23), 55.25),
                                  T.VarFormat("chain.rls0.alpha4", QFormat(32, 11), 1.474e5)))


def export_vars(fmt, var_formats):
    from test_tables import typical_description

    from host.exporter import export_tables
    net, cfg, sel, sc = typical_description()
    return export_tables(net, config=cfg, selection=sel, scaling=sc, number_format=fmt,
                         var_formats=var_formats)


def test_var_formats_section_words_are_word_frac_and_the_binary64_max(image_vars):
    off, n = _section(image_vars, "var_formats")
    rows = [struct.unpack_from("<iid", image_vars, off + 16 * k) for k in range(n // 4)]
    assert rows == [(32, 23, 55.25), (32, 11, 1.474e5)]
    t = load_tables(image_vars)
    assert [(f.name, f.q.word, f.q.frac, f.max_abs) for f in t.var_formats] == [
        ("io.y1", 32, 23, 55.25), ("chain.rls0.alpha4", 32, 11, 1.474e5)]


@pytest.mark.parametrize("index, word, needle", [
    (0, 0, "io.y1: Q word 0"),                       # q_word of io.y1
    (1, 27, "io.y1: max |x| 55.25 at training does not fit Q5.27"),
    (5, 23, "chain.rls0.alpha4: max |x| 147400 at training does not fit Q9.23")])
def test_damaged_var_formats_are_refused_naming_the_variable(image_vars, index, word, needle):
    err = _raises(E.TableValueError, _set_word(image_vars, "var_formats", index, word),
                  "var_formats")
    assert needle in str(err)


def test_a_normalised_variable_is_kind_1_in_bits_8_15_of_its_word_field():
    """A normalised word (a mantissa with its own exponent) holds any max: q_word carries
    kind 1 in bits 8-15 (256 + 24 for a 24-bit mantissa), the loader gives FixedArith a
    dsp.formats.fixed.Normalised for it; kind 2 is refused naming the variable."""
    from dsp.formats.fixed import Normalised, QFormat
    image = export_vars("q24.40", (T.VarFormat("chain.rls0.p0", QFormat(24, 2), 1e6, True),
                                   T.VarFormat("io.y1", QFormat(32, 23), 55.25)))
    off, _ = _section(image, "var_formats")
    assert struct.unpack_from("<iid", image, off) == (256 + 24, 2, 1e6)
    t = load_tables(image)
    assert t.formats() == {"chain.rls0.p0": Normalised(24), "io.y1": QFormat(32, 23)}
    assert str(t.var_formats[0]) == "24-bit mantissa + exponent"
    err = _raises(E.TableValueError, _set_word(image, "var_formats", 0, 512 + 24),
                  "var_formats")
    assert "chain.rls0.p0: Q word 24, kind 2" in str(err)


def test_var_section_counts_must_agree(image_vars):
    _raises(E.TableSizeError, _set_dir(image_vars, "var_formats", 5, 4), "var_formats")
    _raises(E.TableLimitError, _set_dir(image_vars, "var_names", 5, T.MAX_VARS + 1),
            "var_names")

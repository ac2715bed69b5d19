"""The network-tables ABI (firmware_model.tables), the exporter and `tables inspect`.

Round trips hold bits, not closeness: for every number format, export -> load -> decode equals
``make_arith(fmt).decode(make_arith(fmt).encode(x))`` of the float64 description exactly.
"""

import argparse
import json
import math
import struct
import zlib
from dataclasses import replace

import numpy as np
import pytest

from dsp.formats import make_arith
from dsp.sonfin import quantize_network
from dsp.sonfin_tables import SonfinNetwork
from firmware_model import tables as T
from firmware_model.errors import TableConfigError, TableFormatError, TableValueError
from firmware_model.loader import load_file, load_tables, pipeline_features
from host.cli import cmd_tables
from host.exporter import export_tables, write_image

FORMATS = ("float64", "ieee32", "c3x", "q8.24", "q4.12", "q16.40")
LABELS = ("normal", "disturbance", "imbalance", "misalignment", "looseness", "faulty-bearing")


def typical_description(*, n=5, per_input=3, rules=8, lt=False, seed=0, model="ct",
                        rls_form="conventional", forcing_lags=False, orders=False):
    """A network of the paper's size class: (network, config, selection, scaling)."""
    rng = np.random.default_rng(seed)
    o = len(LABELS)
    rule_mf = np.array([[j * per_input + rng.integers(per_input) for j in range(n)]
                        for _ in range(rules)])
    mask = rng.random((o, rules, n)) < 0.5
    cons = rng.normal(size=(o, rules, 1 + n))
    cons[:, :, 1:][~mask] = 0.0
    net = SonfinNetwork(np.repeat(np.arange(n), per_input), rng.normal(size=n * per_input),
                        rng.uniform(0.2, 1.0, size=n * per_input), rule_mf, cons, mask, LABELS,
                        lt=rng.normal(size=(n, n)) if lt else None)
    cfg = T.FdiConfig(model=model, n_features=2 * n, window=128,
                      forcing="none" if model == "ct" else "unbalance", rls_form=rls_form,
                      forcing_lags=forcing_lags, orders=orders)
    cfg = replace(cfg, n_features=pipeline_features(cfg))     # what boot and inspect accept
    sel = T.FeatureSelection(tuple(range(0, 2 * n, 2)), tuple(f"mean f{j}" for j in range(n)))
    scaling = T.InputScaling(rng.normal(size=n), rng.uniform(0.5, 2.0, size=n))
    return net, cfg, sel, scaling


def export(fmt="c3x", **kw):
    net, cfg, sel, sc = typical_description(**kw)
    return export_tables(net, config=cfg, selection=sel, scaling=sc, number_format=fmt)


def _quantized(fmt, x):
    ar = make_arith(fmt)
    return ar.decode(ar.encode(np.asarray(x, dtype=np.float64)))


# ---- layout constants ------------------------------------------------------------------------

def test_header_struct_is_112_bytes_and_sections_are_numbered_in_order():
    codes = "".join(code for _, code in T.HEADER_FIELDS)
    assert codes == "4sHHIIBBbBBBBBHHHHHBBHHIBBBB" + "d" * 8
    assert struct.calcsize("<" + codes) == T.HEADER_BYTES == 112
    assert [s.id for s in T.SECTIONS] == list(range(1, len(T.SECTIONS) + 1))


@pytest.mark.parametrize("fmt, fields, wpv", [
    ("float64", (0, 0, 0), 2), ("ieee32", (1, 0, 0), 1), ("c3x", (2, 0, 0), 1),
    ("q8.24", (3, 32, 24), 1), ("Q1.15", (3, 16, 15), 1), ("q16.40", (3, 56, 40), 2)])
def test_format_fields_and_name_round_trip(fmt, fields, wpv):
    assert T.format_fields(fmt) == fields
    assert T.format_name(*fields) == fmt.lower()
    assert T.words_per_value(fmt) == wpv


def test_format_name_rejects_codes_that_name_no_format():
    with pytest.raises(TableFormatError, match="fmt_kind"):
        T.format_name(7, 0, 0)
    with pytest.raises(TableFormatError, match="q_word"):
        T.format_name(3, 65, 0)
    with pytest.raises(TableFormatError, match="q_word"):
        T.format_name(2, 32, 0)
    with pytest.raises(TableFormatError, match="number_format"):
        T.format_fields("bfloat16")


# ---- words -----------------------------------------------------------------------------------

@pytest.mark.parametrize("fmt, x, words", [
    ("c3x", [1.0, 0.1, -1.0, 0.0], [0x00000000, 0xFC4CCCCD, 0xFF800000, 0x80000000]),
    ("ieee32", [1.0, -2.0], [0x3F800000, 0xC0000000]),
    ("float64", [1.0], [0x00000000, 0x3FF00000]),
    ("q8.24", [1.0, -1.0], [0x01000000, 0xFF000000]),
    ("q1.15", [-1.0, 0.5], [0xFFFF8000, 0x00004000]),
    ("q16.48", [-1.0], [0x00000000, 0xFFFF0000])])
def test_values_to_words_gives_documented_bit_patterns(fmt, x, words):
    ar = make_arith(fmt)
    got = T.values_to_words(ar.encode(np.array(x)), fmt)
    assert got.dtype == np.dtype("<u4")
    assert [int(w) for w in got] == words
    back = T.words_to_values(got, fmt)
    assert np.array_equal(ar.decode(back), _quantized(fmt, x))


def test_strings_round_trip_and_pad_to_words():
    words = T.pack_strings(["ω01 mean", "e"])
    assert words.size == -(-(2 + len("ω01 mean".encode()) + 2 + 1) // 4)
    assert T.unpack_strings(words, 2, "names") == ("ω01 mean", "e")


@pytest.mark.parametrize("bad", ["", "a\nb", "x" * 65, 3])
def test_pack_strings_refuses_empty_long_control_or_non_string(bad):
    with pytest.raises(TableValueError, match="names"):
        T.pack_strings([bad])


def test_bits_are_lsb_first_in_words():
    mask = np.zeros(40, dtype=bool)
    mask[[0, 33]] = True
    words = T.pack_bits(mask)
    assert [int(w) for w in words] == [1, 2]
    assert np.array_equal(T.unpack_bits(words, 40, "m"), mask)


def test_crc_is_zlib_crc32_of_the_image_with_the_field_zeroed():
    image = export()
    stored = struct.unpack_from("<I", image, T.CRC_OFFSET)[0]
    zeroed = image[:T.CRC_OFFSET] + bytes(4) + image[T.CRC_OFFSET + 4:]
    assert stored == zlib.crc32(zeroed) == T.crc_of(image)
    assert T.seal(image) == image


# ---- export -> load round trip ---------------------------------------------------------------

@pytest.mark.parametrize("fmt", FORMATS)
@pytest.mark.parametrize("lt", [False, True])
def test_round_trip_decodes_to_the_quantized_description_exactly(fmt, lt):
    """Every configuration field comes back (lt: the UD RLS and a DT model with eq. 45's lags)."""
    net, cfg, sel, sc = typical_description(lt=lt, rls_form="ud" if lt else "conventional",
                                            model="dt" if lt else "ct", forcing_lags=lt)
    t = load_tables(export_tables(net, config=cfg, selection=sel, scaling=sc, number_format=fmt))
    assert t.number_format == fmt and t.config == cfg and t.selection == sel
    got = t.network
    for name in ("mf_centre", "mf_width", "consequent") + (("lt",) if lt else ()):
        assert np.array_equal(getattr(got, name), _quantized(fmt, getattr(net, name))), name
    assert np.array_equal(t.scaling.offset, _quantized(fmt, sc.offset))
    assert np.array_equal(t.scaling.scale, _quantized(fmt, sc.scale))
    for name in ("mf_input", "rule_mf", "term_mask"):
        assert np.array_equal(getattr(got, name), getattr(net, name)), name
    assert got.labels == net.labels and (got.lt is None) == (not lt)


@pytest.mark.parametrize("fmt", FORMATS)
def test_image_words_equal_the_recall_kernels_own_quantization(fmt):
    """dsp.sonfin.quantize_network of the loaded network gives the image's words, 1/w included."""
    net, cfg, sel, sc = typical_description()
    t = load_tables(export_tables(net, config=cfg, selection=sel, scaling=sc, number_format=fmt))
    ar = make_arith(fmt)
    kw = quantize_network(ar, t.network, offset=t.scaling.offset, scale=t.scaling.scale)
    for name, words in (("mf_centre", kw.centre), ("mf_inv_width", kw.inv_width),
                        ("input_offset", kw.offset), ("input_scale", kw.scale)):
        assert np.array_equal(T.values_to_words(np.array(words), fmt), t.words[name]), name
    a0 = [w for row in kw.a0 for w in row]
    assert np.array_equal(T.values_to_words(np.array(a0), fmt), t.words["a0"])


def test_loaded_tables_are_immutable():
    t = load_tables(export())
    with pytest.raises(ValueError):
        t.network.mf_centre[0] = 1.0
    with pytest.raises(ValueError):
        t.words["a0"][0] = 1
    with pytest.raises(TypeError):
        t.words["a0"] = None
    with pytest.raises(AttributeError):
        t.config = None


def test_words_used_counts_every_section_and_fits_the_image():
    image = export("float64")
    t = load_tables(image)
    used = t.words_used()
    assert set(used) == {s.name for s in T.SECTIONS}
    n, m, r, o = 5, 15, 8, 6
    assert used["mf_centre"] == 2 * m and used["a0"] == 2 * o * r and used["rule_mf"] == r * n
    assert used["terms"] == 2 * int(t.network.term_mask.sum())
    assert used["term_mask"] == -(-o * r * n // 32)
    dir_end = T.HEADER_BYTES + T.DIR_ENTRY_BYTES * len(T.SECTIONS)
    assert dir_end + 4 * sum(used.values()) == len(image) == t.image_bytes


def test_target_words_are_what_arith_load_takes():
    t = load_tables(export("c3x"))
    ar = make_arith("c3x")
    words = t.target_words("mf_centre")
    assert np.array_equal(ar.decode(words), t.network.mf_centre)
    with pytest.raises(KeyError):
        t.target_words("rule_mf")


@pytest.mark.parametrize("fmt, field", [("q1.15", "input_offset"), ("c3x", "mf_centre"),
                                        ("ieee32", "mf_centre")])
def test_export_refuses_values_the_format_cannot_hold(fmt, field):
    net, cfg, sel, sc = typical_description()
    if field == "input_offset":
        sc = T.InputScaling(sc.offset * 0 + 300.0, sc.scale)
    else:
        net = SonfinNetwork(net.mf_input, net.mf_centre * 0 + 1e300, net.mf_width, net.rule_mf,
                            net.consequent, net.term_mask, net.labels)
    with pytest.raises(TableValueError, match=field):
        export_tables(net, config=cfg, selection=sel, scaling=sc, number_format=fmt)


def test_export_refuses_a_selection_that_does_not_fit_the_network():
    net, cfg, sel, sc = typical_description()
    with pytest.raises(ValueError, match="sel_index"):
        export_tables(net, config=cfg, selection=T.FeatureSelection((0, 1), ("a", "b")),
                      scaling=sc, number_format="c3x")
    with pytest.raises(TableValueError, match="sel_index"):
        bad = T.FeatureSelection((0, 2, 4, 6, 99), sel.names)
        export_tables(net, config=cfg, selection=bad, scaling=sc, number_format="c3x")


@pytest.mark.parametrize("change, field", [
    ({"model": "xx"}, "model"), ({"forcing": "literal"}, "forcing"), ({"lam": 1.5}, "lam"),
    ({"window": 1}, "window"), ({"svf_order": 2}, "svf_order"), ({"p0": float("nan")}, "p0"),
    ({"alarm_latch": 0}, "alarm_latch"), ({"trace_max": -1.0}, "trace_max"),
    ({"fs": "200"}, "fs"), ({"window": 128.0}, "window"), ({"rls_form": "qr"}, "rls_form"),
    ({"forcing_lags": True}, "forcing_lags"), ({"forcing_lags": 1}, "forcing_lags")])
def test_config_refuses_out_of_range_fields(change, field):
    with pytest.raises(TableConfigError, match=field):
        T.FdiConfig(**{"model": "ct", "n_features": 10, "window": 128, **change})


def test_write_image_replaces_the_file_whole(tmp_path):
    path = tmp_path / "t.bin"
    path.write_bytes(b"old")
    image = export()
    write_image(path, image)
    assert path.read_bytes() == image
    assert [p.name for p in tmp_path.iterdir()] == ["t.bin"]
    assert load_file(path).crc32 == T.crc_of(image)


# ---- tables inspect --------------------------------------------------------------------------

def _inspect(argv):
    parser = argparse.ArgumentParser()
    cmd_tables.add_parser(parser.add_subparsers())
    args = parser.parse_args(["tables", "inspect", *argv])
    return args.run(args)


def test_inspect_prints_header_config_sections_and_crc(tmp_path, capsys):
    path = tmp_path / "t.bin"
    write_image(path, export("q8.24", model="dt", rls_form="ud", forcing_lags=True,
                             orders=True))
    assert _inspect([str(path)]) == 0
    out = capsys.readouterr().out
    for text in (f"ABI version {T.VERSION}", "q8.24", "forcing unbalance with lags", "form ud",
                 "order tracking 1X and 2X", "28 features", "crc32",
                 ": ok",
                 "mf_inv_width",
                 "faulty-bearing", "mean f0", "8 rules"):
        assert text in out, text


def test_inspect_json_is_one_object(tmp_path, capsys):
    path = tmp_path / "t.bin"
    write_image(path, export("c3x"))
    assert _inspect([str(path), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["crc32"]["ok"] and report["counts"]["rules"] == 8
    assert [s["name"] for s in report["sections"]] == [s.name for s in T.SECTIONS]
    centre = next(s for s in report["sections"] if s["name"] == "mf_centre")
    assert centre["first"] == list(load_file(path).network.mf_centre[:4])


def test_inspect_of_a_bad_image_raises_an_error_naming_the_file(tmp_path):
    path = tmp_path / "bad.bin"
    path.write_bytes(export()[:50])
    with pytest.raises(ValueError, match=r"bad\.bin: header: image is 50 bytes"):
        _inspect([str(path)])


# ---- per-variable formats --------------------------------------------------------------------

def test_export_refuses_a_variable_format_that_cannot_hold_its_range():
    from dsp.formats.fixed import QFormat
    net, cfg, sel, sc = typical_description()
    with pytest.raises(TableValueError, match=r"^var_formats: io\.y1: max \|x\| 55\.25 at "
                       r"training does not fit Q4\.12 \(largest 7\.99976\)$"):
        export_tables(net, config=cfg, selection=sel, scaling=sc, number_format="q24.40",
                      var_formats=[T.VarFormat("io.y1", QFormat(16, 12), 55.25)])


def test_inspect_lists_each_variable_format_range_and_headroom(tmp_path, capsys):
    from dsp.formats.fixed import QFormat
    net, cfg, sel, sc = typical_description()
    path = tmp_path / "v.bin"
    write_image(path, export_tables(
        net, config=cfg, selection=sel, scaling=sc, number_format="q24.40",
        var_formats=[T.VarFormat("io.y1", QFormat(32, 23), 55.25),
                     T.VarFormat("window.s.xi1", QFormat(32, 40), 0.004774, True)]))
    assert _inspect([str(path), "--json"]) == 0
    v = json.loads(capsys.readouterr().out)["variables"]
    # headroom m - 1 - log2 max|x|: Q9.23 over 55.25 is 8 - 5.788 = 2.212 bits
    assert v[0] == {"name": "io.y1", "format": "Q9.23", "word": 32, "frac": 23,
                    "max_abs": 55.25, "headroom_bits": round(8 - math.log2(55.25), 3),
                    "normalised": False}
    assert v[1] == {"name": "window.s.xi1", "format": "32-bit mantissa + exponent", "word": 32,
                    "frac": None, "max_abs": 0.004774, "headroom_bits": None,
                    "normalised": True}
    assert _inspect([str(path)]) == 0
    out = capsys.readouterr().out
    assert "2 per-variable formats" in out
    assert "io.y1" in out and "Q9.23" in out and "headroom 2.2" in out
    assert "window.s.xi1" in out and "normalised: one Q format of the word cannot hold it" in out


def test_per_variable_formats_take_no_sonfin_table_words_on_the_target():
    """The formats become the fixed-point build's ASH shift counts (immediates): the recall's
    table memory is that of the same network without them."""
    from dsp.formats.fixed import QFormat
    from firmware_model.program import _sonfin_words
    net, cfg, sel, sc = typical_description()
    plain = export_tables(net, config=cfg, selection=sel, scaling=sc, number_format="q24.40")
    formats = export_tables(net, config=cfg, selection=sel, scaling=sc, number_format="q24.40",
                            var_formats=[T.VarFormat("io.y1", QFormat(32, 23), 55.25),
                                         T.VarFormat("window.s.xi1", QFormat(64, 40), 0.004774)])
    assert len(formats) > len(plain)
    assert _sonfin_words(load_tables(formats), "q24.40") == _sonfin_words(load_tables(plain),
                                                                         "q24.40")

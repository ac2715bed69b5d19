"""`rotorfdi firmware build` (firmware_model.asmgen.build): the interrupt-driven image of small
CT c3x tables -- the settling and the settled ISR, the window ends, the wrapper -- the programs
where the build says, apart from each other, each data section inside one 64K-word page; the
hex image holds exactly the programs', the wrapper's, the 1/n table's and the on-chip words';
the written .asm files assemble again to the same words; every code word's disassembly
assembles back to it, and a planted fault in the disassembler is caught; the command writes
the files, and refuses a missing, a corrupt and a non-c3x tables file with one line naming it
(exit 1, no traceback).  That the image runs as the model is tests/test_iss_image.py's.
"""

from __future__ import annotations

import re
import subprocess
import sys

import pytest
from test_compiled_isr import _tables

from firmware_model.asm import assemble, disassembler
from firmware_model.asmgen.build import (
    ONCHIP_DATA,
    PROGRAMS,
    STACK_WORDS,
    TEXT,
    RoundTripError,
    build,
    place,
    spans,
)
from firmware_model.asmgen.wrapper import VARS
from firmware_model.memmap import c32_map, region_of
from host import cli
from host.exporter import export_tables

FILES = [f"{n}.{ext}" for n in (*PROGRAMS, "wrapper") for ext in ("asm", "lst", "map")] + \
    ["firmware.hex", "memory.txt"]


@pytest.fixture(scope="module")
def tables():
    return _tables("ct")


@pytest.fixture(scope="module")
def built(tables):
    return build(tables)


def _image_bytes(tables, fmt: str = "c3x") -> bytes:
    return export_tables(tables.network, config=tables.config, selection=tables.selection,
                         scaling=tables.scaling, number_format=fmt)


def _read_hex(path) -> dict[int, int]:
    out = {}
    for line in path.read_text().splitlines():
        assert re.fullmatch(r"[0-9A-F]{6} [0-9A-F]{8}", line), line
        a, w = line.split()
        out[int(a, 16)] = int(w, 16)
    return out


def test_the_programs_sit_apart_in_the_regions_claimed(built):
    assert list(built.programs) == list(PROGRAMS)
    spans = []
    for p in built.programs.values():
        for (a, b), n in ((p.text_range, p.code_words), (p.data_range, p.data_words)):
            assert n > 0 and b - a + 1 == n
            assert a % 0x100 == 0 or a == ONCHIP_DATA
            ends = {region_of(x, built.regions).name for x in (a, b)}
            assert len(ends) == 1 or ends == {"RAM0", "RAM1"}      # on chip: one 512-word block
            spans.append((a, b, p.name))
        assert p.data_base >> 16 == p.data_range[1] >> 16      # one DP page
        words = p.program.sections
        assert sorted(words[".text"]) == list(range(*p.text_range)) + [p.text_range[1]]
        assert sorted(words[".data"]) == list(range(*p.data_range)) + [p.data_range[1]]
        assert p.sections[0].first == p.text_base and p.sections[-1].last == p.text_range[1]
        assert sum(s.words for s in p.sections) == p.code_words
    spans.sort()
    assert spans[0][0] == TEXT
    for (_, b, _), (a, _, _) in zip(spans, spans[1:]):
        assert a > b, spans                               # consecutive, no overlap
    report = built.memory_report()
    external = 0
    for p in built.programs.values():
        assert f"STRB0  {p.text_base:06X}-{p.text_range[1]:06X}" in report
        chip = p.data_base == ONCHIP_DATA
        where = "RAM0+RAM1" if chip else "STRB0"
        assert f"{where} {' ' if not chip else ''}{p.data_base:06X}-{p.data_range[1]:06X}" \
            in report
        external += p.code_words + (0 if chip else p.data_words)
    img = built.img                   # vectors, the wrapper's code and words, the 1/n table
    external += len(built.wrapper.image()) + 2 * img.window
    assert re.search(rf"STRB0\s+{external}\s+8388608", report), report
    assert re.search(rf"vars, stack\s+0\s+{len(VARS) + STACK_WORDS}\s+-\s+RAM1", report), report
    assert sum(p.data_base == ONCHIP_DATA for p in built.programs.values()) == 1
    assert {s.kernel for s in built.programs["window_end"].sections} == \
        {"(start)", "window_finish", "amplitudes", "sonfin"}


def test_placement_rules():
    on = place({"isr_settling": (300, 400), "isr": (300, 500), "window_end": (300, 200)})
    assert on["isr"][1] == ONCHIP_DATA                     # the settled ISR first
    assert on["isr_settling"] == (0x100, 0x300) and on["window_end"][1] != ONCHIP_DATA
    assert place({"isr": (10, 513)})["isr"][1] == 0x200    # too big for RAM0 + RAM1
    assert place({"isr": (10, 20)}, onchip=False)["isr"][1] == 0x200
    kept = place({"isr_settling": (300, 400), "isr": (300, 500)}, room=448)   # 64 words kept
    assert kept["isr"][1] != ONCHIP_DATA and kept["isr_settling"][1] == ONCHIP_DATA
    crossing = place({"isr_settling": (0xFE00, 0x400), "isr": (10, 10)}, onchip=False)
    assert crossing["isr_settling"] == (0x100, 0x10000)    # the data moved to the next page
    assert crossing["isr"][0] == 0x10400
    regions = c32_map()
    assert spans(0x87FE00, 0x87FF2B, regions) == {"RAM0": 256, "RAM1": 44}   # on-chip data
    assert spans(0x100, 0x7FF, regions) == {"STRB0": 0x700}
    with pytest.raises(ValueError, match="leaves its region STRB0"):
        spans(0x7FFF00, 0x808000, regions)                # into the peripherals
    with pytest.raises(ValueError, match="reserved"):
        spans(0x7FFF00, 0x800100, regions)


def test_the_files_hold_the_programs(built, tmp_path):
    written = built.write(tmp_path)
    assert sorted(p.name for p in written) == sorted(FILES)
    assert not list(tmp_path.glob(".*.tmp"))
    image = _read_hex(tmp_path / "firmware.hex")
    assert list(image) == sorted(image)
    want = dict(built.wrapper.image())
    for p in built.programs.values():
        want.update(p.program.image())
    img = built.img
    for j in range(2 * img.window):                    # the 1/n table
        want[img.inv_table + j] = img.words[img.inv_table + j]
    want.update({a: img.words[a] for a in img.vars.values()})
    assert image == want == built.image()
    assert len(image) == sum(p.code_words + p.data_words for p in built.programs.values()) + \
        len(built.wrapper.image()) + 2 * img.window + len(img.vars)
    for p in built.programs.values():
        src = (tmp_path / f"{p.name}.asm").read_text()
        text, data = (int(x, 16) for x in re.search(
            r"\.text at 0x([0-9A-F]+), \.data at 0x([0-9A-F]+)", src).groups())
        assert (text, data) == (p.text_base, p.data_base)
        again = assemble(src, {".text": text, ".data": data})
        assert again.image() == p.program.image()
        lst = (tmp_path / f"{p.name}.lst").read_text()
        assert f"{p.text_base:06X}  {image[p.text_base]:08X}  start" in lst
        symbols = (tmp_path / f"{p.name}.map").read_text()
        assert f"{p.text_base:06X}     start" in symbols
        assert f"{p.data_base:06X}     D" in symbols
    src = (tmp_path / "wrapper.asm").read_text()
    text, data = (int(x, 16) for x in re.search(
        r"\.text at 0x([0-9A-F]+), \.data at 0x([0-9A-F]+)", src).groups())
    again = assemble(src, {".text": text, ".data": data, "vectors": 0})
    assert again.image() == built.wrapper.image()
    assert image[9] == built.wrapper.symbols["tint0"] and image[0] == \
        built.wrapper.symbols["reset"]                    # the vectors: reset, INT0, TINT0
    assert image[1] == built.wrapper.symbols["int0"]
    assert (tmp_path / "memory.txt").read_text() == built.memory_report()


def test_a_planted_disassembler_fault_fails_the_build(tables, monkeypatch):
    honest = disassembler.disassemble
    planted = []

    def wrong(word, address=0):
        text = honest(word, address)
        if not planted and text.startswith("LDF "):
            planted.append(address)
            return "LDI " + text[4:]                      # a wrong mnemonic, same operands
        return text

    monkeypatch.setattr(disassembler, "disassemble", wrong)
    with pytest.raises(RoundTripError, match=r"isr_settling: 0x000101 .* 'LDI "):
        build(tables)
    assert planted == [TEXT + 1]


def test_build_refuses_tables_of_another_format(tables):
    from firmware_model.loader import load_tables
    with pytest.raises(ValueError, match="c3x"):
        build(load_tables(_image_bytes(tables, "ieee32")))


def test_the_command_writes_the_files(tables, tmp_path, capsys):
    path = tmp_path / "ct.rfdi"
    path.write_bytes(_image_bytes(tables))
    out = tmp_path / "fw"
    code = cli.main(["firmware", "build", "--tables", str(path), "--out", str(out),
                     "--wait-states", "2"])
    stdout = capsys.readouterr().out
    assert code == 0
    assert sorted(p.name for p in out.iterdir()) == sorted(FILES)
    assert "STRB0 wait states 2" in stdout and str(path) in stdout
    for name in FILES:
        assert str(out / name) in stdout
    assert (out / "memory.txt").read_text() in stdout


def _bad_tables(case: str, tables, folder):
    path = folder / f"{case}.rfdi"
    if case == "corrupt":
        path.write_bytes(_image_bytes(tables)[:100])
    elif case == "ieee32":
        path.write_bytes(_image_bytes(tables, "ieee32"))
    return path


def _one_error(err: str, path, case: str) -> None:
    lines = [line for line in err.splitlines() if line.strip()]
    assert "Traceback" not in err, err
    assert len(lines) == 1 and lines[0].startswith("rotorfdi firmware: error: "), lines
    assert path.name in lines[0]
    if case == "ieee32":
        assert "ieee32" in lines[0] and "c3x" in lines[0]


@pytest.mark.parametrize("case", ["missing", "corrupt", "ieee32"])
def test_the_command_refuses_a_bad_tables_file(case, tables, tmp_path, capsys):
    path = _bad_tables(case, tables, tmp_path)
    code = cli.main(["firmware", "build", "--tables", str(path), "--out", str(tmp_path / "fw")])
    assert code == 1
    _one_error(capsys.readouterr().err, path, case)
    assert not (tmp_path / "fw").exists()


def test_a_corrupt_tables_file_is_one_line_in_a_fresh_process(tables, tmp_path):
    path = _bad_tables("corrupt", tables, tmp_path)
    r = subprocess.run([sys.executable, "-m", "host.cli", "firmware", "build", "--tables",
                        path.name, "--out", "fw"], cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode == 1
    _one_error(r.stderr, path, "corrupt")
    assert not (tmp_path / "fw").exists()


def test_the_wait_states_are_a_usage_error_past_7(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["firmware", "build", "--tables", "t.rfdi", "--out", str(tmp_path),
                  "--wait-states", "8"])
    assert exc.value.code == 2
    assert "0..7" in capsys.readouterr().err

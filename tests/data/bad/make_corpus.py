"""Generate the bad-input corpus (tests/data/bad/) and its manifest, deterministically.

    python tests/data/bad/make_corpus.py          # rewrites the files beside this script

Every bad file is derived from one good 1.5 s simulated recording (``good.csv``) or one good
c3x tables image (``good_tables.bin``) by one documented damage.  ``manifest.json`` says, for
each entry, the command to run (``argv``, with ``{dir}`` for this folder and ``{tmp}`` for a
scratch folder) and the expected outcome:

* ``error``: exit 1, exactly one stderr line naming the file and ``where`` (the field or line);
* ``degraded``: exit 0 and every entry of ``flags`` in the ``--json`` summary: ``path`` is a
  dotted path to a count that must be at least ``min``, or ``input_flags``, which must hold a
  flag for this file with ``flag`` and every other key as given (docs/reliability.md).

``outputs`` lists files the command would write when it succeeds; after an error none of them
may exist under its final name.  tests/test_bad_inputs.py runs every entry.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from dsp.sonfin_tables import SonfinNetwork
from firmware_model.tables import (HEADER_BYTES, VERSION, FeatureSelection, Header, InputScaling,
                                   patch_header, seal)
from firmware_model.loader import pipeline_features
from host.exporter import export_tables
from host.features import default_config, feature_names
from host.recording import write_recording
from host.sim import simulate

HERE = Path(__file__).resolve().parent
SECONDS = 1.5
SETTLE = "0.25"
LABELS = ("normal", "imbalance")
DT_FEATURES = pipeline_features(default_config("dt"))


def _network(idx=(0, 8), n_features: int | None = None) -> bytes:
    """A small two-input, two-class c3x image (window 32) for the CT pipeline."""
    cfg = default_config("ct", window=32, alarm_latch=2)
    if n_features is not None:
        cfg = replace(cfg, n_features=n_features)
    rng = np.random.default_rng(1)
    net = SonfinNetwork(mf_input=np.array([0, 0, 1, 1]), mf_centre=rng.normal(size=4),
                        mf_width=np.full(4, 2.0), rule_mf=np.array([[0, 2], [1, 3]]),
                        consequent=rng.normal(size=(2, 2, 3)),
                        term_mask=np.ones((2, 2, 2), dtype=bool), labels=LABELS)
    names = feature_names("ct")
    sel = FeatureSelection(idx, tuple(names[i] if i < len(names) else f"f{i}" for i in idx))
    return export_tables(net, config=cfg, selection=sel,
                         scaling=InputScaling(np.array([150.0, 0.2]), np.array([0.1, 10.0])),
                         number_format="c3x")


def _simulated(name: str, fs: float = 200.0) -> str:
    rec = simulate("rotor-kit", "normal", seconds=SECONDS, seed=0, fs=fs)
    return write_recording(rec, HERE / name).read_text(encoding="utf-8")


def _split(text: str) -> tuple[list[str], list[str]]:
    """(header lines incl. the column row, data rows) of a recording's text."""
    lines = text.rstrip("\n").split("\n")
    k = next(i for i, line in enumerate(lines) if not line.startswith("#"))
    return lines[:k + 1], lines[k + 1:]


def _join(head, rows) -> str:
    return "\n".join(head + rows) + "\n"


def _set_cell(row: str, col: int, value: str) -> str:
    cells = row.split(",")
    cells[col] = value
    return ",".join(cells)


def _header_line(head, key, value):
    """Header with ``key`` set to ``value`` (None removes it)."""
    out = [line for line in head if not line.startswith(f"# {key}:")]
    if value is not None:
        out.insert(1, f"# {key}: {value}")
    return out


def _drop_pulses(rows, lo, hi):
    return [(_set_cell(_set_cell(r, 3, "0"), 4, "") if lo <= i < hi else r)
            for i, r in enumerate(rows)]


def _extra_pulse(rows, at):
    """A pulse flagged in row ``at`` (none there), 2 ms before its sample instant."""
    t = float(rows[at].split(",")[0])
    return [_set_cell(_set_cell(r, 3, "1"), 4, f"{t - 0.002:.6f}") if i == at else r
            for i, r in enumerate(rows)]


def _pulse_rows(rows):
    return [i for i, r in enumerate(rows) if r.split(",")[3] == "1"]


def recordings(text: str, other_rate: str) -> dict[str, tuple[str, str, dict]]:
    """name -> (file text, description, expectation) of every bad recording."""
    head, rows = _split(text)
    n = len(rows)
    line0 = len(head) + 1                      # file line of data row 0
    pulses = _pulse_rows(rows)
    swap = pulses[10]
    t_prev = rows[pulses[9]].split(",")[4]
    clipped = [_set_cell(_set_cell(r, 1, "2500.000000"), 2, "-2500.000000")
               if 100 <= i < 120 else r for i, r in enumerate(rows)]
    huge = [_set_cell(r, 1, "1e300") if i == 150 else r for i, r in enumerate(rows)]
    rate_head = _header_line(head, "sample_rate_hz", "100.0")
    err = lambda where: {"expect": "error", "where": where}     # noqa: E731
    deg = lambda *flags: {"expect": "degraded", "flags": list(flags)}     # noqa: E731
    cut = _join(head, rows)
    cut = cut[:cut.index(rows[200]) + len(rows[200]) // 2]
    last = pulses[-1]                          # cut inside the last pulse's kp_t_s digits
    last_cut = _join(head, rows[:last + 1])[:-4]
    return {
        "rec_empty": ("", "empty file", err(":1:")),
        "rec_header_only": (_join(head, []), "header and column row, no data rows",
                            err(f":{line0}:")),
        "rec_no_columns": ("\n".join(head[:-1]) + "\n", "metadata header only, no column row",
                           err(f":{line0 - 1}:")),
        "rec_truncated_mid_line": (cut, "file cut in the middle of data row 200",
                                   err(f":{line0 + 200}:")),
        "rec_truncated_last_field": (last_cut, "file cut inside the last row's kp_t_s digits "
                                     "(no final newline)", err(f":{line0 + last}:")),
        "rec_not_recording": ("t,y1,y2\n0,1,2\n", "a plain CSV, no format line", err(":1:")),
        "rec_binary": ("\x00\xff garbage \x01", "binary garbage", err(":1:")),
        "rec_nan": (_join(head, [_set_cell(r, 1, "nan") if i == 57 else r
                                 for i, r in enumerate(rows)]),
                    "NaN in y1 at row 57", err(f":{line0 + 57}: field 'y1_um'")),
        "rec_inf": (_join(head, [_set_cell(r, 2, "-inf") if i == 80 else r
                                 for i, r in enumerate(rows)]),
                    "-inf in y2 at row 80", err(f":{line0 + 80}: field 'y2_um'")),
        "rec_overflow_literal": (_join(head, [_set_cell(r, 1, "1e400") if i == 90 else r
                                              for i, r in enumerate(rows)]),
                                 "1e400 (overflows to inf) in y1", err(f":{line0 + 90}:")),
        "rec_not_a_number": (_join(head, [_set_cell(r, 2, "12..5") if i == 33 else r
                                          for i, r in enumerate(rows)]),
                             "'12..5' in y2", err(f":{line0 + 33}: field 'y2_um'")),
        "rec_gap": (_join(head, rows[:120] + rows[140:]), "20 rows missing after row 119",
                    err(f":{line0 + 120}: field 't_s'")),
        "rec_wrong_rate": (_join(rate_head, rows), "header says 100 Hz, stamps are 200 Hz",
                           err(f":{line0 + 1}: field 't_s'")),
        "rec_missing_rate": (_join(_header_line(head, "sample_rate_hz", None), rows),
                             "no sample_rate_hz key", err("field 'sample_rate_hz'")),
        "rec_rate_not_number": (_join(_header_line(head, "sample_rate_hz", "fast"), rows),
                                "sample_rate_hz: fast", err("field 'sample_rate_hz'")),
        "rec_rate_zero": (_join(_header_line(head, "sample_rate_hz", "0"), rows),
                          "sample_rate_hz: 0", err("field 'sample_rate_hz'")),
        "rec_other_rate": (other_rate, "a valid 400 Hz recording; the tables are for 200 Hz",
                           err("rec_other_rate.csv: sample rate 400")),
        "rec_missing_y2": (_join(head[:-1] + ["t_s,y1_um,kp,kp_t_s"],
                                 [",".join(c for j, c in enumerate(r.split(",")) if j != 2)
                                  for r in rows]),
                           "no y2_um column", err(f":{line0 - 1}: field 'y2_um'")),
        "rec_empty_y1_cells": (_join(head, [_set_cell(r, 1, "") if i >= 60 else r
                                            for i, r in enumerate(rows)]),
                               "y1 stops after row 59 (empty cells)",
                               err(f":{line0 + 60}: field 'y1_um'")),
        "rec_units_volts": (_join(_header_line(head, "displacement_unit", "V"), rows),
                            "displacement_unit: V", err("field 'displacement_unit'")),
        "rec_units_accel": (_join(_header_line(head, "displacement_unit", "g"), rows),
                            "displacement_unit: g", err("field 'displacement_unit'")),
        "rec_kp_bad_flag": (_join(head, [_set_cell(r, 3, "2") if i == pulses[4] else r
                                         for i, r in enumerate(rows)]),
                            "kp = 2", err(f":{line0 + pulses[4]}: field 'kp'")),
        "rec_kp_non_monotonic": (_join(head, [_set_cell(r, 4, t_prev) if i == swap else r
                                              for i, r in enumerate(rows)]),
                                 "pulse 10 carries pulse 9's time",
                                 err(f":{line0 + swap}: field 'kp_t_s'")),
        "rec_kp_outside_interval": (_join(head, [_set_cell(r, 4, "0.5") if i == pulses[2]
                                                 else r for i, r in enumerate(rows)]),
                                    "pulse time outside its row's sample interval",
                                    err(f":{line0 + pulses[2]}: field 'kp_t_s'")),
        "rec_clipped": (_join(head, clipped), "+-2500 um over rows 100-119 (ADC range is "
                        "about +-1270 um)", deg({"path": "events.adc_clipped", "min": 40})),
        "rec_clipped_declared": (_join(_header_line(head, "adc_clipped_y1", "17"), rows),
                                 "header declares 17 samples clipped at acquisition",
                                 deg({"path": "input_flags", "flag": "adc_clipped_at_acquisition",
                                      "field": "adc_clipped_y1", "samples": 17})),
        "rec_huge_value": (_join(head, huge), "1e300 um in y1 at row 150 (finite)",
                           deg({"path": "events.adc_clipped", "min": 1})),
        "rec_kp_dropout": (_join(head, _drop_pulses(rows, 100, 160)),
                           "no keyphasor pulse in rows 100-159 (0.3 s)",
                           deg({"path": "events.keyphasor_dropouts", "min": 1},
                               {"path": "events.keyphasor_lost_samples", "min": 40},
                               {"path": "input_flags", "flag": "keyphasor_lost",
                                "windows": [1, 3]})),
        "rec_kp_spurious": (_join(head, _extra_pulse(rows, (pulses[20] + pulses[21]) // 2)),
                            "a spurious photo-switch edge half-way between two pulses",
                            deg({"path": "events.keyphasor_glitches", "min": 1})),
        "rec_kp_none": (_join(head, _drop_pulses(rows, 0, n)), "no keyphasor pulse at all",
                        deg({"path": "input_flags", "flag": "keyphasor_never_valid",
                             "pulses": 0})),
    }


def tables(good: bytes) -> dict[str, tuple[bytes, str, str]]:
    """name -> (image, description, field the error names) of every bad tables image."""
    flipped = bytearray(good)
    flipped[12] ^= 0x10
    body = bytearray(good)
    body[-9] ^= 0x01
    h = Header.unpack(good)
    return {
        "tab_empty": (b"", "empty file", "header"),
        "tab_truncated_header": (good[:60], "cut inside the header", "header"),
        "tab_truncated_body": (good[:len(good) - 100], "last 100 bytes missing", "total_bytes"),
        "tab_trailing": (good + b"\0" * 8, "8 bytes appended", "total_bytes"),
        "tab_crc_flipped": (bytes(flipped), "one bit of the stored CRC flipped", "crc32"),
        "tab_body_flipped": (bytes(body), "one bit of a section flipped", "crc32"),
        "tab_magic": (b"RFDX" + good[4:], "wrong magic", "magic"),
        "tab_recording": (b"# rotorfdi-recording: 1\n", "a recording given as tables", "magic"),
        "tab_version": (patch_header(good, version=VERSION + 1), f"ABI version {VERSION + 1}",
                        "version"),
        "tab_format": (patch_header(good, fmt_kind=7), "number format code 7", "fmt_kind"),
        "tab_format_relabelled": (patch_header(good, fmt_kind=0),
                                  "c3x words declared float64", "words_per_value"),
        "tab_model_dt": (patch_header(good, model=1), "CT image relabelled DT (forcing none)",
                         "forcing"),
        "tab_model_code": (patch_header(good, model=5), "model code 5", "model"),
        "tab_n_features": (_network(idx=(0, DT_FEATURES - 2), n_features=DT_FEATURES),
                           f"CT tables for {DT_FEATURES} features (DT's count), input "
                           f"{DT_FEATURES - 2} selected", "n_features"),
        "tab_rules_absurd": (patch_header(good, n_rules=60000), "n_rules 60000", "n_rules"),
        "tab_rules_inconsistent": (patch_header(good, n_rules=h.n_rules + 1),
                                   "n_rules one more than the sections hold", "rule_mf"),
        "tab_outputs_zero": (patch_header(good, n_outputs=0), "n_outputs 0", "n_outputs"),
        "tab_lam_zero": (patch_header(good, lam=0.0), "RLS lambda 0", "lam"),
        "tab_total_huge": (seal(good[:8] + (0xFFFFFFF0).to_bytes(4, "little") + good[12:]),
                           "total_bytes 4 GB", "total_bytes"),
        "tab_header_size": (patch_header(good, header_bytes=HEADER_BYTES + 8),
                            "header_bytes 112", "header_bytes"),
    }


def manifest(recs, tabs) -> list[dict]:
    """One entry per bad file: argv, expectation, outputs that must not appear on error."""
    entries = []
    run = ["run", "--tables", "{dir}/good_tables.bin"]
    opts = ["--format", "float64", "--settle", SETTLE, "--json"]
    for name, (_, what, exp) in recs.items():
        f = f"{{dir}}/{name}.csv"
        entries.append({"name": name, "file": f"{name}.csv", "what": what,
                        "argv": run + [f, *opts, "--out", "{tmp}/log.jsonl"],
                        "outputs": ["{tmp}/log.jsonl"], **exp})
    for name in ("rec_nan", "rec_gap", "rec_truncated_mid_line"):
        exp = recs[name][2]
        entries.append({"name": f"{name}/evaluate", "file": f"{name}.csv",
                        "what": recs[name][1], "outputs": [],
                        "argv": ["evaluate", "--tables", "{dir}/good_tables.bin",
                                 f"{{dir}}/{name}.csv", "--json"], **exp})
        entries.append({"name": f"{name}/train", "file": f"{name}.csv", "what": recs[name][1],
                        "argv": ["train", "{dir}/good.csv", f"{{dir}}/{name}.csv",
                                 "--out", "{tmp}/tables.bin"],
                        "outputs": ["{tmp}/tables.bin"], **exp})
    for name, (_, what, field) in tabs.items():
        f = f"{{dir}}/{name}.bin"
        exp = {"expect": "error", "where": f"{field}:"}
        entries.append({"name": name, "file": f"{name}.bin", "what": what, "outputs": [],
                        "argv": ["tables", "inspect", f], **exp})
        entries.append({"name": f"{name}/run", "file": f"{name}.bin", "what": what,
                        "argv": ["run", "--tables", f, "{dir}/good.csv", *opts, "--out",
                                 "{tmp}/log.jsonl"], "outputs": ["{tmp}/log.jsonl"], **exp})
    return entries


def main() -> None:
    """Write every corpus file and manifest.json beside this script."""
    text = _simulated("good.csv")
    good = _network()
    (HERE / "good_tables.bin").write_bytes(good)
    recs, tabs = recordings(text, _simulated("rec_other_rate.csv", fs=400.0)), tables(good)
    for name, (body, _, _) in recs.items():
        (HERE / f"{name}.csv").write_bytes(body.encode("latin-1" if name == "rec_binary"
                                                       else "utf-8"))
    for name, (image, _, _) in tabs.items():
        (HERE / f"{name}.bin").write_bytes(image)
    (HERE / "manifest.json").write_text(json.dumps(manifest(recs, tabs), indent=1) + "\n",
                                        encoding="utf-8")


if __name__ == "__main__":
    main()

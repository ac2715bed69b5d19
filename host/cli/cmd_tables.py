"""``rotorfdi tables inspect FILE [--json]``: show what a network-tables image holds.

The image is validated by the firmware's own loader first, with the boot's check of the feature
count against the pipeline's for the model case; a bad image is one line on stderr naming the
file and field, exit 1.  A good one prints its header, front-end configuration,
feature selection, every section (kind, shape, words, offset, first decoded values), the CRC
status and, when the image carries per-variable formats, each variable's Q format (or its
normalised word: a mantissa with its own exponent), the largest |x| the float64 firmware
stored in it at training and the headroom in bits above it; with
``--json`` exactly one JSON object on stdout.
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import numpy as np

from dsp.formats import make_arith
from firmware_model.loader import NetworkTables, load_file
from firmware_model.tables import (
    BITS,
    INT,
    SECTIONS,
    STRINGS,
    VALUE,
    VAR_FORMAT_WORDS,
    VERSION,
    Header,
    crc_of,
    read_directory,
)

__all__ = ["add_parser", "run", "describe"]

_SHOWN = 4      # decoded values printed per section


def add_parser(sub) -> None:
    """Add the ``tables`` subcommand (``tables inspect``) to the ``rotorfdi`` subparsers."""
    p = sub.add_parser("tables", help="network-tables images", description=__doc__)
    tsub = p.add_subparsers(dest="tables_command", metavar="ACTION")
    tsub.required = True
    q = tsub.add_parser("inspect", help="validate and print a tables image")
    q.add_argument("file", type=Path, metavar="FILE")
    q.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.set_defaults(run=run)


def run(args) -> int:
    """Inspect ``args.file``; TableError and OSError propagate to the CLI (exit 1).

    The image must also be one the firmware boots: its feature count must be the pipeline's
    for its model case (firmware_model.loader.pipeline_features), as boot checks.
    """
    tables = load_file(args.file, pipeline=True)
    report = describe(tables, args.file.read_bytes())
    if args.json:
        print(json.dumps(report))
    else:
        print(_text(args.file, report))
    return 0


_SIGNAL_TEXT = ("mean and std of y1, y2 (DC position, spread) and of the residuals eps1, eps2; "
                "non-synchronous RMS, residual crest factor, 55-95 Hz band RMS and kurtosis per "
                "probe")


def _orders_text(c: dict) -> str:
    if not c["orders"]:
        return "off"
    return ("½X, 1X, 2X and 3X" if c["signal"] else "1X and 2X") + " amplitudes of both probes"


def describe(tables: NetworkTables, image: bytes) -> dict:
    """Plain-data description of a loaded image (the JSON form)."""
    h = Header.unpack(image)
    net = tables.network
    return {
        "abi_version": VERSION, "number_format": tables.number_format,
        "image_bytes": tables.image_bytes,
        "crc32": {"stored": f"0x{h.crc32:08X}", "computed": f"0x{crc_of(image):08X}",
                  "ok": h.crc32 == crc_of(image)},
        "config": asdict(tables.config),
        "counts": {"features": h.n_features, "inputs": net.n_inputs,
                   "membership_functions": len(net.mf_centre), "rules": net.n_rules,
                   "outputs": net.n_outputs, "linear_transform": net.lt is not None},
        "selection": [{"index": i, "name": n, "offset": float(o), "scale": float(s)}
                      for i, n, o, s in zip(tables.selection.indices, tables.selection.names,
                                            tables.scaling.offset, tables.scaling.scale)],
        "input_asinh": bool(tables.scaling.asinh),
        "labels": list(net.labels),
        "sections": _sections(tables, image, h),
        "words_total": sum(tables.words_used().values()),
        "variables": [{"name": f.name, "format": str(f), "word": f.q.word,
                       "frac": None if f.normalised else f.q.frac,
                       "normalised": f.normalised, "max_abs": f.max_abs,
                       "headroom_bits": None if f.headroom is None or f.normalised
                       else round(f.headroom, 3)}
                      for f in tables.var_formats],
    }


def _sections(tables: NetworkTables, image: bytes, h: Header) -> list[dict]:
    ar = make_arith(tables.number_format)
    out = []
    for s, entry in zip(SECTIONS, read_directory(image, h.n_sections)):
        words = tables.words[s.name]
        out.append({"name": s.name, "kind": _KIND[s.kind], "items": entry[5],
                    "shape": list(_shape(tables, s.name)), "words": int(words.size),
                    "offset": entry[3], "first": _first(tables, s, ar)})
    return out


_KIND = {VALUE: "value", INT: "int32", BITS: "bits", STRINGS: "strings"}


def _shape(tables: NetworkTables, name: str) -> tuple:
    net = tables.network
    arrays = {"sel_index": tables.selection.indices, "input_offset": tables.scaling.offset,
              "input_scale": tables.scaling.scale, "mf_input": net.mf_input,
              "mf_centre": net.mf_centre, "mf_width": net.mf_width,
              "mf_inv_width": net.mf_width, "rule_mf": net.rule_mf,
              "a0": net.consequent[:, :, 0], "term_mask": net.term_mask,
              "terms": net.consequent[:, :, 1:][net.term_mask],
              "lt": net.lt if net.lt is not None else np.zeros(0),
              "feature_names": tables.selection.names, "labels": net.labels,
              "var_names": np.zeros(len(tables.var_formats)),
              "var_formats": np.zeros((len(tables.var_formats), VAR_FORMAT_WORDS))}
    return np.shape(arrays[name])


def _first(tables: NetworkTables, s, ar) -> list:
    if s.kind == STRINGS:
        names = {"feature_names": tables.selection.names, "labels": tables.network.labels,
                 "var_names": [f.name for f in tables.var_formats]}[s.name]
        return list(names[:_SHOWN])
    if s.kind == BITS:
        return [bool(b) for b in tables.network.term_mask.ravel()[:_SHOWN]]
    words = tables.words[s.name]
    if s.kind == INT:
        return [int(v) for v in words.view("<i4")[:_SHOWN]]
    values = ar.decode(tables.target_words(s.name))
    return [float(v) for v in np.ravel(values)[:_SHOWN]]


def _text(path: Path, r: dict) -> str:
    c, n = r["config"], r["counts"]
    crc = r["crc32"]
    lines = [
        f"{path}: network tables, ABI version {r['abi_version']}, {r['image_bytes']} bytes, "
        f"{r['words_total']} section words",
        f"  number format  {r['number_format']}",
        f"  crc32          {crc['stored']} (zlib CRC-32, field zeroed): "
        f"{'ok' if crc['ok'] else 'MISMATCH, computed ' + crc['computed']}",
        f"  model          {c['model']}" + (f", forcing {c['forcing']}"
                                            + (" with lags f(k-1)" if c["forcing_lags"] else "")
                                            if c["model"] == "dt" else ""),
        f"  sampling       {c['fs']:g} Hz, window {c['window']} samples, alarm after "
        f"{c['alarm_latch']} fault windows",
        f"  SVF            order {c['svf_order']}, cutoff {c['svf_cutoff']:.6g} rad/s, "
        f"{c['svf_method']}",
        f"  RLS            form {c['rls_form']}, lambda {c['lam']:.9g}, P(0) {c['p0']:.6g}, "
        f"trace bound {c['trace_max'] or 'none'}, omega_ref {c['omega_ref']:.6g} rad/s, "
        f"speed unit {c['speed_unit']:.6g} rad/s",
        f"  order tracking {_orders_text(c)}",
        f"  signal         {_SIGNAL_TEXT if c['signal'] else 'off'}",
        f"  counts         {n['features']} features, {n['inputs']} inputs, "
        f"{n['membership_functions']} membership functions, {n['rules']} rules, "
        f"{n['outputs']} outputs, linear transform {'yes' if n['linear_transform'] else 'no'}",
        "  selected inputs " + ("asinh((x - offset) * scale):" if r["input_asinh"]
                                else "(x - offset) * scale:"),
        *(f"    [{s['index']:3d}] {s['name']:<24} offset {s['offset']:<12.6g} scale "
          f"{s['scale']:.6g}" for s in r["selection"]),
        f"  labels         {', '.join(r['labels'])}",
        "  sections:",
        *(f"    {s['name']:<14} {s['kind']:<7} shape {str(tuple(s['shape'])):<12} "
          f"{s['words']:6d} words at byte {s['offset']:<6d} {_fmt(s['first'], s['items'])}"
          for s in r["sections"]),
    ]
    if r["variables"]:
        lines.append(f"  variables      {len(r['variables'])} per-variable formats (max |x|: the "
                     "float64 firmware at training; headroom: bits above it):")
        width = max(len(v["name"]) for v in r["variables"])
        lines += [f"    {v['name']:<{width}}  {v['format']:<28} max |x| {v['max_abs']:<10.4g} "
                  "headroom "
                  f"{'-' if v['headroom_bits'] is None else format(v['headroom_bits'], '.1f')}"
                  + ("  (normalised: one Q format of the word cannot hold it)"
                     if v["normalised"] else "")
                  for v in r["variables"]]
    return "\n".join(lines)


def _fmt(first: list, items: int) -> str:
    shown = ", ".join(f"{v:.6g}" if isinstance(v, float) else str(v) for v in first)
    return f"[{shown}{', ...' if items > len(first) else ''}]"

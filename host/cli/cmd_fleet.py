"""``rotorfdi fleet``: a tables image against an archive of recordings, on Dask.

    rotorfdi fleet --tables T ARCHIVE... [--baseline-tables T0] [--workers N | --scheduler ADDR]
                   --out DIR [--resume] [--chunk-s S] [--json] [run's card options]

Every recording (ARCHIVE: files, or folders of *.csv) goes through the firmware model as one
Dask task (host.fleet.replay): read and streamed in chunks of ``--chunk-s`` seconds, so a worker
holds one chunk of one recording.  The tasks run on a ``dask.distributed.LocalCluster`` of
``--workers`` processes (default 2), or on the scheduler at ``--scheduler`` (``dask scheduler``
and ``dask worker ADDR`` on the machines; the archive and DIR on a filesystem they all share).

DIR gets, per recording, ``logs/NAME.jsonl`` (the same lines as ``rotorfdi run --out``, written
to ``.part`` and renamed when whole) and ``results/NAME.json`` (its summary row, written as the
task comes back), then ``summary.csv`` and ``summary.json``: per recording its verdict (majority
class, share of the decided windows), alarms, first alarm time, worst sample period (cycles),
overruns, events, degraded-input flags (``rotorfdi run``'s ``input_flags``: clipped at
acquisition, keyphasor lost or never valid) -- or its error.  A failing recording does not
stop the others; the command exits 1 when any failed, naming how many.  ``--resume`` keeps the
rows of recordings already complete with the same tables and runs the rest.  With
``--baseline-tables`` every recording also runs against T0 (logs in ``baseline/``) and the
summary lists the recordings whose verdict changed.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import sys
import time
from collections import Counter
from pathlib import Path

from host.cli.cmd_run import add_target_options, option_error
from host.replay import flag_line

__all__ = ["add_parser", "run", "CSV_COLUMNS"]

CSV_COLUMNS = ("recording", "status", "verdict", "share", "windows", "undecided", "alarms",
               "first_alarm_s", "worst_cycles", "budget_cycles", "overruns", "events",
               "input_flags", "baseline_verdict", "changed", "error")
"""summary.csv's columns (events as ``name=count`` joined by ``;``, the non-zero ones; the
degraded-input flags as ``flag=count`` joined by ``;``, rotorfdi run's ``input_flags``)."""


def add_parser(sub) -> None:
    """Add the ``fleet`` subcommand to the ``rotorfdi`` subparsers."""
    p = sub.add_parser("fleet", help="replay an archive of recordings on Dask",
                       description=__doc__)
    p.add_argument("archives", nargs="+", type=Path, metavar="ARCHIVE")
    p.add_argument("--tables", required=True, type=Path, metavar="T")
    p.add_argument("--baseline-tables", type=Path, metavar="T0",
                   help="also run these tables; list the recordings whose verdict changed")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=2, metavar="N",
                       help="local worker processes (default 2)")
    where.add_argument("--scheduler", metavar="ADDR",
                       help="an existing Dask scheduler, e.g. tcp://host:8786")
    p.add_argument("--out", required=True, type=Path, metavar="DIR")
    p.add_argument("--resume", action="store_true",
                   help="skip recordings already complete in DIR (same tables)")
    p.add_argument("--chunk-s", type=float, default=300.0, metavar="S",
                   help="seconds of signal per chunk a worker holds (default 300)")
    p.add_argument("--json", action="store_true", help="print summary.json on stdout")
    add_target_options(p)
    p.set_defaults(run=run)


def run(args) -> int:
    """Check the options and tables, replay every recording, write the summary."""
    wrong = option_error(args) or (
        "--workers must be at least 1" if args.workers < 1 else None) or (
        "--chunk-s must be > 0" if not args.chunk_s > 0 else None)
    if wrong:
        print(f"rotorfdi fleet: error: {wrong}", file=sys.stderr)
        return 2
    from host.cli.cmd_run import target_config
    from host.cli.inputs import recording_paths

    images = {"": _tables(args.tables)}
    if args.baseline_tables is not None:
        images["baseline"] = _tables(args.baseline_tables)
    if any(isinstance(i, str) for i in images.values()):
        print(f"rotorfdi fleet: error: {next(i for i in images.values() if isinstance(i, str))}",
              file=sys.stderr)
        return 1
    paths = [str(p) for p in recording_paths(args.archives)]
    start = time.perf_counter()
    rows = _replay_all(args, paths, images, target_config(args))
    out = _summary(args, paths, rows, images, time.perf_counter() - start)
    _write(args.out, out)
    if args.json:
        print(json.dumps(out))
    else:
        _print_text(out, args.out)
    failed = out["failed"]
    if failed:
        print(f"rotorfdi fleet: error: {len(failed)} of {len(paths)} recordings failed "
              f"(listed in {args.out / 'summary.csv'})", file=sys.stderr)
        return 1
    return 0


def _tables(path: Path):
    """(the image's bytes, its design sample rate), or the one-line reason it is refused."""
    from firmware_model.program import boot
    image = path.read_bytes()
    status = boot(image, path=str(path))
    return (image, status.tables.config.fs) if status.loaded else status.reason


def _replay_all(args, paths, images, config) -> dict:
    """{(which, recording): row}: resumed rows, then each task's row as it comes back."""
    from host.atomic_write import write_atomic
    from host.cli.progress import progress
    from host.fleet import Job, digest, log_names

    jobs, rows = {}, {}
    for which, (image, fs) in images.items():
        chunk = max(1, int(round(args.chunk_s * fs)))
        logs = args.out / (which or "logs")
        results = args.out / "results" / which
        logs.mkdir(parents=True, exist_ok=True)
        results.mkdir(parents=True, exist_ok=True)
        for path, name in zip(paths, log_names(paths)):
            done = _complete(results / (name[:-len(".jsonl")] + ".json"), logs / name,
                             digest(image)) if args.resume else None
            if done is not None:
                rows[which, path] = done
            else:
                jobs[which, path] = (Job(path, str(logs / name), image, config, chunk),
                                     results / (name[:-len(".jsonl")] + ".json"))
    if not jobs:
        return rows
    from distributed import as_completed
    with _client(args) as client, progress(total=len(jobs), desc="fleet", unit="rec") as bar:
        from host.fleet import replay
        futures = {client.submit(replay, job, pure=False): key
                   for key, (job, _) in jobs.items()}
        for future in as_completed(futures):
            key = futures[future]
            try:
                row = future.result()
            except Exception as exc:                # noqa: BLE001 -- a lost worker, reported
                row = {"recording": key[1], "status": "error",
                       "error": f"task failed: {type(exc).__name__}: {exc}"}
            write_atomic(jobs[key][1], json.dumps(row).encode("utf-8"))
            rows[key] = row
            bar.update(1)
    return rows


def _complete(result: Path, log: Path, tables: str) -> dict | None:
    """The row of a recording already replayed whole with these tables, else None."""
    try:
        row = json.loads(result.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    ok = isinstance(row, dict) and row.get("status") == "ok" and row.get("tables") == tables
    return row if ok and log.is_file() else None


@contextlib.contextmanager
def _client(args):
    """A Dask client: on the scheduler given, or on a LocalCluster closed with it."""
    import logging

    from distributed import Client, LocalCluster
    if args.scheduler:
        with Client(args.scheduler) as client:
            yield client
        return
    with LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True,
                      dashboard_address=None, silence_logs=logging.ERROR) as cluster, \
            Client(cluster) as client:
        yield client


def _summary(args, paths, rows, images, wall) -> dict:
    """summary.json: the rows in the archive's order, failures, verdict changes, totals."""
    from host.fleet import digest

    recs = []
    for path in paths:
        row = dict(rows["", path])
        if "baseline" in images:
            base = rows["baseline", path]
            row["baseline_verdict"] = base.get("verdict")
            row["changed"] = (row["status"] == base["status"] == "ok"
                              and row["verdict"] != base["verdict"])
            if base["status"] != "ok":
                row["baseline_error"] = base["error"]
        recs.append(row)
    ok = [r for r in recs if r["status"] == "ok"]
    signal_s = sum(r["seconds"] for r in ok)
    return {"tables": str(args.tables), "tables_digest": digest(images[""][0]),
            "baseline_tables": None if args.baseline_tables is None else str(args.baseline_tables),
            "recordings": recs,
            "failed": [{"recording": r["recording"], "error": r["error"]}
                       for r in recs if r["status"] != "ok"],
            "changed": [{"recording": r["recording"], "verdict": r["verdict"],
                         "baseline_verdict": r["baseline_verdict"]}
                        for r in recs if r.get("changed")],
            "totals": {"recordings": len(recs), "ok": len(ok), "failed": len(recs) - len(ok),
                       "signal_s": signal_s, "wall_s": round(wall, 3),
                       "alarming": sum(1 for r in ok if r["alarms"]),
                       "flagged": sum(1 for r in ok if r.get("input_flags"))}}


def _write(folder: Path, out: dict) -> None:
    """summary.json and summary.csv, each written whole."""
    from host.atomic_write import write_atomic

    write_atomic(folder / "summary.json", (json.dumps(out, indent=1) + "\n").encode("utf-8"))
    text = io.StringIO()
    w = csv.writer(text, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for r in out["recordings"]:
        flags = Counter(f["flag"] for f in r.get("input_flags", ()))
        cells = dict(r, events=";".join(f"{k}={v}" for k, v in sorted(r.get("events", {}).items())
                                        if v),
                     input_flags=";".join(f"{k}={v}" for k, v in sorted(flags.items())))
        w.writerow(["" if cells.get(c) is None else cells[c] for c in CSV_COLUMNS])
    write_atomic(folder / "summary.csv", text.getvalue().encode("utf-8"))


def _print_text(out: dict, folder: Path) -> None:
    t = out["totals"]
    print(f"{t['recordings']} recordings: {t['ok']} replayed, {t['failed']} failed, "
          f"{t['alarming']} alarming, {t['flagged']} with degraded inputs; {t['signal_s']:.1f} s "
          f"of signal in {t['wall_s']:.1f} s "
          f"({t['signal_s'] / max(t['wall_s'], 1e-9):.1f} x real time)")
    for f in out["failed"]:
        print(f"FAILED {f['recording']}: {f['error']}")
    for r in out["recordings"]:
        for f in r.get("input_flags", ()):
            print(flag_line(f))
    for c in out["changed"]:
        print(f"CHANGED {c['recording']}: {c['baseline_verdict']} -> {c['verdict']}")
    print(f"summary: {folder / 'summary.csv'}, {folder / 'summary.json'}")

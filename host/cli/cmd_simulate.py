"""``rotorfdi simulate``: write simulated rig recordings (one condition, or the protocol set).

    rotorfdi simulate --rig rotor-kit|fan --condition NAME --seconds S --seed N --out FILE.csv
    rotorfdi simulate --rig R --all-conditions --restarts N --seconds S --seed N --out DIR

``--all-conditions`` writes ``<rig>_<condition>_r<k>.csv`` for every condition of the rig and
restarts k = 0..N (0 is the training run, 1..N the recall runs, as in the paper's protocol).
Written paths go to stdout, one per line; progress goes to stderr.

``--variation paper`` (default) restarts the same machine: severity, speed and stiffness vary
by a few percent.  ``--variation plant`` varies as machines of one design do: severity
U(0.5, 1) per file; residual unbalance +-30 % at a random phase, speed +-2 %, support
stiffness +-5 %, damping +-10 % per restart; per seed (one installation) probe sensitivity
+-3 % and a DC gap of 200-1000 um per probe in the recorded signal.  ``--physics ross``
simulates a ROSS finite-element rotor instead of the Jeffcott rotor (the ``ross`` extra;
constant speed only).
"""

from __future__ import annotations

import sys
from pathlib import Path

from host.cli.progress import progress
from host.conditions import not_one_of
from host.recording import write_recording
from host.sim import CONDITIONS, PHYSICS, PROFILES, RIGS, VARIATIONS, get_rig

__all__ = ["add_parser", "run"]

MODE_OPTIONS = {"--condition": {"restart": 0, "severity": 1.0, "profile": "constant"},
                "--all-conditions": {"restarts": 5}}
"""The options only one mode uses, with their defaults: the other mode refuses them."""


def add_parser(sub) -> None:
    """Add the ``simulate`` subcommand to the ``rotorfdi`` subparsers."""
    p = sub.add_parser("simulate", help="simulate rig recordings (CSV)", description=__doc__)
    p.add_argument("--rig", required=True, choices=sorted(RIGS))
    what = p.add_mutually_exclusive_group(required=True)
    what.add_argument("--condition", metavar="NAME",
                      help=f"one condition, one file ({', '.join(CONDITIONS)})")
    what.add_argument("--all-conditions", action="store_true",
                      help="every condition of the rig and restarts 0..N, into DIR")
    p.add_argument("--restarts", type=int, metavar="N",
                   help="recall restarts after the training run (default 5)")
    p.add_argument("--seconds", type=float, default=12.0, metavar="S",
                   help="recorded seconds per file (default 12, as the paper)")
    p.add_argument("--seed", type=int, default=0, metavar="N")
    p.add_argument("--restart", type=int, metavar="K",
                   help="restart index of a single file (default 0)")
    p.add_argument("--severity", type=float,
                   help="fault severity, 0 = healthy, 1 = nominal (single file)")
    p.add_argument("--rate", type=float, default=200.0, metavar="HZ",
                   help="acquisition rate (default 200 Hz)")
    p.add_argument("--profile", choices=PROFILES,
                   help="speed profile of a single file (default constant)")
    p.add_argument("--variation", choices=VARIATIONS, default="paper",
                   help="paper: the same machine restarted (default); plant: machines and "
                        "installations of one design")
    p.add_argument("--physics", choices=PHYSICS, default="jeffcott",
                   help="jeffcott: the Jeffcott rotor (default); ross: a ROSS finite-element "
                        "rotor (the ross extra)")
    p.add_argument("--out", required=True, type=Path, metavar="FILE_OR_DIR")
    p.set_defaults(run=run)


def run(args) -> int:
    """Simulate and write; 2 on an unusable combination of options, else 0."""
    from host.sim import SpeedProfile, simulate, simulate_protocol  # numba, scipy: here
    rig = get_rig(args.rig)
    mode, other = ("--all-conditions", "--condition") if args.all_conditions else \
        ("--condition", "--all-conditions")
    for name in MODE_OPTIONS[other]:
        if getattr(args, name) is not None:
            return _usage(f"--{name} is not used with {mode} (only with {other})")
    for name, default in MODE_OPTIONS[mode].items():
        if getattr(args, name) is None:
            setattr(args, name, default)
    if args.seconds <= 0 or args.rate <= 0 or (args.all_conditions and args.restarts < 0):
        return _usage("--seconds, --rate must be positive and --restarts >= 0")
    if args.all_conditions:
        bar = lambda runs: progress(runs, desc=f"simulate {rig.name}", unit="file")
        paths = simulate_protocol(rig, args.out, restarts=args.restarts,
                                  seconds=args.seconds, seed=args.seed, fs=args.rate,
                                  progress=bar, variation=args.variation,
                                  physics=args.physics)
    else:
        if args.condition not in rig.conditions:
            return _usage("--condition " + not_one_of(args.condition, rig.conditions,
                                                      f"a condition of rig {rig.name}"))
        rec = simulate(rig, args.condition, seconds=args.seconds, seed=args.seed,
                       restart=args.restart, severity=args.severity, fs=args.rate,
                       profile=SpeedProfile(kind=args.profile), variation=args.variation,
                       physics=args.physics)
        paths = [write_recording(rec, args.out)]
    for path in paths:
        print(path)
    return 0


def _usage(message: str) -> int:
    print(f"rotorfdi simulate: error: {message}", file=sys.stderr)
    return 2

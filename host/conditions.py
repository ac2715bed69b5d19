"""Condition labels: the known conditions and the one check `import`, `simulate` and `train` apply.

The known conditions are the simulator's and the paper protocol's (host.sim.rigs.CONDITIONS),
then the classes of the public data sets the importers read (:data:`DATASET_CONDITIONS`: CWRU's
bearing faults, MaFaulDa's folders), so ``import cwru`` / ``import mafaulda`` label a recording
with its data set's own class and ``train`` / ``evaluate`` take it without ``--new-condition``.
A label is checked as written: 'Normal' or 'imbalanse' is refused with the nearest known name
suggested (difflib), never normalised silently.  A class of your own is accepted only when named
with ``--new-condition NAME``; it must be lowercase letters, digits and hyphens like the known
ones (docs/user-guide.md "Condition labels").
"""

from __future__ import annotations

import difflib
import re

__all__ = ["DATASET_CONDITIONS", "known_conditions", "not_one_of", "check_new", "check_condition"]

_NAME = re.compile(r"[a-z][a-z0-9-]*\Z")


DATASET_CONDITIONS = {
    "inner-race": "rolling-bearing inner-race defect (CWRU; MaFaulDa has none)",
    "ball": "rolling-bearing ball (rolling-element) defect (CWRU, MaFaulDa)",
    "outer-race": "rolling-bearing outer-race defect (CWRU, MaFaulDa)",
    "cage": "rolling-bearing cage defect (MaFaulDa)",
    "horizontal-misalignment": "shaft misaligned horizontally (MaFaulDa)",
    "vertical-misalignment": "shaft misaligned vertically (MaFaulDa)",
}
"""The data sets' own classes beside the simulator's, name -> what it is; ``normal`` and
``imbalance`` are the simulator's names already (docs/user-guide.md "Condition labels")."""


def known_conditions() -> tuple[str, ...]:
    """The simulator's conditions in its order (host.sim.rigs, imported on first use), then
    :data:`DATASET_CONDITIONS`."""
    from host.sim.rigs import CONDITIONS
    return CONDITIONS + tuple(DATASET_CONDITIONS)


def not_one_of(name, choices, what: str) -> str:
    """"'name' is not WHAT: did you mean 'x'? (choose from a, b)" in plain strings; the
    suggestion is difflib's closest (similarity >= 0.65: 'bearing' finds 'faulty-bearing',
    'disturbance' does not find 'imbalance', at 0.60)."""
    name, choices = str(name), [str(c) for c in choices]
    near = difflib.get_close_matches(name.lower(), choices, n=1, cutoff=0.65)
    hint = f": did you mean '{near[0]}'?" if near else ""
    return f"'{name}' is not {what}{hint} (choose from {', '.join(choices)})"


def check_new(new) -> list[str]:
    """The ``--new-condition`` names as plain strings; ValueError for a badly formed name or
    one that is already a known condition."""
    new = [str(n) for n in new]
    for n in new:
        if not _NAME.match(n):
            raise ValueError(f"--new-condition '{n}': use lowercase letters, digits and "
                             "hyphens, starting with a letter (like 'faulty-bearing')")
        if n in known_conditions():
            raise ValueError(f"--new-condition '{n}' is a known condition: drop "
                             "--new-condition")
    return new


def check_condition(name, *, new=()) -> str:
    """``name`` as a plain string if it is a known condition or listed in ``new`` (the user's
    ``--new-condition`` names, :func:`check_new`); ValueError with a near-miss suggestion
    otherwise."""
    name, new = str(name), check_new(new)
    if name in known_conditions() or name in new:
        return name
    text = "condition " + not_one_of(name, known_conditions(), "a known condition")
    if name.lower() in known_conditions() or not _NAME.match(name):
        raise ValueError(text + "; labels are lowercase letters, digits and hyphens")
    raise ValueError(text + f"; a class of your own needs --new-condition {name}")

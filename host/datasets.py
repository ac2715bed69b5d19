"""The public data sets' own classes, as condition names (host.conditions.DATASET_CONDITIONS).

* CWRU (Case Western Reserve University Bearing Data Center), the 12 kHz drive-end set: every
  file is numbered, and the number says the class, the fault's diameter and the motor load
  (:data:`CWRU_12K_DRIVE_END`, the Data Center's published numbering; the number is read from
  the file's variable names, ``X105_DE_time`` -> 105).  The 48 kHz and fan-end sets number
  their files otherwise: those need ``import --condition``.
* MaFaulDa (Machinery Fault Database): the class is the folder, ``normal/``, ``imbalance/6g/``,
  ``horizontal-misalignment/0.5mm/``, ``vertical-misalignment/...``, and for the bearing faults
  the bearing (``underhang/``, ``overhang/``) then the fault (``ball_fault/``, ``cage_fault/``,
  ``outer_race/``).
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

__all__ = ["CwruFile", "CWRU_12K_DRIVE_END", "CWRU_LOAD_RPM", "cwru_file", "mafaulda_class"]


class CwruFile(NamedTuple):
    """What one CWRU file holds."""

    condition: str
    diameter_in: float          # fault diameter, inches (0 for normal)
    load_hp: int                # motor load
    position: str = ""          # outer-race defect relative to the load zone


_SERIES = (   # condition, diameter (in), outer-race position, file numbers at 0, 1, 2, 3 hp
    ("normal", 0.0, "", (97, 98, 99, 100)),
    ("inner-race", 0.007, "", (105, 106, 107, 108)),
    ("ball", 0.007, "", (118, 119, 120, 121)),
    ("outer-race", 0.007, "centred @6:00", (130, 131, 132, 133)),
    ("outer-race", 0.007, "orthogonal @3:00", (144, 145, 146, 147)),
    ("outer-race", 0.007, "opposite @12:00", (156, 158, 159, 160)),
    ("inner-race", 0.014, "", (169, 170, 171, 172)),
    ("ball", 0.014, "", (185, 186, 187, 188)),
    ("outer-race", 0.014, "centred @6:00", (197, 198, 199, 200)),
    ("inner-race", 0.021, "", (209, 210, 211, 212)),
    ("ball", 0.021, "", (222, 223, 224, 225)),
    ("outer-race", 0.021, "centred @6:00", (234, 235, 236, 237)),
    ("outer-race", 0.021, "orthogonal @3:00", (246, 247, 248, 249)),
    ("outer-race", 0.021, "opposite @12:00", (258, 259, 260, 261)),
    ("inner-race", 0.028, "", (3001, 3002, 3003, 3004)),
    ("ball", 0.028, "", (3005, 3006, 3007, 3008)),
)

CWRU_12K_DRIVE_END = {number: CwruFile(cond, diameter, load, position)
                      for cond, diameter, position, numbers in _SERIES
                      for load, number in enumerate(numbers)}
"""File number -> :class:`CwruFile`: the normal baseline and the 12 kHz drive-end faults."""

CWRU_LOAD_RPM = {0: 1797, 1: 1772, 2: 1750, 3: 1730}
"""The Data Center's nominal motor speed at each load (hp)."""


def cwru_file(number: int) -> CwruFile | None:
    """What CWRU file ``number`` holds, or None outside the 12 kHz drive-end numbering."""
    return CWRU_12K_DRIVE_END.get(int(number))


_MAFAULDA_FOLDERS = {"normal": "normal", "imbalance": "imbalance",
                     "horizontal-misalignment": "horizontal-misalignment",
                     "vertical-misalignment": "vertical-misalignment"}
_MAFAULDA_BEARING = {"ball_fault": "ball", "cage_fault": "cage", "outer_race": "outer-race"}


def mafaulda_class(path: str | Path) -> tuple[str, str] | None:
    """(condition, bearing: 'underhang', 'overhang' or '') of a MaFaulDa file from its folders,
    the nearest class folder first; None when no folder names a class."""
    folders = [p.name for p in Path(path).parents]
    for i, name in enumerate(folders):
        if name in _MAFAULDA_FOLDERS:
            return _MAFAULDA_FOLDERS[name], ""
        if name in _MAFAULDA_BEARING and i + 1 < len(folders) \
                and folders[i + 1] in ("underhang", "overhang"):
            return _MAFAULDA_BEARING[name], folders[i + 1]
    return None

"""A personal motor per student: a seed from the student's id picks one motor of the class's pool.

The pool (:data:`POOL`) holds printed windings of the report's 4490 H and the
same motor's 024 B winding rewound for other voltages by the winding law
(:mod:`nutrunner_helpers.loading.windings`, turns in proportion to the
voltage, so the no-load speed stays).  It holds only motors for which every
worked solution of the workbook passes and every named wrong answer is named
(``tests/test_grading.py`` checks this for each); the 3564 K and the 4490 H
048 B are left out: the fixed gains and gear set of exercises 03, 05 and 07 do
not fit the 3564 K, and on the 048 B the degrees answer of exercise 08 is
named by its unit slip, not as ``degrees``.

The seed is the SHA-256 of the id (never Python's salted ``hash``), so a
student keeps the same motor on every machine and every run.
"""
from __future__ import annotations

import csv
import hashlib
from pathlib import Path

import yaml

from ..loading.parameters import TREE_DATA_DIR
from ..loading.windings import rewound_sheet

__all__ = ["POOL", "REWOUND_SERIES", "REWOUND", "motor_for", "read_roster", "write_class_data"]

#: The series (file ``motors/4490HR.yaml`` of a class's data folder) of the rewound motors.
REWOUND_SERIES = "4490HR"
#: Rewound windings: name -> (base sheet, base winding, nominal voltage [V]); turns ratio = voltage / base voltage.
REWOUND = {"018R": ("4490H", "024B", 18.0), "042R": ("4490H", "024B", 42.0)}
#: The class's motors, in the order the seed indexes them.
POOL = ("4490H-024B", "4490H-036B", f"{REWOUND_SERIES}-018R", f"{REWOUND_SERIES}-042R")


def motor_for(student: str, pool: tuple = POOL) -> str:
    """The motor of ``student`` (an id of the roster): ``pool[sha256(id) mod len(pool)]``.

    Parameters
    ----------
    student : str
        The student's id; leading and trailing spaces are ignored.
    pool : tuple of str
        The motors to choose from.
    """
    sid = str(student).strip()
    if not sid:
        raise ValueError("motor_for: an empty student id")
    digest = hashlib.sha256(sid.encode("utf-8")).digest()
    return pool[int.from_bytes(digest[:8], "big") % len(pool)]


def read_roster(path: Path | str) -> list[str]:
    """The student ids of a roster CSV, in file order.

    Parameters
    ----------
    path : path
        A CSV with a header row holding a column ``student``.
    """
    path = Path(path)
    with path.open(newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    if not rows or "student" not in rows[0]:
        raise ValueError(f"{path}: a roster needs a header row with a column 'student'")
    ids = [r["student"].strip() for r in rows]
    bad = [i for i, s in enumerate(ids) if not s or "/" in s or s.startswith(".")]
    if bad:
        raise ValueError(f"{path}: row {bad[0] + 2}: {ids[bad[0]]!r} is not a usable student id")
    if len(set(ids)) != len(ids):
        raise ValueError(f"{path}: a student id is listed twice")
    return ids


def write_class_data(dst: Path | str, source: Path | str = TREE_DATA_DIR) -> Path:
    """Copy a data folder and add the rewound motors' datasheet (``motors/4490HR.yaml``); return ``dst``.

    Parameters
    ----------
    dst : path
        The new data folder; it must not exist.
    source : path
        The data folder copied (default: the working tree's ``data/``).
    """
    import shutil

    dst = Path(dst)
    shutil.copytree(source, dst)
    base = {}
    sheet = None
    for name, (series, winding, volts) in REWOUND.items():
        if series not in base:
            base[series] = yaml.safe_load((Path(source) / "motors" / f"{series}.yaml").read_text(encoding="utf-8"))
        printed = base[series]["rows"]["nominal_voltage"]["values"][winding]
        one = rewound_sheet(base[series], winding, volts / printed, name, REWOUND_SERIES)
        if sheet is None:
            sheet = one
            sheet["source"] = f"{series} {winding} rewound by the winding law for other voltages (not printed)"
        else:
            sheet["variants"].append(name)
            for key, row in one["rows"].items():
                sheet["rows"].setdefault(key, {k: v for k, v in row.items() if k != "values"} | {"values": {}})
                sheet["rows"][key]["values"].update(row["values"])
    (dst / "motors" / f"{REWOUND_SERIES}.yaml").write_text(
        yaml.safe_dump(sheet, allow_unicode=True, sort_keys=False, width=200), encoding="utf-8")
    return dst

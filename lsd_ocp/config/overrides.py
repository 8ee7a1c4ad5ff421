"""Dotted key paths into config data: ``differential.ramp_angle_drive_deg``.

The key paths of sweep files (``parameters:``, ``set:``) and of ``Car.with_values``: dotted
names into the (unvalidated) data of a config file, integer segments indexing lists
(``drivetrain.gearbox.ratios.5``).  The data is validated with its schema afterwards, so an
unknown key or a bad value is reported as in a file.
"""

from __future__ import annotations

import copy
from typing import Any

__all__ = ["set_path"]


def set_path(data: dict[str, Any], key_path: str, value: Any) -> None:
    """Set ``key_path`` (dotted; integer segments index lists) in ``data`` in place.

    Missing mappings on the way are created (so a section left at its defaults can be
    varied); raises ``ValueError`` where the path runs into a value that is not a section.
    """
    parts = key_path.split(".")
    cur: Any = data
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        where = ".".join(parts[:i]) or "(top level)"
        if isinstance(cur, dict):
            if last:
                cur[part] = copy.deepcopy(value)
                return
            if part not in cur or cur[part] is None:
                cur[part] = {}
            cur = cur[part]
        elif isinstance(cur, list):
            if not part.lstrip("-").isdigit():
                raise ValueError(f"{where} is a list; index it with a number, not {part!r}")
            k = int(part)
            if not -len(cur) <= k < len(cur):
                raise ValueError(f"index {k} is out of range for {where} ({len(cur)} items)")
            if last:
                cur[k] = copy.deepcopy(value)
                return
            cur = cur[k]
        else:
            raise ValueError(f"{where} is a value ({cur!r}), not a section with keys")

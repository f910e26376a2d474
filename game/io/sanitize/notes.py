"""The warnings sanitising adds to ``Model.warnings``, and how joints are named in them.

A warning names at most :data:`NAMES_SHOWN` joints, then "and N more"; a
joint whose name is not unique also gets its index (``'arm' #7``).  A
warning already in the list is not added again (so sanitising twice adds
nothing).
"""
from __future__ import annotations

from collections import Counter

import numpy as np

NAMES_SHOWN = 6            # joints named per warning before "and N more"


class Notes:
    """Appends warnings to a model's list, skipping ones already there."""

    def __init__(self, warnings: list[str]):
        self.warnings = warnings
        self.seen = set(warnings)

    def add(self, text: str) -> None:
        if text not in self.seen:
            self.seen.add(text)
            self.warnings.append(text)


def plural(n: int, word: str) -> str:
    return f"{n} {word}" if n == 1 else f"{n} {word}s"


class JointNames:
    """Joint labels for warnings: ``'name'``, with `` #index`` where the name is not unique."""

    def __init__(self, names, noun: str = "joint"):
        self.names = list(names)
        self.noun = noun                 # what the names are of, in warnings
        counts = Counter(self.names)
        self.repeats = [(name, n) for name, n in counts.items() if n > 1]   # first-seen order
        self.repeated = {name for name, _ in self.repeats}

    def __len__(self) -> int:
        return len(self.names)

    def label(self, j: int) -> str:
        j = int(j)
        if not 0 <= j < len(self.names):
            return f"#{j}"
        name = self.names[j]
        return f"'{name}' #{j}" if name in self.repeated else f"'{name}'"


def joint_list(names: JointNames, joints, counts=None) -> str:
    """``joint 'a' (2)`` / ``joints 'a' (2), 'b' (1) and 3 more`` (in the order given)."""
    joints = np.asarray(joints)
    shown = []
    for k, j in enumerate(joints[:NAMES_SHOWN]):
        label = names.label(j)
        shown.append(label if counts is None else f"{label} ({int(counts[k])})")
    text = ", ".join(shown)
    if len(joints) > NAMES_SHOWN:
        text += f" and {len(joints) - NAMES_SHOWN} more"
    return (f"{names.noun} " if len(joints) == 1 else f"{names.noun}s ") + text


def key_note(notes: Notes, where: str, names: JointNames, joints: np.ndarray,
             tracks_of_keys: np.ndarray, what: str, tail: str = "") -> None:
    """One warning for keys of several tracks: the total, then the joints with their counts.

    ``tracks_of_keys`` holds the track of each key concerned; ``what`` is
    the text with ``{n}`` for "N keys".
    """
    per_track = np.bincount(tracks_of_keys, minlength=len(joints))
    found = np.flatnonzero(per_track)
    per_track = per_track[found]
    text = what.format(n=plural(int(per_track.sum()), "key"))
    notes.add(f"{where}: {text} on {joint_list(names, joints[found], per_track)}{tail}")

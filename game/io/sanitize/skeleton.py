"""Sanitising the skeleton: its layout checked, its rest transforms repaired.

Raise ``ModelError``: ``names``, ``parents`` and every per-joint array must
have one entry per joint with the documented shape, ``parents`` must be
integers and ``parents[i]`` must lie in ``[-1, i)`` (parents come first: the
hierarchy pass is one forward sweep).

Repair, with a warning: duplicate joint names are kept (one warning lists
them).  Rest translation with NaN/inf -> zero.  Rest rotation (w, x, y, z)
with NaN/inf or a norm below ``ZERO_QUAT`` -> identity; other rest rotations
are normalised (warning only when the norm was off by more than
``UNIT_WARN``).  Rest scale NaN/inf or 0 -> 1 (a negative rest scale is a
mirror and is kept).  A joint whose rest VQS was replaced, or whose
``rest_matrix`` has NaN/inf, gets ``rest_matrix`` rebuilt from its (repaired)
VQS and ``rest_nonuniform = False``.  ``root_base`` with NaN/inf -> identity.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from game.core import vqs
from game.core.errors import ModelError
from game.core.model import Skeleton
from game.io.sanitize.notes import NAMES_SHOWN, JointNames, Notes, joint_list
from game.io.sanitize.numeric import UNIT_EXACT, UNIT_WARN, ZERO_QUAT, unit


def check_skeleton(source: str, skeleton: Skeleton) -> bool:
    """Raise unless the skeleton's arrays fit together and are parent-first.
    ``parents`` of another integer type become int32 (True: changed)."""
    count = len(skeleton.names)
    shapes = {"parents": (count,), "rest_translation": (count, 3), "rest_rotation": (count, 4),
              "rest_scale": (count,), "rest_matrix": (count, 4, 4), "root_base": (count, 4, 4),
              "hidden": (count,), "end_site": (count,), "rest_nonuniform": (count,)}
    for attr, shape in shapes.items():
        got = np.shape(getattr(skeleton, attr))
        if got != shape:
            raise ModelError(source, f"skeleton {attr} has shape {got}, expected {shape} "
                                     f"({count} joints)")
    parents = np.asarray(skeleton.parents)
    if count and parents.dtype.kind not in "iu":
        raise ModelError(source, f"skeleton parents must be integers, not {parents.dtype}")
    _check_parent_first(source, skeleton, parents)
    if parents.dtype != np.int32:
        skeleton.parents = parents.astype(np.int32)
        return True
    return False


def _check_parent_first(source: str, skeleton: Skeleton, parents: np.ndarray) -> None:
    """Raise, naming the first wrong joint, unless ``parents[i]`` is in [-1, i)."""
    bad = np.flatnonzero((parents < -1) | (parents >= np.arange(len(parents))))
    if len(bad):
        j = int(bad[0])
        p = int(parents[j])
        why = ("is its own parent" if p == j else
               f"has parent #{p}, which comes after it" if p > j else
               f"has parent #{p}, which is not a joint")
        more = f" ({len(bad)} joints are wrong)" if len(bad) > 1 else ""
        raise ModelError(source, f"joint '{skeleton.names[j]}' (#{j}) {why}: joints must be "
                                 f"stored parent-first, parents[i] in [-1, i){more}")


def repair_rest(skeleton: Skeleton, names: JointNames, notes: Notes) -> bool:
    """Repair the rest transforms (see the module docstring); True if any array changed."""
    _note_duplicate_names(names, notes)
    if len(names) == 0:
        return False
    rest = _RestProblems.of(skeleton)
    _repair_translation(skeleton, rest, names, notes)
    _repair_rotation(skeleton, rest, names, notes)
    _repair_scale(skeleton, rest, names, notes)
    _rebuild_matrices(skeleton, rest, names, notes)
    _repair_root_base(skeleton, rest, names, notes)
    return bool(rest.replaced.any() or rest.off.any() or rest.bad_m.any() or rest.bad_b.any())


def _note_duplicate_names(names: JointNames, notes: Notes) -> None:
    repeats = names.repeats
    if repeats:
        listed = ", ".join(f"'{name}' ({n} joints)" for name, n in repeats[:NAMES_SHOWN])
        if len(repeats) > NAMES_SHOWN:
            listed += f" and {len(repeats) - NAMES_SHOWN} more"
        notes.add(f"duplicate joint names {listed}: kept; assimp binds channels and bones "
                  "to the first node of a name")


@dataclass
class _RestProblems:
    """The rest VQS as float64 (repaired in place by the steps below) and
    per-joint masks of what is wrong with it."""

    t: np.ndarray          # (J, 3)
    q: np.ndarray          # (J, 4) w, x, y, z
    s: np.ndarray          # (J,)
    norm: np.ndarray       # (J,) |q|
    bad_t: np.ndarray      # translation not finite
    bad_q: np.ndarray      # rotation not finite or zero-length
    off: np.ndarray        # rotation usable but not unit length
    bad_s: np.ndarray      # scale not finite or 0
    bad_m: np.ndarray      # rest_matrix not finite
    bad_b: np.ndarray      # root_base not finite

    @property
    def replaced(self) -> np.ndarray:
        """Joints whose rest VQS is replaced (not just normalised)."""
        return self.bad_t | self.bad_q | self.bad_s

    @classmethod
    def of(cls, skeleton: Skeleton) -> "_RestProblems":
        with np.errstate(all="ignore"):
            t = np.asarray(skeleton.rest_translation, dtype=np.float64)
            q = np.asarray(skeleton.rest_rotation, dtype=np.float64)
            s = np.asarray(skeleton.rest_scale, dtype=np.float64)
            squares = np.einsum("ji,ji->j", q, q)
            bad_q = ~np.isfinite(q).all(axis=1) | (squares < ZERO_QUAT ** 2)
            norm = np.sqrt(squares)
            return cls(
                t=t, q=q, s=s, norm=norm, bad_t=~np.isfinite(t).all(axis=1), bad_q=bad_q,
                off=~bad_q & (np.abs(norm - 1.0) > UNIT_EXACT), bad_s=~np.isfinite(s) | (s == 0),
                bad_m=~np.isfinite(np.asarray(skeleton.rest_matrix, dtype=np.float64)).all(axis=(1, 2)),
                bad_b=~np.isfinite(np.asarray(skeleton.root_base, dtype=np.float64)).all(axis=(1, 2)))


def _reset_rows(skeleton: Skeleton, rest: _RestProblems, names: JointNames, notes: Notes,
                kind: str, value: float, problem: str) -> None:
    """Set the bad rows of the rest ``kind`` ("t" translation or "s" scale) to
    ``value``, on the repair's arrays and the skeleton, with one note."""
    bad = getattr(rest, f"bad_{kind}")
    if not bad.any():
        return
    values = getattr(rest, kind).copy()
    values[bad] = value
    setattr(rest, kind, values)
    setattr(skeleton, {"t": "rest_translation", "s": "rest_scale"}[kind], values)
    notes.add(f"{joint_list(names, np.flatnonzero(bad))}: {problem}")


def _repair_translation(skeleton: Skeleton, rest: _RestProblems, names: JointNames, notes: Notes):
    _reset_rows(skeleton, rest, names, notes, "t", 0.0, "rest translation has NaN or inf; set to zero")


def _repair_rotation(skeleton: Skeleton, rest: _RestProblems, names: JointNames, notes: Notes):
    bad_q, off, norm = rest.bad_q, rest.off, rest.norm
    if not (bad_q.any() or off.any()):
        return
    rest.q = q = rest.q.copy()
    q[off], norm[off] = unit(q[off], norm[off])
    q[bad_q] = vqs.IDENTITY_QUAT
    skeleton.rest_rotation = q
    if bad_q.any():
        notes.add(f"{joint_list(names, np.flatnonzero(bad_q))}: rest rotation has NaN or "
                  "inf or is zero-length; set to identity")
    far = np.flatnonzero(off & (np.abs(norm - 1.0) > UNIT_WARN))
    if len(far):
        notes.add(f"{joint_list(names, far)}: rest rotation was not unit length (off by up "
                  f"to {np.abs(norm[far] - 1.0).max():.3g}); normalised")


def _repair_scale(skeleton: Skeleton, rest: _RestProblems, names: JointNames, notes: Notes):
    _reset_rows(skeleton, rest, names, notes, "s", 1.0, "rest scale is zero, NaN or inf; set to 1")


def _rebuild_matrices(skeleton: Skeleton, rest: _RestProblems, names: JointNames, notes: Notes):
    """``rest_matrix`` from the repaired VQS where that was replaced or the
    matrix is not finite; those joints are then exactly a VQS."""
    rebuild = rest.replaced | rest.bad_m
    if not rebuild.any():
        return
    matrix = np.array(skeleton.rest_matrix, dtype=np.float64)
    matrix[rebuild] = vqs.to_matrix((rest.t[rebuild], rest.q[rebuild], rest.s[rebuild]))
    skeleton.rest_matrix = matrix
    nonuniform = np.array(skeleton.rest_nonuniform, dtype=bool)
    nonuniform[rebuild] = False
    skeleton.rest_nonuniform = nonuniform
    if rest.bad_m.any():
        notes.add(f"{joint_list(names, np.flatnonzero(rest.bad_m))}: rest matrix has NaN or inf; "
                  "rebuilt from the rest translation, rotation and scale")


def _repair_root_base(skeleton: Skeleton, rest: _RestProblems, names: JointNames, notes: Notes):
    if rest.bad_b.any():
        base = np.array(skeleton.root_base, dtype=np.float64)
        base[rest.bad_b] = np.eye(4)
        skeleton.root_base = base
        notes.add(f"{joint_list(names, np.flatnonzero(rest.bad_b))}: transform of the scene above "
                  "the skeleton has NaN or inf; set to identity")

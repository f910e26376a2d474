"""The numeric limits of sanitising, and the whole-array tests built on them.

Quaternions are w, x, y, z.  Times are seconds, values the file's units.
"""
from __future__ import annotations

import numpy as np

ZERO_QUAT = 1e-8           # quaternion norms below this carry no direction
UNIT_WARN = 1e-3           # |norm - 1| above this is reported when normalising
UNIT_EXACT = 1e-6          # |norm - 1| at or below this is left untouched: unit to the
                           # float32 precision the files store (slerp normalises its result)
HUGE = 1e12                # keys beyond this (times in seconds, values in model units) are garbage


def unit(q: np.ndarray, norm: np.ndarray):
    """Finite, non-zero quaternions ``(n, 4)`` scaled to unit length, and their
    norms.  Rows whose squared norm overflowed (``norm`` inf) are divided by
    their largest component first, and get their true norm."""
    big = ~np.isfinite(norm)
    out = q / np.where(big, 1.0, norm)[:, None]
    if big.any():
        norm = norm.copy()
        largest = np.abs(q[big]).max(axis=1)
        scaled = q[big] / largest[:, None]
        inner = np.sqrt(np.einsum("ki,ki->k", scaled, scaled))
        out[big] = scaled / inner[:, None]
        with np.errstate(over="ignore"):
            norm[big] = largest * inner
    return out, norm


def nonfinite_rows(a: np.ndarray, limit: float = HUGE):
    """Mask of rows of ``a`` with a NaN, an inf or a value beyond ``limit``
    (it would overflow in interpolation), or None when there is none.
    One max decides for clean data."""
    if a.size == 0:
        return None
    with np.errstate(all="ignore"):
        if np.abs(a).max() <= limit:         # False for NaN too
            return None
        bad = ~(np.abs(a) <= limit)
    return bad.any(axis=1) if bad.ndim > 1 else bad


def as_float(x) -> float:
    """``float(x)``, or NaN when ``x`` is not a number."""
    try:
        return float(x)
    except (TypeError, ValueError):
        return float("nan")

"""Compiled per-frame kernels (numba, cached on disk): sampling and propagation.

These do the same arithmetic as the numpy reference code
(``ClipLibrary.sample_into`` and ``systems.hierarchy.propagate_numpy``) in
one pass over the packed arrays, with no Python per joint or per character.
Quaternions are w, x, y, z; matrices 4x4 for column vectors; float64.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from game.clip_library import AnimatedTracks


@njit(cache=True, inline="always")
def _locate(tc, k, first, last, inv_step, start, hi, uneven, times):
    """Key index i (pair i, i+1) and fraction u of track k at time tc."""
    t = min(max(tc, first[k]), last[k])
    lo_i, hi_i = start[k], hi[k]
    if uneven[k]:
        a, b = lo_i, hi_i + 1              # last index with times <= t, in [lo, hi]
        while a < b:
            m = (a + b + 1) // 2
            if times[m] <= t:
                a = m
            else:
                b = m - 1
        i = a
    else:
        i = lo_i + int((t - first[k]) * inv_step[k])
    i = min(max(i, lo_i), hi_i)
    if i < hi_i and times[i + 1] <= t:
        i += 1
    if i > lo_i and times[i] > t:
        i -= 1
    gap = times[i + 1] - times[i]
    u = (t - times[i]) / gap if gap > 0 else 0.0
    return i, u


@njit(cache=True)
def sample_vectors(seconds, joints, first, last, inv_step, start, hi, uneven, times, values, out):
    """Lerp tracks of width w into ``out (n, J, w)`` for each character time."""
    width = values.shape[1]
    for c in range(seconds.shape[0]):
        for k in range(joints.shape[0]):
            i, u = _locate(seconds[c], k, first, last, inv_step, start, hi, uneven, times)
            j = joints[k]
            for d in range(width):
                out[c, j, d] = values[i, d] + (values[i + 1, d] - values[i, d]) * u


@njit(cache=True)
def sample_rotations(seconds, joints, first, last, inv_step, start, hi, uneven, times, values,
                     theta, inv_sin, sign, out):
    """Shortest-path slerp (precomputed pair terms) into ``out (n, J, 4)``."""
    for c in range(seconds.shape[0]):
        for k in range(joints.shape[0]):
            i, u = _locate(seconds[c], k, first, last, inv_step, start, hi, uneven, times)
            w0 = np.sin((1.0 - u) * theta[i]) * inv_sin[i]
            w1 = np.sin(u * theta[i]) * inv_sin[i] * sign[i]
            norm = 0.0
            j = joints[k]
            for d in range(4):
                v = w0 * values[i, d] + w1 * values[i + 1, d]
                out[c, j, d] = v
                norm += v * v
            norm = 1.0 / np.sqrt(norm)
            for d in range(4):
                out[c, j, d] *= norm


def sample_into(library, clip: int, seconds, t, q, s) -> None:
    """Compiled twin of ``ClipLibrary.sample_into`` (same contract)."""
    tracks_t, tracks_q, tracks_s = library.fill_constant(clip, t, q, s)
    if len(tracks_t.joints):
        sample_vectors(seconds, *_track_args(tracks_t), t)
    if len(tracks_q.joints):
        sample_rotations(seconds, *_track_args(tracks_q), *tracks_q.pairs, q)
    if len(tracks_s.joints):
        sample_vectors(seconds, *_track_args(tracks_s), s[..., None])


def _track_args(tracks: AnimatedTracks):
    return (tracks.joints, tracks.first, tracks.last, tracks.inv_step, tracks.start, tracks.hi,
            tracks.uneven, tracks.times, tracks.values)


@njit(cache=True)
def propagate(clip, local_t, local_q, local_s, parents, root_base, placement,
              exact_by_clip, rest_matrix, world):
    """world[c, j] = world[c, parent] @ M(local VQS); roots: placement @ root_base @ M.

    Where ``exact_by_clip[clip[c], j]`` the local matrix is ``rest_matrix[j]``
    instead of the VQS (unanimated joints whose rest has non-uniform scale).
    Matrices are affine (bottom row 0 0 0 1).
    """
    n, count = local_q.shape[0], local_q.shape[1]
    m = np.empty((3, 4))
    base = np.empty((4, 4))
    for c in range(n):
        exact = exact_by_clip[clip[c]]
        for j in range(count):
            if exact[j]:
                for r in range(3):
                    for col in range(4):
                        m[r, col] = rest_matrix[j, r, col]
            else:
                _vqs_matrix(local_t, local_q, local_s, c, j, m)
            p = parents[j]
            if p >= 0:
                parent = world[c, p]
            else:
                _affine_mul(placement[c], root_base[j], base)
                parent = base
            out = world[c, j]
            for r in range(3):
                p0, p1, p2 = parent[r, 0], parent[r, 1], parent[r, 2]
                for col in range(4):
                    out[r, col] = p0 * m[0, col] + p1 * m[1, col] + p2 * m[2, col]
                out[r, 3] += parent[r, 3]
            out[3, 0] = 0.0
            out[3, 1] = 0.0
            out[3, 2] = 0.0
            out[3, 3] = 1.0


@njit(cache=True, inline="always")
def _vqs_matrix(local_t, local_q, local_s, c, j, m):
    """Top three rows of the matrix of joint j of character c's local VQS."""
    w, x, y, z = local_q[c, j, 0], local_q[c, j, 1], local_q[c, j, 2], local_q[c, j, 3]
    s = local_s[c, j]
    m[0, 0] = (1 - 2 * (y * y + z * z)) * s
    m[0, 1] = 2 * (x * y - w * z) * s
    m[0, 2] = 2 * (x * z + w * y) * s
    m[1, 0] = 2 * (x * y + w * z) * s
    m[1, 1] = (1 - 2 * (x * x + z * z)) * s
    m[1, 2] = 2 * (y * z - w * x) * s
    m[2, 0] = 2 * (x * z - w * y) * s
    m[2, 1] = 2 * (y * z + w * x) * s
    m[2, 2] = (1 - 2 * (x * x + y * y)) * s
    m[0, 3] = local_t[c, j, 0]
    m[1, 3] = local_t[c, j, 1]
    m[2, 3] = local_t[c, j, 2]


@njit(cache=True, inline="always")
def _affine_mul(a, b, out):
    """out = a @ b for affine 4x4 matrices."""
    for r in range(3):
        for col in range(4):
            out[r, col] = a[r, 0] * b[0, col] + a[r, 1] * b[1, col] + a[r, 2] * b[2, col]
        out[r, 3] += a[r, 3]
    out[3, 0] = 0.0
    out[3, 1] = 0.0
    out[3, 2] = 0.0
    out[3, 3] = 1.0

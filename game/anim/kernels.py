"""Compiled per-frame kernels (numba, cached on disk): sampling and propagation.

These do the same arithmetic as the numpy reference code
(``ClipLibrary.sample_into``, ``ClipLibrary.sample_weights_into`` and
``game.anim.propagation.propagate_numpy``) in
one pass over the packed arrays, with no Python per joint or per character.
Quaternions are w, x, y, z; matrices 4x4 for column vectors.  Clip data is
read from the float32 records of :class:`AnimatedTracks` (``packed``); the
arithmetic is float64; poses are written in the group's dtype.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from game.anim.clip_library import UNEVEN, UNIFORM, AnimatedTracks

# Fast-math without the "no NaN / no inf" assumptions: contraction and
# reassociation let LLVM fuse and vectorise; results differ by rounding only.
FASTMATH = {"contract", "reassoc", "nsz", "arcp", "afn"}
# A time this close (in key steps) below a key counts as on it: the pair
# starting there is used (u = 0), as the reference's time check does, so a
# key is returned as stored, not as the negated end of the previous pair.
ON_KEY = 1e-9


@njit(cache=True, inline="always")
def _grid_step(tc, first, last, inv_step, top):
    """Pair index (from the track's first key) and fraction u in [0, 1] at time
    tc on a uniform key grid of ``top + 2`` keys from ``first`` to ``last``:
    no key times needed; a time within ON_KEY steps below a key is on it."""
    x = (min(max(tc, first), last) - first) * inv_step
    step = min(int(x + ON_KEY), top)
    return step, min(max(x - step, 0.0), 1.0)


@njit(cache=True, inline="always")
def _locate(tc, k, first, last, inv_step, start, hi, mode, times):
    """Key index i (pair i, i+1) and fraction u in [0, 1] of track k at time tc.

    Uniform tracks (keys exactly on a grid) need no key times at all
    (:func:`_grid_step`); evenly
    spaced ones take the arithmetic index and correct it by one step either
    way; uneven ones binary-search.  Times outside the keys clamp.
    """
    lo_i, hi_i = start[k], hi[k]
    if mode[k] == UNIFORM:
        n, u = _grid_step(tc, first[k], last[k], inv_step[k], hi_i - lo_i)
        return lo_i + n, u
    t = min(max(tc, first[k]), last[k])
    x = (t - first[k]) * inv_step[k]
    if mode[k] == UNEVEN:
        a, b = lo_i, hi_i + 1              # last index with times <= t, in [lo, hi]
        while a < b:
            m = (a + b + 1) // 2
            if times[m] <= t:
                a = m
            else:
                b = m - 1
        i = a
    else:
        i = lo_i + int(x)
    i = min(max(i, lo_i), hi_i)
    if i < hi_i and times[i + 1] <= t:
        i += 1
    if i > lo_i and times[i] > t:
        i -= 1
    gap = times[i + 1] - times[i]
    u = (t - times[i]) / gap if gap > 0 else 0.0
    return i, u




@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def sample_vectors(seconds, width, joints, first, last, inv_step, start, hi, mode, times, packed, out):
    """Lerp tracks (the first ``width`` floats of each record) into ``out (n, J, width)``.

    Track-major: the inner loop runs over characters, branch-free for
    uniform tracks.  Arithmetic in ``out``'s dtype after the key index.
    """
    n, count = seconds.shape[0], out.shape[1]
    flat = out.reshape(n * count, width)
    u_typed = np.empty(1, out.dtype)
    for k in range(joints.shape[0]):
        j = joints[k]
        for c in range(n):
            i, u = _locate(seconds[c], k, first, last, inv_step, start, hi, mode, times)
            u_typed[0] = u
            w = u_typed[0]
            row = c * count + j
            for d in range(width):
                a = packed[i, d]
                flat[row, d] = a + (packed[i + 1, d] - a) * w


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def sample_rotations(seconds, joints, first, last, inv_step, start, hi, mode, times, packed, out):
    """Shortest-path slerp into ``out (n, J, 4)``.

    ``packed[k]`` is key k's record: w, x, y, z, then the angle θ and the
    sign (+-1) of the pair (k, k+1), so a pair is read from one or two
    adjacent cache lines.  slerp(q0, q1, u) is proportional to
    sin((1-u)θ)·q0 + sin(uθ)·sign·q1; the common 1/sin θ (and a common
    factor θ) cancel in the normalisation, so the weights are
    (1-u)·S((1-u)θ) and u·S(uθ) with S(x) = sin(x)/x (a Taylor polynomial
    in x² to x^10, error < 4e-8 on [0, π/2]): no division by sin θ, and exactly the
    lerp weights at θ = 0 (nlerp for tiny angles).  Track-major (the inner
    loop runs over characters); arithmetic in ``out``'s dtype after the key
    index (float32 poses need no conversions).
    """
    n, count = seconds.shape[0], out.shape[1]
    flat = out.reshape(n * count, 4)
    coef = np.empty(6, out.dtype)          # constants in out's dtype
    coef[0], coef[1], coef[2], coef[3] = 1.0, -1.0 / 6.0, 1.0 / 120.0, -1.0 / 5040.0
    coef[4], coef[5] = 1.0 / 362880.0, -1.0 / 39916800.0
    u_typed = np.empty(1, out.dtype)
    for k in range(joints.shape[0]):
        j = joints[k]
        if mode[k] == UNIFORM:             # branch-free inner loop
            f, l, inv, lo, top = first[k], last[k], inv_step[k], start[k], hi[k] - start[k]
            for c in range(n):
                step, u_typed[0] = _grid_step(seconds[c], f, l, inv, top)
                _slerp_into(flat, c * count + j, packed, lo + step, u_typed[0], coef)
        else:
            for c in range(n):
                i, u = _locate(seconds[c], k, first, last, inv_step, start, hi, mode, times)
                u_typed[0] = u
                _slerp_into(flat, c * count + j, packed, i, u_typed[0], coef)


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def sample_rotations_aligned(seconds, joints, first, last, inv_step, top, frames, out):
    """``sample_rotations`` for tracks on one shared uniform grid.

    ``frames (F, 6, a)``: per key time, the w, x, y, z, pair angle and sign
    of every track side by side.  Per character the key pair and fraction
    are found once; the inner loop over tracks reads contiguous rows (it
    vectorises); results go through a small buffer into ``out (n, J, 4)``.
    """
    n, count, tracks = seconds.shape[0], out.shape[1], joints.shape[0]
    flat = out.reshape(n * count, 4)
    coef = np.empty(6, out.dtype)
    coef[0], coef[1], coef[2], coef[3] = 1.0, -1.0 / 6.0, 1.0 / 120.0, -1.0 / 5040.0
    coef[4], coef[5] = 1.0 / 362880.0, -1.0 / 39916800.0
    one, c1, c2, c3, c4, c5 = coef[0], coef[1], coef[2], coef[3], coef[4], coef[5]
    buffer = np.empty((4, tracks), out.dtype)
    u_typed = np.empty(1, out.dtype)
    for c in range(n):
        step, u_typed[0] = _grid_step(seconds[c], first, last, inv_step, top)
        v = u_typed[0]
        rv = one - v
        fa, fb = frames[step], frames[step + 1]
        for k in range(tracks):
            theta = fa[4, k]
            a, b = rv * theta, v * theta
            a2, b2 = a * a, b * b
            w0 = rv * (one + a2 * (c1 + a2 * (c2 + a2 * (c3 + a2 * (c4 + a2 * c5)))))
            w1 = v * (one + b2 * (c1 + b2 * (c2 + b2 * (c3 + b2 * (c4 + b2 * c5))))) * fa[5, k]
            q0 = w0 * fa[0, k] + w1 * fb[0, k]
            q1 = w0 * fa[1, k] + w1 * fb[1, k]
            q2 = w0 * fa[2, k] + w1 * fb[2, k]
            q3 = w0 * fa[3, k] + w1 * fb[3, k]
            norm = one / np.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
            buffer[0, k] = q0 * norm
            buffer[1, k] = q1 * norm
            buffer[2, k] = q2 * norm
            buffer[3, k] = q3 * norm
        for k in range(tracks):
            row = c * count + joints[k]
            for d in range(4):
                flat[row, d] = buffer[d, k]


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def sample_vectors_aligned(seconds, width, joints, first, last, inv_step, top, frames, out):
    """``sample_vectors`` for tracks on one shared uniform grid (``frames (F, width, a)``)."""
    n, count, tracks = seconds.shape[0], out.shape[1], joints.shape[0]
    flat = out.reshape(n * count, width)
    u_typed = np.empty(1, out.dtype)
    for c in range(n):
        step, u_typed[0] = _grid_step(seconds[c], first, last, inv_step, top)
        v = u_typed[0]
        fa, fb = frames[step], frames[step + 1]
        for k in range(tracks):
            row = c * count + joints[k]
            for d in range(width):
                flat[row, d] = fa[d, k] + (fb[d, k] - fa[d, k]) * v


@njit(cache=True, inline="always")
def _slerp_into(flat, row, packed, i, v, coef):
    """flat[row] = slerp of key records i, i + 1 at fraction v (see sample_rotations)."""
    rv = coef[0] - v
    theta = packed[i, 4]
    a = rv * theta
    b = v * theta
    a2, b2 = a * a, b * b
    sa = coef[0] + a2 * (coef[1] + a2 * (coef[2] + a2 * (coef[3] + a2 * (coef[4] + a2 * coef[5]))))
    sb = coef[0] + b2 * (coef[1] + b2 * (coef[2] + b2 * (coef[3] + b2 * (coef[4] + b2 * coef[5]))))
    w0 = rv * sa
    w1 = v * sb * packed[i, 5]
    q0 = w0 * packed[i, 0] + w1 * packed[i + 1, 0]
    q1 = w0 * packed[i, 1] + w1 * packed[i + 1, 1]
    q2 = w0 * packed[i, 2] + w1 * packed[i + 1, 2]
    q3 = w0 * packed[i, 3] + w1 * packed[i + 1, 3]
    norm = coef[0] / np.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    flat[row, 0] = q0 * norm
    flat[row, 1] = q1 * norm
    flat[row, 2] = q2 * norm
    flat[row, 3] = q3 * norm


@njit(cache=True)
def fill_constant(joints, values, out):
    """out[c, j] = values[j] for the given joints of every character c
    (``values`` in out's dtype); whole rows at once when most joints are given."""
    n, count, width = out.shape[0], out.shape[1], values.shape[1]
    if 2 * joints.shape[0] > count:
        rows = out.reshape(n, count * width)
        flat_values = values.reshape(count * width)
        for c in range(n):
            rows[c, :] = flat_values
        return
    flat = out.reshape(n * count, width)
    for c in range(n):
        for k in range(joints.shape[0]):
            j = joints[k]
            for d in range(width):
                flat[c * count + j, d] = values[j, d]


def sample_into(library, clip: int, seconds, t, q, s) -> None:
    """Compiled twin of ``ClipLibrary.sample_into`` (same contract)."""
    tracks_t, tracks_q, tracks_s = library.animated[clip]
    joints_t, joints_q, joints_s = library.constant_joints[clip]
    const_t, const_q, const_s = library.constant_as(clip, q.dtype)
    fill_constant(joints_t, const_t, t)
    fill_constant(joints_q, const_q, q)
    if len(joints_s):
        s[...] = const_s
    if len(tracks_t.joints):
        if tracks_t.frames is not None:
            sample_vectors_aligned(seconds, 3, *_aligned_args(tracks_t), t)
        else:
            sample_vectors(seconds, 3, *_track_args(tracks_t), t)
    if len(tracks_q.joints):
        if tracks_q.frames is not None:
            sample_rotations_aligned(seconds, *_aligned_args(tracks_q), q)
        else:
            sample_rotations(seconds, *_track_args(tracks_q), q)
    if len(tracks_s.joints):
        if tracks_s.frames is not None:
            sample_vectors_aligned(seconds, 1, *_aligned_args(tracks_s), s[..., None])
        else:
            sample_vectors(seconds, 1, *_track_args(tracks_s), s[..., None])


def sample_weights_into(library, clip: int, seconds, weights) -> None:
    """Compiled twin of ``ClipLibrary.sample_weights_into`` (same contract):
    the morph weights ``(n, S)`` lerp like the scales (the same kernels and
    signatures, float32 keys)."""
    weights[...] = library.weight_constant[clip]
    tracks = library.weight_tracks[clip]
    if len(tracks.joints):
        if tracks.frames is not None:
            sample_vectors_aligned(seconds, 1, *_aligned_args(tracks), weights[..., None])
        else:
            sample_vectors(seconds, 1, *_track_args(tracks), weights[..., None])


def _aligned_args(tracks: AnimatedTracks):
    return (tracks.joints, float(tracks.first[0]), float(tracks.last[0]), float(tracks.inv_step[0]),
            int(tracks.hi[0] - tracks.start[0]), tracks.frames)


def _track_args(tracks: AnimatedTracks):
    return (tracks.joints, tracks.first, tracks.last, tracks.inv_step, tracks.start, tracks.hi,
            tracks.mode, tracks.times, tracks.packed)


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def propagate(clip, local_t, local_q, local_s, parents, root_base, placement,
              exact_by_clip, rest_matrix, world):
    """world[c, j] = world[c, parent] @ M(local VQS); roots: placement @ root_base @ M.

    Where ``exact_by_clip[clip[c], j]`` the local matrix is ``rest_matrix[j]``
    instead of the VQS (unanimated joints whose rest has non-uniform scale).
    Matrices are affine (bottom row 0 0 0 1).  Arithmetic in ``world``'s
    dtype; flat row indexing (no per-joint array views: they cost more than
    the maths).
    """
    n, count = local_q.shape[0], local_q.shape[1]
    w_flat = world.reshape(n * count, 16)
    q_flat = local_q.reshape(n * count, 4)
    t_flat = local_t.reshape(n * count, 3)
    s_flat = local_s.reshape(n * count)
    rest = np.empty((count, 12), world.dtype)
    for j in range(count):
        for e in range(12):
            rest[j, e] = rest_matrix[j, e // 4, e % 4]
    base = np.empty((3, 4), world.dtype)
    two = np.empty(1, world.dtype)
    two[0] = 2.0
    for c in range(n):
        exact = clip[c]
        for j in range(count):
            a = c * count + j
            if exact_by_clip[exact, j]:
                m00, m01, m02, m03 = rest[j, 0], rest[j, 1], rest[j, 2], rest[j, 3]
                m10, m11, m12, m13 = rest[j, 4], rest[j, 5], rest[j, 6], rest[j, 7]
                m20, m21, m22, m23 = rest[j, 8], rest[j, 9], rest[j, 10], rest[j, 11]
            else:
                w, x, y, z = q_flat[a, 0], q_flat[a, 1], q_flat[a, 2], q_flat[a, 3]
                sc = s_flat[a]
                s2 = two[0] * sc
                m00, m01, m02, m03 = sc - s2 * (y * y + z * z), s2 * (x * y - w * z), s2 * (x * z + w * y), t_flat[a, 0]
                m10, m11, m12, m13 = s2 * (x * y + w * z), sc - s2 * (x * x + z * z), s2 * (y * z - w * x), t_flat[a, 1]
                m20, m21, m22, m23 = s2 * (x * z - w * y), s2 * (y * z + w * x), sc - s2 * (x * x + y * y), t_flat[a, 2]
            p = parents[j]
            b = c * count + p
            if p < 0:
                _affine_mul(placement[c], root_base[j], base)
            for r in range(3):
                if p >= 0:
                    p0, p1, p2, p3 = w_flat[b, 4 * r], w_flat[b, 4 * r + 1], w_flat[b, 4 * r + 2], w_flat[b, 4 * r + 3]
                else:
                    p0, p1, p2, p3 = base[r, 0], base[r, 1], base[r, 2], base[r, 3]
                w_flat[a, 4 * r] = p0 * m00 + p1 * m10 + p2 * m20
                w_flat[a, 4 * r + 1] = p0 * m01 + p1 * m11 + p2 * m21
                w_flat[a, 4 * r + 2] = p0 * m02 + p1 * m12 + p2 * m22
                w_flat[a, 4 * r + 3] = p0 * m03 + p1 * m13 + p2 * m23 + p3
            w_flat[a, 12] = 0.0
            w_flat[a, 13] = 0.0
            w_flat[a, 14] = 0.0
            w_flat[a, 15] = 1.0


@njit(cache=True, inline="always")
def _affine_mul(a, b, out):
    """Top three rows of a @ b for affine 4x4 matrices, into out (3, 4)."""
    for r in range(3):
        for col in range(4):
            out[r, col] = a[r, 0] * b[0, col] + a[r, 1] * b[1, col] + a[r, 2] * b[2, col]
        out[r, 3] += a[r, 3]


@njit(cache=True)
def advance(durations, dt, rebase_all, clip, seconds, speed, playing, loop, origin, ticks,
            written, anchor_speed, anchor_clip, anchor_loop):
    """Compiled twin of ``game.anim.clock.advance`` 's numpy path (same contract,
    row by row): re-anchor changed or paused rows, count one step for
    playing ones, wrap (loop) or clamp into the clip."""
    for c in range(seconds.shape[0]):
        duration = durations[clip[c]]
        if (rebase_all or seconds[c] != written[c] or speed[c] != anchor_speed[c]
                or clip[c] != anchor_clip[c] or loop[c] != anchor_loop[c] or not playing[c]):
            origin[c] = seconds[c]
            ticks[c] = 0
            anchor_speed[c] = speed[c]
            anchor_clip[c] = clip[c]
            anchor_loop[c] = loop[c]
        if playing[c]:
            ticks[c] += 1
        t = origin[c] + ticks[c] * (dt * speed[c])
        if loop[c] and playing[c] and duration > 0:
            t = np.fmod(t, duration)           # as numpy's mod: fmod, then into [0, d)
            if t < 0.0:
                t += duration
            if t >= duration:                  # a tiny negative wraps to exactly d
                t = 0.0
        else:
            t = min(max(t, 0.0), duration)
        seconds[c] = t
        written[c] = t

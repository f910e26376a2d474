"""VQS transforms: translation vector V, unit rotation quaternion Q, uniform scale S.

Conventions used everywhere in the project:

* Quaternions are arrays ``[..., 4]`` in **w, x, y, z** order (assimp's
  memory order), unit length, Hamilton product.
* A VQS maps a point ``p`` to ``t + s * rotate(q, p)``.
* ``compose(a, b)`` is "apply b, then a" (``a`` is the parent, ``b`` the
  child), the same order as the matrix product ``A @ B``.
* Matrices are ``[..., 4, 4]`` for column vectors (translation in the last
  column), as assimp stores them.

Every function is vectorised over leading dimensions: translations
``(..., 3)``, rotations ``(..., 4)``, scales ``(...)``.
"""
from __future__ import annotations

import numpy as np

IDENTITY_QUAT = np.array([1.0, 0.0, 0.0, 0.0])

# Below this angle (radians) between two keys slerp's sin() division is
# ill-conditioned; normalised lerp is then exact to ~1e-16.
NLERP_ANGLE = 1e-5


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` (rotate by b, then by a)."""
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    ], axis=-1)


def quat_conjugate(q: np.ndarray) -> np.ndarray:
    """The inverse of a unit quaternion."""
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def quat_normalize(q: np.ndarray) -> np.ndarray:
    """Unit quaternions; a zero-length (norm <= 1e-12) input becomes the identity."""
    q = np.asarray(q, dtype=np.float64)
    norm = np.sqrt(np.einsum("...i,...i->...", q, q))[..., None]
    zero = norm <= 1e-12
    if np.any(zero):
        return np.where(zero, IDENTITY_QUAT, q / np.where(zero, 1.0, norm))
    return q / norm


def quat_rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors ``v (..., 3)`` by unit quaternions ``q (..., 4)``."""
    w = q[..., :1]
    u = q[..., 1:]
    uv = np.cross(u, v)
    return v + 2.0 * (w * uv + np.cross(u, uv))


def quat_to_matrix3(q: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` of unit quaternions."""
    w, x, y, z = np.moveaxis(q, -1, 0)
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz, wx, wy, wz = x * y, x * z, y * z, w * x, w * y, w * z
    return np.stack([
        np.stack([1 - 2 * (yy + zz), 2 * (xy - wz), 2 * (xz + wy)], -1),
        np.stack([2 * (xy + wz), 1 - 2 * (xx + zz), 2 * (yz - wx)], -1),
        np.stack([2 * (xz - wy), 2 * (yz + wx), 1 - 2 * (xx + yy)], -1),
    ], -2)


def quat_from_matrix3(r: np.ndarray) -> np.ndarray:
    """Unit quaternions (w >= 0) of proper rotation matrices ``(..., 3, 3)``.

    Uses the largest of the four diagonal combinations, so it is accurate
    for every angle (Shepperd's method).
    """
    r = np.asarray(r, dtype=np.float64)
    m00, m11, m22 = r[..., 0, 0], r[..., 1, 1], r[..., 2, 2]
    cand = np.stack([1 + m00 + m11 + m22, 1 + m00 - m11 - m22,
                     1 - m00 + m11 - m22, 1 - m00 - m11 + m22], -1)
    pick = np.argmax(cand, axis=-1)
    big = np.sqrt(np.maximum(np.take_along_axis(cand, pick[..., None], -1)[..., 0], 1e-300))
    d21, d02, d10 = r[..., 2, 1] - r[..., 1, 2], r[..., 0, 2] - r[..., 2, 0], r[..., 1, 0] - r[..., 0, 1]
    s21, s02, s10 = r[..., 2, 1] + r[..., 1, 2], r[..., 0, 2] + r[..., 2, 0], r[..., 1, 0] + r[..., 0, 1]
    options = np.stack([
        np.stack([big * big, d21, d02, d10], -1),
        np.stack([d21, big * big, s10, s02], -1),
        np.stack([d02, s10, big * big, s21], -1),
        np.stack([d10, s02, s21, big * big], -1),
    ], -2)
    q = np.take_along_axis(options, pick[..., None, None], -2)[..., 0, :] / (2.0 * big[..., None])
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., :1] < 0, -q, q)


def compose(parent, child):
    """``parent ∘ child`` for VQS triples ``(t, q, s)``: apply child, then parent."""
    tp, qp, sp = parent
    tc, qc, sc = child
    t = tp + np.asarray(sp)[..., None] * quat_rotate(qp, tc)
    return t, quat_multiply(qp, qc), sp * sc


def inverse(vqs):
    """The VQS ``x -> (q^-1 (x - t)) / s``; scale must be non-zero."""
    t, q, s = vqs
    qi = quat_conjugate(q)
    si = 1.0 / np.asarray(s, dtype=np.float64)
    return -si[..., None] * quat_rotate(qi, t), qi, si


def apply(vqs, points: np.ndarray) -> np.ndarray:
    """Transform points ``(..., 3)``: ``t + s * rotate(q, p)``."""
    t, q, s = vqs
    return t + np.asarray(s)[..., None] * quat_rotate(q, points)


def _matrix_basis() -> np.ndarray:
    """(20, 16) map from [s * q_k q_l (16), t (3), 1] to a flattened 4x4 VQS matrix.

    Every rotation-matrix entry of a unit quaternion is a quadratic form in
    (w, x, y, z) (the constant 1 is written w^2 + x^2 + y^2 + z^2), so the
    whole matrix is one small matrix product.
    """
    basis = np.zeros((20, 16))
    w, x, y, z = range(4)

    def put(row, col, terms):
        for coef, a, b in terms:
            basis[a * 4 + b, row * 4 + col] += coef

    put(0, 0, [(1, w, w), (1, x, x), (-1, y, y), (-1, z, z)])
    put(1, 1, [(1, w, w), (-1, x, x), (1, y, y), (-1, z, z)])
    put(2, 2, [(1, w, w), (-1, x, x), (-1, y, y), (1, z, z)])
    put(0, 1, [(2, x, y), (-2, w, z)])
    put(1, 0, [(2, x, y), (2, w, z)])
    put(0, 2, [(2, x, z), (2, w, y)])
    put(2, 0, [(2, x, z), (-2, w, y)])
    put(1, 2, [(2, y, z), (-2, w, x)])
    put(2, 1, [(2, y, z), (2, w, x)])
    for axis in range(3):
        basis[16 + axis, axis * 4 + 3] = 1.0
    basis[19, 15] = 1.0
    return basis


_MATRIX_BASIS = _matrix_basis()


def to_matrix(vqs) -> np.ndarray:
    """4x4 matrices ``(..., 4, 4)`` (column vectors) of VQS triples.

    The rotation part is exact for unit quaternions only.
    """
    t, q, s = vqs
    q = np.asarray(q, dtype=np.float64)
    lead = q.shape[:-1]
    scaled = q * np.asarray(s, dtype=np.float64)[..., None]
    products = np.einsum("...i,...j->...ij", scaled, q).reshape(lead + (16,))
    flat = products @ _MATRIX_BASIS[:16]
    flat[..., 3:12:4] = t
    flat[..., 15] = 1.0
    return flat.reshape(lead + (4, 4))


def from_matrix(m: np.ndarray):
    """Closest VQS of affine matrices ``(..., 4, 4)``.

    Returns ``(t, q, s, nonuniform)``.  The rotation is the polar (SVD)
    rotation of the 3x3 part; the uniform scale is the mean of the singular
    values, negative when the matrix mirrors (determinant < 0), so
    ``s * R`` reproduces a uniform mirror exactly.  ``nonuniform`` is True
    where the singular values differ by more than 1e-4 relative (or the
    matrix shears): there the VQS only approximates the matrix.
    """
    m = np.asarray(m, dtype=np.float64)
    a = m[..., :3, :3]
    u, sv, vt = np.linalg.svd(a)
    det = np.linalg.det(a)
    sign = np.where(det < 0, -1.0, 1.0)
    rot = u @ vt
    rot = rot * sign[..., None, None]      # det(-R) = +1 when det(R) = -1 (3x3)
    scale = sv.mean(axis=-1) * sign
    spread = (sv.max(axis=-1) - sv.min(axis=-1)) / np.maximum(sv.max(axis=-1), 1e-300)
    return m[..., :3, 3].copy(), quat_from_matrix3(rot), scale, spread > 1e-4


def lerp(a: np.ndarray, b: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Linear interpolation; ``u`` has the shape of ``a`` without its last axis."""
    u = np.asarray(u)[..., None]
    return a + (b - a) * u


def slerp(q0: np.ndarray, q1: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Spherical interpolation of unit quaternions along the shortest path.

    When ``dot(q0, q1) < 0``, ``q1`` is negated first (q and -q are the same
    rotation, and without the flip the joint would turn the long way round).
    Below an angle of ``NLERP_ANGLE`` it falls back to normalised lerp.
    The result is normalised; ``u = 0`` gives ``q0`` and ``u = 1`` gives
    ``±q1`` (the sign of q0's hemisphere).  ``u`` has the shape of ``q0``
    without its last axis.
    """
    dot = np.einsum("...i,...i->...", q0, q1)
    sign = np.where(dot < 0, -1.0, 1.0)
    dot = np.minimum(dot * sign, 1.0)
    theta = np.arccos(dot)
    small = theta < NLERP_ANGLE
    sin_theta = np.where(small, 1.0, np.sin(theta))
    u = np.asarray(u, dtype=np.float64)
    w0 = np.where(small, 1.0 - u, np.sin((1.0 - u) * theta) / sin_theta)
    w1 = np.where(small, u, np.sin(u * theta) / sin_theta) * sign
    out = w0[..., None] * q0 + w1[..., None] * q1
    return out / np.sqrt(np.einsum("...i,...i->...", out, out))[..., None]


def hemisphere_continuous(q: np.ndarray, axis: int = 0) -> np.ndarray:
    """``q`` (float64 copy) with signs flipped along ``axis`` so that each
    quaternion is in the hemisphere of the one before it (dot >= 0): the
    same rotations, and an interpolation between neighbours turns the short
    way.  The first keeps its sign."""
    q = np.moveaxis(np.array(q, np.float64), axis, 0)
    if len(q) > 1:
        dots = np.einsum("k...i,k...i->k...", q[1:], q[:-1])
        q[1:] *= np.cumprod(np.where(dots < 0, -1.0, 1.0), axis=0)[..., None]
    return np.moveaxis(q, 0, axis)

"""VQS maths: properties (hypothesis) and hand-checked values."""
import numpy as np
from hypothesis import assume, given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from game.core import vqs

from builders import axis_angle

finite = st.floats(-10, 10, allow_nan=False, allow_infinity=False)
vec3 = arrays(np.float64, 3, elements=finite)
quat = arrays(np.float64, 4, elements=st.floats(-1, 1)).filter(lambda q: np.linalg.norm(q) > 0.1) \
    .map(lambda q: q / np.linalg.norm(q))
scale = st.floats(0.1, 5.0)
transform = st.tuples(vec3, quat, scale)


def close_vqs(a, b, tol=1e-9):
    ta, qa, sa = a
    tb, qb, sb = b
    assert np.allclose(ta, tb, atol=tol * 100)
    assert min(np.abs(qa - qb).max(), np.abs(qa + qb).max()) < tol * 100
    assert np.isclose(sa, sb, atol=tol)


@given(transform, transform, transform)
def test_compose_is_associative(a, b, c):
    close_vqs(vqs.compose(vqs.compose(a, b), c), vqs.compose(a, vqs.compose(b, c)))


@given(transform)
def test_inverse_composes_to_identity(a):
    t, q, s = vqs.compose(a, vqs.inverse(a))
    assert np.allclose(t, 0, atol=1e-9)
    assert min(np.abs(q - vqs.IDENTITY_QUAT).max(), np.abs(q + vqs.IDENTITY_QUAT).max()) < 1e-9
    assert np.isclose(s, 1.0)


@given(transform, transform, vec3)
def test_agrees_with_matrices(a, b, p):
    ab = vqs.compose(a, b)
    assert np.allclose(vqs.to_matrix(ab), vqs.to_matrix(a) @ vqs.to_matrix(b), atol=1e-9)
    homogeneous = vqs.to_matrix(a) @ np.append(p, 1.0)
    assert np.allclose(vqs.apply(a, p), homogeneous[:3], atol=1e-9)


@given(transform)
def test_matrix_round_trip(a):
    t, q, s, nonuniform = vqs.from_matrix(vqs.to_matrix(a))
    close_vqs((t, q, s), a)
    assert not nonuniform


@given(quat, quat)
def test_slerp_endpoints_and_unit_length(q0, q1):
    start = vqs.slerp(q0, q1, 0.0)
    end = vqs.slerp(q0, q1, 1.0)
    assert np.allclose(start, q0, atol=1e-9)
    assert min(np.abs(end - q1).max(), np.abs(end + q1).max()) < 1e-9
    for u in (0.25, 0.5, 0.9):
        assert np.isclose(np.linalg.norm(vqs.slerp(q0, q1, u)), 1.0)


@given(quat, quat, st.floats(0, 1))
def test_slerp_takes_the_shortest_path(q0, q1, u):
    """Interpolating to -q1 is the same as to q1, and never turns more than
    the (at most 180 degree) angle between the two rotations.  (At exactly
    180 degrees, dot = 0, both ways round are equally short: excluded.)"""
    assume(abs(np.dot(q0, q1)) > 1e-6)
    a, b = vqs.slerp(q0, q1, u), vqs.slerp(q0, -q1, u)
    assert min(np.abs(a - b).max(), np.abs(a + b).max()) < 1e-9
    total = 2 * np.arccos(min(1.0, abs(np.dot(q0, q1))))
    travelled = 2 * np.arccos(min(1.0, abs(np.dot(q0, a))))
    assert travelled <= total * u + 1e-6


def test_slerp_flip_between_opposite_sign_keys():
    """Keys 10 degrees apart but stored with opposite signs: halfway is 5
    degrees, not the 175 degree long way round (the original's bug)."""
    q0 = axis_angle([0, 0, 1], 0)
    q1 = -axis_angle([0, 0, 1], 10)
    mid = vqs.slerp(q0, q1, 0.5)
    assert np.allclose(np.abs(mid), np.abs(axis_angle([0, 0, 1], 5)), atol=1e-12)


def test_slerp_uses_nlerp_for_tiny_angles():
    q0 = axis_angle([1, 0, 0], 0)
    q1 = axis_angle([1, 0, 0], 1e-6)
    mid = vqs.slerp(q0, q1, 0.5)
    expected = (q0 + q1) / np.linalg.norm(q0 + q1)
    assert np.allclose(mid, expected, atol=1e-15)


def test_slerp_of_equal_keys_is_that_key():
    q = axis_angle([0, 1, 0], 33)
    assert np.allclose(vqs.slerp(q, q, 0.3), q, atol=1e-15)


def test_rotate_quarter_turn():
    q = axis_angle([0, 0, 1], 90)
    assert np.allclose(vqs.quat_rotate(q, np.array([1.0, 0, 0])), [0, 1, 0], atol=1e-15)


def test_from_matrix_mirror_and_nonuniform():
    mirror = np.diag([-2.0, -2.0, -2.0, 1.0])
    t, q, s, nonuniform = vqs.from_matrix(mirror)
    assert np.isclose(s, -2.0) and not nonuniform
    assert np.allclose(vqs.to_matrix((t, q, s)), mirror, atol=1e-12)
    stretched = np.diag([1.0, 2.0, 3.0, 1.0])
    t, q, s, nonuniform = vqs.from_matrix(stretched)
    assert nonuniform and np.isclose(s, 2.0)
    assert np.allclose(q, [1, 0, 0, 0])


def test_vectorised_shapes():
    t = np.zeros((2, 5, 3))
    q = np.tile(axis_angle([0, 1, 0], 30), (2, 5, 1))
    s = np.ones((2, 5))
    m = vqs.to_matrix((t, q, s))
    assert m.shape == (2, 5, 4, 4)
    ct, cq, cs = vqs.compose((t, q, s), (t, q, s))
    assert ct.shape == (2, 5, 3) and cq.shape == (2, 5, 4) and cs.shape == (2, 5)
    assert np.allclose(cq, axis_angle([0, 1, 0], 60))

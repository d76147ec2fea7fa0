"""The seed's identities for Euler parameters (7.132-7.134, 7.159-7.162), checked numerically."""

import numpy as np
import pytest

from rodopt.geometry import quaternion as quat

rng = np.random.default_rng(7)
QS = [q / np.linalg.norm(q) for q in rng.normal(size=(20, 4))]


@pytest.mark.parametrize("q", QS)
def test_directors_orthonormal_right_handed(q):
    D = quat.directors(q)
    assert np.allclose(D.T @ D, np.eye(3), atol=1e-14)
    assert np.isclose(np.linalg.det(D), 1.0, atol=1e-14)


@pytest.mark.parametrize("q", QS)
def test_q_and_Bq_orthonormal_basis(q):
    M = np.stack([q] + [quat.B[i] @ q for i in range(3)])
    assert np.allclose(M @ M.T, np.eye(4), atol=1e-14)


@pytest.mark.parametrize("q", QS)
def test_d3_jacobian_and_euler_homogeneity(q):
    J = quat.d3_jacobian(q)
    eps = 1e-6
    fd = np.stack([(quat.d3(q + eps * e) - quat.d3(q - eps * e)) / (2 * eps) for e in np.eye(4)], 1)
    assert np.allclose(J, fd, atol=1e-9)
    assert np.allclose(J @ q, 2 * quat.d3(q), atol=1e-14)  # 2 d3 = (dd3/dq) q


@pytest.mark.parametrize("q", QS[:5])
def test_B_generates_body_rotations_and_F_fixed_ones(q):
    """d/dt exp about body axis i is B_i q / 2; about fixed axis i it is F_i q / 2."""
    t = 1e-6
    for i in range(3):
        e = np.eye(3)[i] * t
        body = (quat.multiply(q, quat.from_rotation_vector(e)) - quat.multiply(q, quat.from_rotation_vector(-e))) / (2 * t)
        fixed = (quat.multiply(quat.from_rotation_vector(e), q) - quat.multiply(quat.from_rotation_vector(-e), q)) / (2 * t)
        assert np.allclose(body, 0.5 * quat.B[i] @ q, atol=1e-9)
        assert np.allclose(fixed, 0.5 * quat.F[i] @ q, atol=1e-9)


@pytest.mark.parametrize("q", QS[:5])
def test_fixed_frame_moments_from_F(q):
    """With nu = 2 sum m_i B_i q, the fixed components are mbar_i = nu.F_i q / 2 (7.160)."""
    m_body = rng.normal(size=3)
    nu = 2 * sum(m_body[i] * quat.B[i] @ q for i in range(3)) + 0.3 * q
    mbar = np.array([0.5 * nu @ quat.F[i] @ q for i in range(3)])
    assert np.allclose(mbar, quat.directors(q) @ m_body, atol=1e-13)
    assert np.allclose([0.5 * nu @ quat.B[i] @ q for i in range(3)], m_body, atol=1e-13)


def test_literal_angles_distinguish_a_and_a_plus_2pi():
    a = 0.7
    q1 = quat.from_axis_angle([0, 0, 1], a)
    q2 = quat.from_axis_angle([0, 0, 1], a + 2 * np.pi)
    assert np.allclose(q1, -q2)
    assert np.allclose(quat.directors(q1), quat.directors(q2))
    assert np.allclose(quat.from_axis_angle([0, 0, 1], a + 4 * np.pi), q1)


@pytest.mark.parametrize("q", QS[:5])
def test_rotation_vector_round_trip_keeps_sign(q):
    assert np.allclose(quat.from_rotation_vector(quat.to_rotation_vector(q)), q, atol=1e-13)
    assert np.allclose(quat.from_rotation_vector(quat.to_rotation_vector(-q)), -q, atol=1e-13)


@pytest.mark.parametrize("q", QS[:5])
def test_from_matrix(q):
    p = quat.from_matrix(quat.directors(q))
    assert np.allclose(quat.directors(p), quat.directors(q), atol=1e-13)


def test_cross_and_norms_are_numpys_numbers():
    """geometry.quaternion.cross and .norms (written out for the per-call cost) give np.cross's
    and np.linalg.norm(axis=-1)'s numbers bit for bit, broadcast as they do, over magnitudes
    from 1e-150 to 1e150."""
    from rodopt.geometry.quaternion import cross, norms

    rng = np.random.default_rng(11)
    for shape_a, shape_b in [((201, 3), (201, 3)), ((3,), (3,)), ((5, 3), (3,)), ((3,), (7, 3)), ((2, 4, 3), (4, 3))]:
        a = rng.normal(size=shape_a) * 10.0 ** rng.uniform(-150, 150, size=shape_a)
        b = rng.normal(size=shape_b) * 10.0 ** rng.uniform(-150, 150, size=shape_b)
        assert np.array_equal(cross(a, b), np.cross(a, b))
        assert np.array_equal(norms(a), np.linalg.norm(a, axis=-1))
        assert np.array_equal(norms(a, keepdims=True), np.linalg.norm(a, axis=-1, keepdims=True))
    assert np.array_equal(cross([1, 0, 0], [0, 1, 0]), [0.0, 0.0, 1.0])  # integers in, floats out


def test_relative_vector_is_the_products_vector_part():
    """geometry.quaternion.relative_vector (the resolution guard's and frame_angle's sin(theta/2))
    gives multiply(conjugate(qa), qb)[..., :3]'s numbers, a zero's sign aside (np.array_equal
    counts -0.0 == 0.0; only its norm is read), broadcast, over magnitudes from 1e-150 to 1e150;
    and |.| = |qa| |qb| sin(theta/2) for a known rotation, to the rounding of the unit quaternions (1e-16
    absolute, where sqrt(1 - cos^2) would leave 1e-8 at theta = 1e-9)."""
    rng = np.random.default_rng(12)
    for shape_a, shape_b in [((201, 4), (201, 4)), ((4,), (4,)), ((5, 4), (4,)), ((4,), (7, 4)), ((2, 3, 4), (3, 4))]:
        a = rng.normal(size=shape_a) * 10.0 ** rng.uniform(-75, 75, size=shape_a[:-1] + (1,))
        b = rng.normal(size=shape_b) * 10.0 ** rng.uniform(-75, 75, size=shape_b[:-1] + (1,))
        assert np.array_equal(quat.relative_vector(a, b), quat.multiply(quat.conjugate(a), b)[..., :3])
    theta = np.array([1e-9, 1e-4, 0.3, 3.0])
    axis = np.array([1.0, 2.0, -2.0]) / 3.0
    qa = quat.from_rotation_vector(np.array([0.2, -0.1, 0.4]))
    qb = quat.multiply(qa, quat.from_rotation_vector(theta[:, None] * axis))
    v = quat.relative_vector(qa, 2.0 * qb)
    assert np.allclose(quat.norms(v), 2.0 * np.sin(theta / 2), rtol=1e-14, atol=1e-15)
    assert np.allclose(v / quat.norms(v, keepdims=True), np.broadcast_to(axis, v.shape), rtol=0, atol=1e-7)

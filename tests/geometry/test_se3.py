"""SE(3) axioms and Euler-angle conventions."""

import chex
import jax
import jax.numpy as jnp
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from jaxvo.geometry import se3

_angle = st.floats(-1.4, 1.4)  # |ry| < pi/2: away from gimbal lock
_trans = st.floats(-10.0, 10.0)
_pose = st.tuples(_angle, _angle, _angle, _trans, _trans, _trans)


def _rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


@settings(max_examples=50, deadline=None)
@given(_pose)
def test_euler_matches_elementary_rotation_product(pose):
    rx, ry, rz = pose[:3]
    expected = _rz(rz) @ _ry(ry) @ _rx(rx)
    np.testing.assert_allclose(se3.euler_to_matrix(jnp.array(pose[:3])), expected, atol=1e-5)


@settings(max_examples=50, deadline=None)
@given(_pose)
def test_euler_matrix_round_trip(pose):
    vec = jnp.array(pose, jnp.float32)
    np.testing.assert_allclose(se3.matrix_to_pose_vec(se3.pose_vec_to_matrix(vec)), vec, atol=1e-4)


@settings(max_examples=50, deadline=None)
@given(_pose)
def test_rotation_is_orthonormal(pose):
    R = np.asarray(se3.euler_to_matrix(jnp.array(pose[:3])))
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-5)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-5)


@settings(max_examples=50, deadline=None)
@given(_pose)
def test_transform_times_inverse_is_identity(pose):
    T = se3.pose_vec_to_matrix(jnp.array(pose, jnp.float32))
    np.testing.assert_allclose(se3.compose(T, se3.inverse(T)), np.eye(4), atol=1e-4)
    np.testing.assert_allclose(se3.compose(se3.inverse(T), T), np.eye(4), atol=1e-4)


@settings(max_examples=30, deadline=None)
@given(_pose, _pose, _pose)
def test_compose_is_associative_and_inverts_in_reverse(a, b, c):
    A, B, C = (se3.pose_vec_to_matrix(jnp.array(p, jnp.float32)) for p in (a, b, c))
    np.testing.assert_allclose(se3.compose(se3.compose(A, B), C), se3.compose(A, se3.compose(B, C)), atol=1e-3)
    np.testing.assert_allclose(se3.inverse(se3.compose(A, B)), se3.compose(se3.inverse(B), se3.inverse(A)), atol=1e-3)


def test_transform_points_follows_frame_naming():
    # T_a_b maps b-frame points into frame a: a camera translated by +1 m along z (in a)
    # sees the a-frame origin at z = -1 in its own frame.
    T_a_b = se3.pose_vec_to_matrix(jnp.array([0.0, 0, 0, 0, 0, 1.0]))
    np.testing.assert_allclose(se3.transform_points(T_a_b, jnp.zeros(3)), [0, 0, 1])
    np.testing.assert_allclose(se3.transform_points(se3.inverse(T_a_b), jnp.zeros(3)), [0, 0, -1])


class EulerVariantsTest(chex.TestCase):
    @chex.variants(with_jit=True, without_jit=True)
    def test_jit_and_eager_agree(self):
        vec = jax.random.normal(jax.random.PRNGKey(0), (5, 6))
        out = self.variant(se3.pose_vec_to_matrix)(vec)
        # A fixed reference: SciPy's intrinsic z-y'-x'' rotation and the translation.
        v = np.asarray(vec, np.float64)
        R = Rotation.from_euler("ZYX", v[:, 2::-1]).as_matrix()
        np.testing.assert_allclose(out[:, :3, :3], R, atol=1e-6)
        np.testing.assert_allclose(out[:, :3, 3], v[:, 3:], atol=1e-6)
        np.testing.assert_allclose(out[:, 3], np.broadcast_to([0, 0, 0, 1.0], (5, 4)), atol=0)

    @chex.variants(with_jit=True, without_jit=True)
    def test_second_order_gradients_finite_at_zero_motion(self):
        f = lambda v: jnp.sum(se3.inverse(se3.pose_vec_to_matrix(v)) ** 2)
        hess = self.variant(jax.hessian(f))(jnp.zeros(6))
        assert np.all(np.isfinite(hess))

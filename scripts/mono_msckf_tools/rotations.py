"""Hamilton quaternions in the project's order (w, x, y, z; arrays of shape (..., 4)) on top of
scipy's Rotation (x, y, z, w). Only what scipy does not do stays here: the product and conjugate of
quaternions that need not be unit (a quaternion's time derivative), and sign continuity."""
import numpy as np
from scipy.spatial.transform import Rotation


def quat_mul(a, b):
    """Hamilton product a (x) b."""
    aw, ax, ay, az = np.moveaxis(np.asarray(a, float), -1, 0)
    bw, bx, by, bz = np.moveaxis(np.asarray(b, float), -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def quat_conj(q):
    q = np.asarray(q, float)
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def quat_normalize(q):
    q = np.asarray(q, float)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def _rotations(q):
    """scipy Rotation of quaternions (..., 4), w first (scipy's order is x, y, z, w)."""
    q = np.asarray(q, float).reshape(-1, 4)
    return Rotation.from_quat(q[:, [1, 2, 3, 0]])


def _wxyz(xyzw, lead_shape):
    return np.asarray(xyzw, float)[..., [3, 0, 1, 2]].reshape(tuple(lead_shape) + (4,))


def quat_to_rot(q):
    """Rotation matrices (..., 3, 3) of unit quaternions (..., 4)."""
    q = np.asarray(q, float)
    if q.size == 0:
        return np.zeros(q.shape[:-1] + (3, 3))
    return _rotations(q).as_matrix().reshape(q.shape[:-1] + (3, 3))


def rot_to_quat(r):
    """Unit quaternions (w >= 0) of rotation matrices (..., 3, 3)."""
    r = np.asarray(r, float)
    q = _wxyz(Rotation.from_matrix(r.reshape(-1, 3, 3)).as_quat(), (-1,))
    q[q[:, 0] < 0] *= -1
    return q.reshape(r.shape[:-2] + (4,))


def quat_exp(phi):
    """Quaternion of the rotation vector phi (..., 3)."""
    phi = np.asarray(phi, float)
    if phi.size == 0:
        return np.zeros(phi.shape[:-1] + (4,))
    return _wxyz(Rotation.from_rotvec(phi.reshape(-1, 3)).as_quat(), phi.shape[:-1])


def quat_log(q):
    """Rotation vector of unit quaternions (shortest rotation)."""
    q = np.asarray(q, float)
    if q.size == 0:
        return np.zeros(q.shape[:-1] + (3,))
    return _rotations(q).as_rotvec().reshape(q.shape[:-1] + (3,))


def rot_angle_deg(q_a, q_b):
    """Angle in degrees of the rotation between q_a and q_b."""
    q_a, q_b = np.broadcast_arrays(np.asarray(q_a, float), np.asarray(q_b, float))
    if q_a.size == 0:
        return np.zeros(q_a.shape[:-1])
    return np.degrees((_rotations(q_a).inv() * _rotations(q_b)).magnitude()).reshape(q_a.shape[:-1])


def make_sign_continuous(q):
    """Flip quaternion signs so consecutive ones lie on the same hemisphere (needed before
    fitting a spline to quaternion components)."""
    q = np.array(q, float)
    flips = np.sign(np.einsum('ij,ij->i', q[1:], q[:-1]))
    flips[flips == 0] = 1.0
    signs = np.concatenate([[1.0], np.cumprod(flips)])
    return q * signs[:, None]

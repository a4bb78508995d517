"""Vectorised Hamilton-quaternion helpers (w, x, y, z order; arrays of shape (..., 4))."""
import numpy as np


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


def quat_to_rot(q):
    """Rotation matrices (..., 3, 3) of unit quaternions (..., 4)."""
    q = quat_normalize(q)
    w, x, y, z = np.moveaxis(q, -1, 0)
    r = np.empty(q.shape[:-1] + (3, 3))
    r[..., 0, 0] = 1 - 2 * (y * y + z * z)
    r[..., 0, 1] = 2 * (x * y - w * z)
    r[..., 0, 2] = 2 * (x * z + w * y)
    r[..., 1, 0] = 2 * (x * y + w * z)
    r[..., 1, 1] = 1 - 2 * (x * x + z * z)
    r[..., 1, 2] = 2 * (y * z - w * x)
    r[..., 2, 0] = 2 * (x * z - w * y)
    r[..., 2, 1] = 2 * (y * z + w * x)
    r[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return r


def rot_to_quat(r):
    """Unit quaternions (w >= 0) of rotation matrices (..., 3, 3)."""
    from scipy.spatial.transform import Rotation
    r = np.asarray(r, float)
    xyzw = Rotation.from_matrix(r.reshape(-1, 3, 3)).as_quat()
    q = np.concatenate([xyzw[:, 3:], xyzw[:, :3]], axis=1)
    q[q[:, 0] < 0] *= -1
    return q.reshape(r.shape[:-2] + (4,))


def quat_exp(phi):
    """Quaternion of the rotation vector phi (..., 3)."""
    phi = np.asarray(phi, float)
    ang = np.linalg.norm(phi, axis=-1, keepdims=True)
    half = 0.5 * ang
    # sin(x/2)/x with its Taylor series near 0 (avoids 0/0).
    k = np.where(ang > 1e-8, np.sin(half) / np.maximum(ang, 1e-300), 0.5 - ang ** 2 / 48.0)
    return np.concatenate([np.cos(half), k * phi], axis=-1)


def quat_log(q):
    """Rotation vector of unit quaternions (shortest rotation)."""
    q = quat_normalize(q)
    q = np.where(q[..., :1] < 0, -q, q)
    v = q[..., 1:]
    s = np.linalg.norm(v, axis=-1, keepdims=True)
    ang = 2.0 * np.arctan2(s, q[..., :1])
    k = np.where(s > 1e-12, ang / np.maximum(s, 1e-300), 2.0)
    return k * v


def rot_angle_deg(q_a, q_b):
    """Angle in degrees of the rotation between q_a and q_b."""
    d = quat_mul(quat_conj(q_a), q_b)
    return np.degrees(np.linalg.norm(quat_log(d), axis=-1))


def make_sign_continuous(q):
    """Flip quaternion signs so consecutive ones lie on the same hemisphere (needed before
    fitting a spline to quaternion components)."""
    q = np.array(q, float)
    flips = np.sign(np.einsum('ij,ij->i', q[1:], q[:-1]))
    flips[flips == 0] = 1.0
    signs = np.concatenate([[1.0], np.cumprod(flips)])
    return q * signs[:, None]

"""Camera model of the simulator: pinhole with radial-tangential (or equidistant) distortion,
EuRoC sensor.yaml reading/writing, and the per-pixel undistorted ray map the renderer uses."""
import numpy as np
import yaml

from .errors import InputError

EUROC_CAM0_T_BS = np.array([
    [0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975],
    [0.999557249008, 0.0149672133247, 0.025715529948, -0.064676986768],
    [-0.0257744366974, 0.00375618835797, 0.999660727178, 0.00981073058949],
    [0.0, 0.0, 0.0, 1.0]])

RADTAN_NAMES = ("radial-tangential", "radtan", "plumb_bob")
EQUI_NAMES = ("equidistant", "fisheye", "kannala-brandt")
NONE_NAMES = ("none", "")


class CameraModel:
    def __init__(self, width, height, fx, fy, cx, cy, dist_model="radial-tangential",
                 dist=(0.0, 0.0, 0.0, 0.0), T_BS=None, rate_hz=20.0, source=None):
        self.width, self.height = int(width), int(height)
        self.fx, self.fy, self.cx, self.cy = float(fx), float(fy), float(cx), float(cy)
        self.dist_model = dist_model
        self.dist = np.array(dist, float)
        self.T_BS = np.eye(4) if T_BS is None else np.array(T_BS, float)
        self.rate_hz = float(rate_hz)
        self.source = source

    @staticmethod
    def euroc_cam0():
        return CameraModel(752, 480, 458.654, 457.296, 367.215, 248.375, "radial-tangential",
                           [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05],
                           EUROC_CAM0_T_BS, 20.0, "EuRoC cam0")

    def scaled(self, factor):
        """Same camera at a lower resolution (tests): intrinsics scale, distortion stays."""
        return CameraModel(round(self.width * factor), round(self.height * factor),
                           self.fx * factor, self.fy * factor, (self.cx + 0.5) * factor - 0.5,
                           (self.cy + 0.5) * factor - 0.5, self.dist_model, self.dist, self.T_BS,
                           self.rate_hz, self.source)

    def with_calibration_error(self, intrinsics_pct, rot_deg, trans_mm, rng):
        """(true camera, truth dict): this camera (the nominal calibration, the one written to
        sensor.yaml) with the errors of a real calibration, to render with. Focal lengths scaled by
        1 + P/100 and 1 - 0.75 P/100, principal point moved by (1.2, -0.8) px per 0.5 % of P (for
        EuRoC cam0's 458.654 px focal length, scaled with fx for other cameras), distortion kept;
        camera rotated by rot_deg about a seeded unit axis of the camera frame
        (R_BS_true = R_BS Exp(rot_deg * axis)) and moved by trans_mm along a seeded unit direction
        of the body frame. rng draws the axis and the direction (3 normals each) whatever the sizes."""
        axis = rng.standard_normal(3)
        axis /= np.linalg.norm(axis)
        direction = rng.standard_normal(3)
        direction /= np.linalg.norm(direction)
        p = float(intrinsics_pct)
        pp_scale = (p / 0.5) * self.fx / 458.654
        dcx, dcy = 1.2 * pp_scale, -0.8 * pp_scale
        ang = np.radians(float(rot_deg))
        k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
        dR = np.eye(3) + np.sin(ang) * k + (1.0 - np.cos(ang)) * (k @ k)  # Rodrigues
        T = self.T_BS.copy()
        T[:3, :3] = self.T_BS[:3, :3] @ dR
        T[:3, 3] = self.T_BS[:3, 3] + direction * float(trans_mm) * 1e-3
        true = CameraModel(self.width, self.height, self.fx * (1.0 + p / 100.0),
                           self.fy * (1.0 - 0.75 * p / 100.0), self.cx + dcx, self.cy + dcy,
                           self.dist_model, self.dist, T, self.rate_hz,
                           "TRUE calibration the images were rendered with; the filter is given "
                           "sensor.yaml")
        truth = {
            "intrinsics_error_pct": p, "extrinsic_rot_error_deg": float(rot_deg),
            "extrinsic_trans_error_mm": float(trans_mm),
            "principal_point_shift_px": [dcx, dcy],
            "rot_axis_cam": axis.tolist(), "trans_dir_body": direction.tolist(),
            "nominal": {"intrinsics": [self.fx, self.fy, self.cx, self.cy], "T_BS": self.T_BS.tolist()},
            "true": {"intrinsics": [true.fx, true.fy, true.cx, true.cy],
                     "distortion_model": true.dist_model, "distortion": true.dist.tolist(),
                     "resolution": [true.width, true.height], "T_BS": true.T_BS.tolist()}}
        return true, truth

    # -- distortion ---------------------------------------------------------------------------
    def distort(self, xy):
        """Normalised undistorted (N,2) -> normalised distorted (N,2)."""
        x, y = xy[:, 0], xy[:, 1]
        if self.dist_model in RADTAN_NAMES:
            k1, k2, p1, p2 = self.dist[:4]
            r2 = x * x + y * y
            rad = 1 + k1 * r2 + k2 * r2 * r2
            xd = x * rad + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
            yd = y * rad + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
            return np.stack([xd, yd], 1)
        if self.dist_model in EQUI_NAMES:
            k = np.zeros(4)
            k[:len(self.dist[:4])] = self.dist[:4]
            r = np.hypot(x, y)
            th = np.arctan(r)
            thd = th * (1 + k[0] * th ** 2 + k[1] * th ** 4 + k[2] * th ** 6 + k[3] * th ** 8)
            s = np.where(r > 1e-12, thd / np.maximum(r, 1e-12), 1.0)
            return np.stack([x * s, y * s], 1)
        return xy.copy()

    def undistort(self, xyd, iterations=30):
        """Inverse of distort by Newton's method with a numerical Jacobian (vectorised)."""
        xy = xyd.copy()
        eps = 1e-7
        for _ in range(iterations):
            f = self.distort(xy) - xyd
            fx = (self.distort(xy + [eps, 0]) - self.distort(xy)) / eps
            fy = (self.distort(xy + [0, eps]) - self.distort(xy)) / eps
            a, b, c, d = fx[:, 0], fy[:, 0], fx[:, 1], fy[:, 1]
            det = a * d - b * c
            det = np.where(np.abs(det) < 1e-12, 1e-12, det)
            dx = (d * f[:, 0] - b * f[:, 1]) / det
            dy = (-c * f[:, 0] + a * f[:, 1]) / det
            xy[:, 0] -= dx
            xy[:, 1] -= dy
            if np.max(np.abs(f)) < 1e-13:
                break
        return xy

    def project(self, p_c):
        """Pixels (N,2) of camera-frame points (N,3) (z > 0), distortion included."""
        p_c = np.asarray(p_c, float)
        xy = p_c[:, :2] / p_c[:, 2:3]
        d = self.distort(xy)
        return np.stack([self.fx * d[:, 0] + self.cx, self.fy * d[:, 1] + self.cy], 1)

    def ray_map(self):
        """Undistorted normalised coordinates (H, W, 2) of every pixel centre, and the max
        reprojection residual of the inversion (pixels)."""
        u, v = np.meshgrid(np.arange(self.width, dtype=float), np.arange(self.height, dtype=float))
        xyd = np.stack([(u.ravel() - self.cx) / self.fx, (v.ravel() - self.cy) / self.fy], 1)
        xy = self.undistort(xyd)
        back = self.distort(xy)
        res = np.max(np.hypot((back[:, 0] - xyd[:, 0]) * self.fx, (back[:, 1] - xyd[:, 1]) * self.fy))
        return xy.reshape(self.height, self.width, 2), float(res)

    # -- EuRoC sensor.yaml ----------------------------------------------------------------------
    def to_euroc_yaml(self):
        t = ",\n         ".join(", ".join(f"{v:.12g}" for v in row) for row in self.T_BS)
        return (
            "%YAML:1.0\n# General sensor definitions.\nsensor_type: camera\n"
            f"comment: simulated camera ({self.source or 'custom'})\n\n"
            "# Sensor extrinsics wrt. the body-frame.\nT_BS:\n  cols: 4\n  rows: 4\n"
            f"  data: [{t}]\n\n# Camera specific definitions.\n"
            f"rate_hz: {self.rate_hz:g}\nresolution: [{self.width}, {self.height}]\n"
            "camera_model: pinhole\n"
            f"intrinsics: [{self.fx:.6g}, {self.fy:.6g}, {self.cx:.6g}, {self.cy:.6g}] #fu, fv, cu, cv\n"
            f"distortion_model: {self.dist_model}\n"
            f"distortion_coefficients: [{', '.join(f'{v:.9g}' for v in self.dist)}]\n")


def read_euroc_yaml(path):
    """(mapping, key->line) of a EuRoC/OpenCV-style YAML file ('%YAML:1.0' header allowed)."""
    try:
        with open(path, "r") as f:
            text = f.read()
    except OSError as e:
        raise InputError(path, None, f"cannot read: {e.strerror}") from None
    # '%YAML:1.0' is OpenCV's header, not a YAML directive: blank it, keep the line numbers.
    lines = ["" if ln.lstrip().startswith("%YAML") else ln for ln in text.split("\n")]
    text = "\n".join(lines)
    try:
        node = yaml.compose(text)
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        raise InputError(path, mark.line + 1 if mark else None, f"invalid YAML: {e}") from None
    if not isinstance(data, dict) or node is None:
        raise InputError(path, None, "expected a mapping of camera parameters")
    key_line = {}
    for k, _ in node.value:
        key_line[k.value] = k.start_mark.line + 1
    return data, key_line


def load_camera_yaml(path):
    """CameraModel from a EuRoC sensor.yaml (camera_model pinhole; distortion radial-tangential,
    equidistant or none). Errors name the file and the offending line."""
    data, key_line = read_euroc_yaml(path)

    def need(key):
        if key not in data:
            raise InputError(path, None, f"missing key '{key}'")
        return data[key]

    def numbers(key, n):
        v = need(key)
        try:
            arr = np.array(v, float).ravel()
        except (TypeError, ValueError):
            raise InputError(path, key_line.get(key), f"'{key}' must be a list of numbers") from None
        if n is not None and arr.size != n:
            raise InputError(path, key_line.get(key), f"'{key}' needs {n} numbers, found {arr.size}")
        return arr

    model = str(need("camera_model")).strip().lower()
    if model != "pinhole":
        raise InputError(path, key_line.get("camera_model"),
                         f"unknown camera model '{data['camera_model']}' (supported: pinhole)")
    dist_model = str(data.get("distortion_model", "none")).strip().lower()
    if dist_model not in RADTAN_NAMES + EQUI_NAMES + NONE_NAMES:
        raise InputError(path, key_line.get("distortion_model"),
                         f"unknown distortion model '{data['distortion_model']}' (supported: "
                         "radial-tangential, equidistant, none)")
    res = numbers("resolution", 2)
    intr = numbers("intrinsics", 4)
    dist = numbers("distortion_coefficients", None) if "distortion_coefficients" in data else np.zeros(4)
    if dist.size < 4:
        dist = np.concatenate([dist, np.zeros(4 - dist.size)])
    T = np.eye(4)
    if "T_BS" in data:
        tb = data["T_BS"]
        vals = tb.get("data") if isinstance(tb, dict) else tb
        try:
            T = np.array(vals, float).reshape(4, 4)
        except (TypeError, ValueError):
            raise InputError(path, key_line.get("T_BS"), "T_BS must hold 16 numbers") from None
        R = T[:3, :3]
        if np.abs(R @ R.T - np.eye(3)).max() > 1e-3:
            raise InputError(path, key_line.get("T_BS"), "T_BS rotation is not orthonormal")
    rate = float(data.get("rate_hz", 20.0))
    if rate <= 0 or res.min() < 8 or intr[0] <= 0 or intr[1] <= 0:
        raise InputError(path, key_line.get("intrinsics"), "non-positive rate, size or focal length")
    return CameraModel(res[0], res[1], *intr, dist_model if dist_model not in NONE_NAMES else "none",
                       dist[:4], T, rate, str(path))

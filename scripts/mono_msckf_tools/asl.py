"""EuRoC ASL folder: writing (simulator) and reading (euroc_to_bag, tests)."""
import os

import numpy as np

from .errors import InputError

IMU_HEADER = ("#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
              "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]")
CAM_HEADER = "#timestamp [ns],filename"
GT_HEADER = ("#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], "
             "q_RS_z [], v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], "
             "b_w_RS_S_x [rad s^-1], b_w_RS_S_y [rad s^-1], b_w_RS_S_z [rad s^-1], "
             "b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], b_a_RS_S_z [m s^-2]")


def imu_yaml(opts):
    return ("%YAML:1.0\n#Default imu sensor yaml file\nsensor_type: imu\n"
            "comment: simulated IMU (ADIS16448 noise model)\n\n"
            "# Sensor extrinsics wrt. the body-frame.\nT_BS:\n  cols: 4\n  rows: 4\n"
            "  data: [1.0, 0.0, 0.0, 0.0,\n         0.0, 1.0, 0.0, 0.0,\n"
            "         0.0, 0.0, 1.0, 0.0,\n         0.0, 0.0, 0.0, 1.0]\n"
            f"rate_hz: {opts.rate_hz:g}\n\n# inertial sensor noise model parameters (static)\n"
            f"gyroscope_noise_density: {opts.gyro_noise:.4e}     # [ rad / s / sqrt(Hz) ]\n"
            f"gyroscope_random_walk: {opts.gyro_walk:.4e}       # [ rad / s^2 / sqrt(Hz) ]\n"
            f"accelerometer_noise_density: {opts.accel_noise:.4e}  # [ m / s^2 / sqrt(Hz) ]\n"
            f"accelerometer_random_walk: {opts.accel_walk:.4e}  # [ m / s^3 / sqrt(Hz) ]\n"
            + ("" if opts.noise else "# written with --no-noise: the data is noise-free; the "
               "densities above are the nominal ones\n"))


class AslWriter:
    def __init__(self, out_dir):
        self.mav = os.path.join(out_dir, "mav0")
        self.cam_dir = os.path.join(self.mav, "cam0", "data")
        os.makedirs(self.cam_dir, exist_ok=True)
        os.makedirs(os.path.join(self.mav, "imu0"), exist_ok=True)
        os.makedirs(os.path.join(self.mav, "state_groundtruth_estimate0"), exist_ok=True)
        self.cam_rows = []

    def image_path(self, stamp_ns):
        return os.path.join(self.cam_dir, f"{stamp_ns}.png")

    def add_image(self, stamp_ns):
        self.cam_rows.append(stamp_ns)

    def write_static(self, camera, imu_opts):
        with open(os.path.join(self.mav, "body.yaml"), "w") as f:
            f.write("%YAML:1.0\ncomment: simulated MAV (mono_msckf simulate)\n")
        with open(os.path.join(self.mav, "cam0", "sensor.yaml"), "w") as f:
            f.write(camera.to_euroc_yaml())
        with open(os.path.join(self.mav, "imu0", "sensor.yaml"), "w") as f:
            f.write(imu_yaml(imu_opts))

    def finish_camera(self):
        with open(os.path.join(self.mav, "cam0", "data.csv"), "w") as f:
            f.write(CAM_HEADER + "\n")
            for s in self.cam_rows:
                f.write(f"{s},{s}.png\n")

    def write_imu(self, stamps_ns, gyro, accel):
        with open(os.path.join(self.mav, "imu0", "data.csv"), "w") as f:
            f.write(IMU_HEADER + "\n")
            for s, g, a in zip(stamps_ns, gyro, accel):
                f.write(f"{s},{g[0]:.17g},{g[1]:.17g},{g[2]:.17g},{a[0]:.17g},{a[1]:.17g},{a[2]:.17g}\n")

    def write_groundtruth(self, stamps_ns, p, q, v, bg, ba):
        with open(os.path.join(self.mav, "state_groundtruth_estimate0", "data.csv"), "w") as f:
            f.write(GT_HEADER + "\n")
            for i, s in enumerate(stamps_ns):
                vals = np.concatenate([p[i], q[i], v[i], bg[i], ba[i]])
                f.write(str(s) + "," + ",".join(f"{x:.9f}" for x in vals) + "\n")


def _read_csv_numbers(path, min_cols):
    """(stamps int64, values (N, min_cols-1)) of a EuRoC CSV; errors name file and line."""
    stamps, vals, names = [], [], []
    if not os.path.isfile(path):
        raise InputError(path, None, "file not found")
    with open(path) as f:
        for lineno, raw in enumerate(f, 1):
            s = raw.strip()
            if not s or s.startswith("#"):
                continue
            parts = [x.strip() for x in s.split(",")]
            if len(parts) < min_cols:
                raise InputError(path, lineno, f"expected {min_cols} columns, found {len(parts)}")
            try:
                stamps.append(int(parts[0]))
                vals.append([float(x) for x in parts[1:min_cols]] if min_cols > 2 else [])
            except ValueError:
                if min_cols == 2:
                    raise InputError(path, lineno, f"bad timestamp in '{s[:80]}'") from None
                raise InputError(path, lineno, f"not a number in '{s[:80]}'") from None
            names.append(parts[1] if len(parts) > 1 else "")
    return np.array(stamps, np.int64), np.array(vals, float), names


def read_asl(asl_dir):
    """Dict with cam0 stamps/files, imu stamps/gyro/accel, optional ground truth, of an ASL folder
    (the folder itself or its parent holding mav0/)."""
    mav = asl_dir if os.path.basename(os.path.normpath(asl_dir)) == "mav0" else os.path.join(asl_dir, "mav0")
    if not os.path.isdir(mav):
        raise InputError(asl_dir, None, "no mav0/ folder: not a EuRoC ASL folder")
    out = {"mav": mav}
    for cam in ("cam0", "cam1"):
        csv = os.path.join(mav, cam, "data.csv")
        if os.path.isfile(csv):
            st, _, names = _read_csv_numbers(csv, 2)
            out[cam] = {"stamps": st, "files": [os.path.join(mav, cam, "data", n) for n in names]}
    imu_csv = os.path.join(mav, "imu0", "data.csv")
    st, v, _ = _read_csv_numbers(imu_csv, 7)
    out["imu0"] = {"stamps": st, "gyro": v[:, 0:3], "accel": v[:, 3:6]}
    gt_csv = os.path.join(mav, "state_groundtruth_estimate0", "data.csv")
    if os.path.isfile(gt_csv):
        st, v, _ = _read_csv_numbers(gt_csv, 8)
        out["groundtruth"] = {"stamps": st, "p": v[:, 0:3], "q": v[:, 3:7]}
    if "cam0" not in out:
        raise InputError(os.path.join(mav, "cam0", "data.csv"), None, "file not found")
    return out

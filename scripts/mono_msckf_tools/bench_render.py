"""Render-speed benchmark of the simulator: median and p95 time per frame of the renderer alone
(EuRoC cam0 752x480, the room of a real EuRoC flight), and the frames/s that implies.

Usage: PYTHONPATH=scripts .venv/bin/python -m mono_msckf_tools.bench_render [--frames N]
       [--trajectory CSV_OR_NAME] [--texture-size S]
"""
import argparse
import os
import sys
import time

import numpy as np

from .camera import CameraModel
from .render import kernel_path
from .simulate import build_world, camera_pose
from .textures import shared_data_dir
from .trajectory import make_trajectory


def main(argv=None):
    p = argparse.ArgumentParser(prog="bench_render", description=__doc__.split("\n\n")[0])
    p.add_argument("--frames", type=int, default=200)
    p.add_argument("--trajectory", default=os.path.join(shared_data_dir(), "euroc_groundtruth",
                                                          "V1_02_medium.csv"))
    p.add_argument("--texture-size", type=int, default=2048)
    a = p.parse_args(sys.argv[1:] if argv is None else argv)
    traj, _ = make_trajectory(a.trajectory, still_s=3.0)
    cam = CameraModel.euroc_cam0()
    scene, r = build_world(traj, cam, 0, 1.5, a.texture_size)
    ts = np.linspace(3.0, traj.t_end_s, a.frames)
    Rwc, pwc = camera_pose(traj, cam, ts)
    r.render(Rwc[0], pwc[0], noise_seed=1)  # warm-up
    wall, cpu = [], []
    for i in range(a.frames):
        w0, c0 = time.perf_counter(), time.process_time()
        r.render(Rwc[i], pwc[i], noise_seed=i + 1)
        wall.append(time.perf_counter() - w0)
        cpu.append(time.process_time() - c0)
    wall, cpu = np.array(wall) * 1e3, np.array(cpu) * 1e3
    print(f"scene {scene.describe()}, renderer c++ ({kernel_path()}), "
          f"{a.frames} frames over the flight, load average {os.getloadavg()[0]:.1f} on "
          f"{os.cpu_count()} cores")
    print(f"render wall time per frame: median {np.median(wall):.1f} ms, p95 "
          f"{np.percentile(wall, 95):.1f} ms -> {1e3 / np.median(wall):.1f} frames/s")
    print(f"render CPU time per frame (all threads): median {np.median(cpu):.1f} ms, p95 "
          f"{np.percentile(cpu, 95):.1f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())

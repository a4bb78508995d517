"""scripts/simulate --time-offset-ms: an unsynchronized camera. Every image time stamp (cam0/data.csv,
the PNG names, the bag's /cam0/image_raw header stamps and record times) is X ms later than the
instant the frame was rendered at; the IMU and the ground truth keep the true clock. The same seed
with and without the offset gives the same frames, IMU and ground truth, only the image stamps
move, by exactly X ms; simulation.json carries the truth (Kalibr's timeshift_cam_imu = -X ms)."""
import json
import os

import cv2
import numpy as np
import pytest
from rosbags.rosbag1 import Reader
from rosbags.typesys import Stores, get_typestore

from conftest import run_tool

OFFSET_MS = 5
OFFSET_NS = 5_000_000
TS = get_typestore(Stores.ROS1_NOETIC)


def simulate(out, offset_ms, camera):
    run_tool("simulate", "--trajectory", "circle_yaw", "--out", out, "--duration", 2, "--still", 0.5,
             "--camera", camera, "--seed", 11, "--texture-size", 256, "--no-progress",
             "--time-offset-ms", offset_ms)
    return out


@pytest.fixture(scope="module")
def runs(tmp_path_factory, small_camera):
    base = tmp_path_factory.mktemp("time_offset")
    return (simulate(base / "sync", 0, small_camera), simulate(base / "late", OFFSET_MS, small_camera))


def cam_rows(seq):
    rows = [line.strip().split(",") for line in open(seq / "mav0/cam0/data.csv") if not line.startswith("#")]
    return np.array([int(r[0]) for r in rows], np.int64), [r[1] for r in rows]


def bag_images(seq):
    out = []
    with Reader(str(seq / "data.bag")) as rd:
        for conn, stamp, raw in rd.messages(connections=[c for c in rd.connections
                                                         if c.topic == "/cam0/image_raw"]):
            m = TS.deserialize_ros1(raw, conn.msgtype)
            out.append((stamp, m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec,
                        np.asarray(m.data).reshape(m.height, m.width)))
    return out


def test_image_stamps_move_by_the_offset_and_nothing_else(runs):
    sync, late = runs
    st0, files0 = cam_rows(sync)
    st5, files5 = cam_rows(late)
    assert len(st0) == len(st5) > 40
    # to the nanosecond, as integers (no float round trip)
    assert st5.dtype == np.int64 and np.array_equal(st5 - st0, np.full(len(st0), OFFSET_NS, np.int64))
    assert np.all(np.diff(st5) > 0)
    assert files5 == [f"{s}.png" for s in st5]
    assert sorted(os.listdir(late / "mav0/cam0/data")) == sorted(files5)
    # frame k: the same image, only its name (stamp) differs
    for k, (f0, f5) in enumerate(zip(files0, files5)):
        a = cv2.imread(str(sync / "mav0/cam0/data" / f0), cv2.IMREAD_UNCHANGED)
        b = cv2.imread(str(late / "mav0/cam0/data" / f5), cv2.IMREAD_UNCHANGED)
        assert a is not None and b is not None and np.array_equal(a, b), k
    # the IMU and the ground truth stay on the true clock: byte-identical
    for rel in ("mav0/imu0/data.csv", "mav0/state_groundtruth_estimate0/data.csv",
                "mav0/imu0/sensor.yaml", "mav0/cam0/sensor.yaml"):
        assert (sync / rel).read_bytes() == (late / rel).read_bytes(), rel
    # the stamps are not all still on IMU samples shifted by chance: the sync run's images sit on IMU
    # stamps, the late run's 5 ms after them
    imu_st = np.loadtxt(sync / "mav0/imu0/data.csv", delimiter=",", comments="#", usecols=0, dtype=np.int64)
    assert np.all(np.isin(st0, imu_st)) and np.all(np.isin(st5 - OFFSET_NS, imu_st))


def test_bag_image_stamps_and_record_times_carry_the_offset(runs):
    sync, late = runs
    b0, b5 = bag_images(sync), bag_images(late)
    st5, _ = cam_rows(late)
    assert len(b0) == len(b5) == len(st5)
    for k, ((rec0, hdr0, img0), (rec5, hdr5, img5), st) in enumerate(zip(b0, b5, st5)):
        assert rec5 == hdr5 == st, k
        assert rec5 - rec0 == OFFSET_NS and hdr5 - hdr0 == OFFSET_NS, k
        assert np.array_equal(img0, img5), k
    # the bag stays time ordered (images interleaved with the IMU by their late stamps)
    with Reader(str(late / "data.bag")) as rd:
        all_st = [s for _, s, _ in rd.messages()]
    assert all_st == sorted(all_st)


def test_simulation_json_holds_the_truth(runs):
    sync, late = runs
    s0 = json.load(open(sync / "simulation.json"))
    s5 = json.load(open(late / "simulation.json"))
    assert s0["image_stamp_delay_ns"] == 0 and s0["true_timeshift_cam_imu_s"] == 0
    assert s5["image_stamp_delay_ns"] == OFFSET_NS
    assert s5["image_stamp_delay_s"] == pytest.approx(0.005, abs=1e-15)
    assert s5["true_timeshift_cam_imu_s"] == pytest.approx(-0.005, abs=1e-15)


def test_hard_does_not_set_a_time_offset():
    from mono_msckf_tools.simulate import parse_args
    args = parse_args(["--trajectory", "figure8", "--out", "x", "--hard"])
    assert args.time_offset_ms == 0 and args.motion_blur_ms == 5.0
    args = parse_args(["--trajectory", "figure8", "--out", "x", "--hard", "--time-offset-ms", "2.5"])
    assert args.time_offset_ms == 2.5

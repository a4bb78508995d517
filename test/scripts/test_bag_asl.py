"""Test 3: the bag and the ASL folder written by scripts/simulate hold the same data, the bag opens
with Debian's rosbag (python3-rosbag under /usr/bin/python3) and `rosbag info`, and
scripts/euroc_to_bag of the ASL folder gives the same messages."""
import json
import os
import shutil
import subprocess

import cv2
import numpy as np
import pytest
from rosbags.rosbag1 import Reader
from rosbags.typesys import Stores, get_typestore

from conftest import run_tool, skip_or_fail

TS = get_typestore(Stores.ROS1_NOETIC)


@pytest.fixture(scope="module")
def sim_seq(tmp_path_factory, small_camera):
    out = tmp_path_factory.mktemp("bagseq") / "seq"
    r = run_tool("simulate", "--trajectory", "circle_yaw", "--out", out, "--duration", 3,
                 "--still", 1, "--camera", small_camera, "--seed", 7, "--texture-size", 512, "--no-progress")
    assert "data.bag" in r.stdout
    return out


def read_bag(path):
    msgs = {}
    with Reader(str(path)) as rd:
        for conn, stamp, raw in rd.messages():
            m = TS.deserialize_ros1(raw, conn.msgtype)
            msgs.setdefault(conn.topic, []).append((stamp, m, conn.msgtype))
    return msgs


def hdr_ns(m):
    return m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec


def test_bag_matches_asl_folder(sim_seq):
    mav = sim_seq / "mav0"
    msgs = read_bag(sim_seq / "data.bag")
    assert set(msgs) == {"/cam0/image_raw", "/imu0", "/groundtruth"}
    cam = np.loadtxt(mav / "cam0/data.csv", delimiter=",", comments="#", dtype=str)
    cam_st = cam[:, 0].astype(np.int64)
    imgs = msgs["/cam0/image_raw"]
    assert len(imgs) == len(cam_st) == len(os.listdir(mav / "cam0/data"))
    for (stamp, m, typ), st, fn in zip(imgs, cam_st, cam[:, 1]):
        assert typ == "sensor_msgs/msg/Image" and m.encoding == "mono8"
        assert stamp == st == hdr_ns(m)
        png = cv2.imread(str(mav / "cam0/data" / fn), cv2.IMREAD_UNCHANGED)
        assert png.dtype == np.uint8 and png.ndim == 2
        assert np.array_equal(np.asarray(m.data).reshape(m.height, m.width), png)
    imu = np.loadtxt(mav / "imu0/data.csv", delimiter=",", comments="#")
    imu_st = np.loadtxt(mav / "imu0/data.csv", delimiter=",", comments="#", usecols=0, dtype=np.int64)
    bi = msgs["/imu0"]
    assert len(bi) == len(imu)
    assert [s for s, _, _ in bi] == list(imu_st) == [hdr_ns(m) for _, m, _ in bi]
    g = np.array([[m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z] for _, m, _ in bi])
    a = np.array([[m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z] for _, m, _ in bi])
    assert np.array_equal(g, imu[:, 1:4]) and np.array_equal(a, imu[:, 4:7])
    gt = np.loadtxt(mav / "state_groundtruth_estimate0/data.csv", delimiter=",", comments="#")
    bg = msgs["/groundtruth"]
    assert len(bg) == len(gt)
    p = np.array([[m.pose.position.x, m.pose.position.y, m.pose.position.z] for _, m, _ in bg])
    q = np.array([[m.pose.orientation.w, m.pose.orientation.x, m.pose.orientation.y,
                   m.pose.orientation.z] for _, m, _ in bg])
    assert np.abs(p - gt[:, 1:4]).max() < 1e-8 and np.abs(q - gt[:, 4:8]).max() < 1e-8
    # the bag is time ordered, like a recorded one
    all_st = []
    with Reader(str(sim_seq / "data.bag")) as rd:
        all_st = [s for _, s, _ in rd.messages()]
    assert all_st == sorted(all_st)
    summary = json.load(open(sim_seq / "simulation.json"))
    print(f"\n[bag/asl] {len(imgs)} images, {len(bi)} IMU, {len(bg)} ground-truth messages agree; "
          f"render {summary['render_fps']:.0f} frames/s at 160x100")


def test_debian_rosbag_reads_the_bag(sim_seq):
    py = "/usr/bin/python3"
    if not os.path.exists(py) or subprocess.run([py, "-c", "import rosbag"], capture_output=True).returncode:
        skip_or_fail("Debian python3-rosbag not installed")
    code = ("import rosbag, sys, json\n"
            "b = rosbag.Bag(sys.argv[1])\n"
            "info = b.get_type_and_topic_info()\n"
            "out = {t: [v.msg_type, v.message_count] for t, v in info.topics.items()}\n"
            "m = next(b.read_messages(topics=['/cam0/image_raw']))\n"
            "out['first_image'] = [m.message.header.stamp.to_nsec(), m.message.width, m.message.height, m.message.encoding]\n"
            "m = next(b.read_messages(topics=['/imu0']))\n"
            "out['first_imu'] = [m.message.header.stamp.to_nsec(), m.message.angular_velocity.z]\n"
            "print(json.dumps(out))\n")
    env = dict(os.environ, PATH="/usr/bin:" + os.environ.get("PATH", ""))
    r = subprocess.run([py, "-c", code, str(sim_seq / "data.bag")], capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    cam = np.loadtxt(sim_seq / "mav0/cam0/data.csv", delimiter=",", comments="#", dtype=str)
    imu = np.loadtxt(sim_seq / "mav0/imu0/data.csv", delimiter=",", comments="#", dtype=str)
    assert out["/cam0/image_raw"] == ["sensor_msgs/Image", len(cam)]
    assert out["/imu0"] == ["sensor_msgs/Imu", len(imu)]
    assert out["/groundtruth"][0] == "geometry_msgs/PoseStamped"
    assert out["first_image"] == [int(cam[0, 0]), 160, 100, "mono8"]
    assert out["first_imu"][0] == int(imu[0, 0]) and out["first_imu"][1] == float(imu[0, 3])
    if shutil.which("rosbag", path="/usr/bin"):
        info = subprocess.run(["/usr/bin/rosbag", "info", str(sim_seq / "data.bag")],
                              capture_output=True, text=True, env=env)
        assert info.returncode == 0, info.stderr
        assert "/cam0/image_raw" in info.stdout and "sensor_msgs/Imu" in info.stdout
    print(f"\n[rosbag] Debian rosbag reads {out['/cam0/image_raw'][1]} images, {out['/imu0'][1]} IMU")


def test_euroc_to_bag_gives_the_same_messages(sim_seq, tmp_path):
    out = tmp_path / "conv.bag"
    run_tool("euroc_to_bag", sim_seq, out, "--no-progress")
    a, b = read_bag(sim_seq / "data.bag"), read_bag(out)
    assert set(a) == set(b)
    for topic in a:
        assert [s for s, _, _ in a[topic]] == [s for s, _, _ in b[topic]], topic
    for (_, ma, _), (_, mb, _) in zip(a["/cam0/image_raw"], b["/cam0/image_raw"]):
        assert np.array_equal(np.asarray(ma.data), np.asarray(mb.data))
    ga = np.array([[m.angular_velocity.x, m.linear_acceleration.z] for _, m, _ in a["/imu0"]])
    gb = np.array([[m.angular_velocity.x, m.linear_acceleration.z] for _, m, _ in b["/imu0"]])
    assert np.array_equal(ga, gb)


def test_simulation_is_deterministic(sim_seq, tmp_path, small_camera):
    out = tmp_path / "again"
    run_tool("simulate", "--trajectory", "circle_yaw", "--out", out, "--duration", 3,
             "--still", 1, "--camera", small_camera, "--seed", 7, "--texture-size", 512, "--no-progress", "--no-bag")
    for rel in ("mav0/imu0/data.csv", "mav0/state_groundtruth_estimate0/data.csv", "mav0/cam0/data.csv"):
        assert (sim_seq / rel).read_bytes() == (out / rel).read_bytes(), rel
    names = sorted(os.listdir(out / "mav0/cam0/data"))
    for n in names[::7]:
        assert (sim_seq / "mav0/cam0/data" / n).read_bytes() == (out / "mav0/cam0/data" / n).read_bytes()

#!/usr/bin/env python3
"""rostest: euroc.launch on a simulated EuRoC-format bag (scripts/simulate, 20 s of V2_01_easy's motion
after 3 s standing still), played with --clock:
  1. at 2x with a 3 s pause (SIGSTOP/SIGCONT of rosbag play) in the middle: the filter initializes
     statically during the still start, ATE (SE(3)-aligned) is below ATE_BOUND_M, odom has
     covariances, tf world->imu->cam0 and the path are published, no IMU sample is lost;
  2. the same bag again at 5x: time jumps back (as when a bag loops), the nodelets reset and
     re-initialize; IMU is never dropped; frames dropped when the CPU cannot keep up are logged
     (counted in the diagnostics), and without drops the trajectory is the same;
  3. both live trajectories agree with the offline runner's on the same bag (same algorithm);
  4. the bag started mid-way (moving, no still part): the nodelets reset on the jump back and the
     dynamic initializer (init_mode auto) starts the filter from motion; it then tracks (ATE bound).
Measured figures are printed (they go to the README)."""
import math
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
import unittest

import rospy
import yaml
import rostest
import tf2_ros
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Vector3Stamped
from nav_msgs.msg import Odometry, Path
from sensor_msgs.msg import PointCloud2
from std_srvs.srv import Trigger

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import rostest_support as rs  # noqa: E402

ATE_BOUND_M = 0.10          # 20 s rendered sequence, SE(3) alignment (measured 0.010 m offline)
LIVE_VS_OFFLINE_M = 0.01    # same algorithm, same data: they must agree (measured ~1e-9 m)
NS = "/mono_msckf"


def log(msg):
    sys.stdout.write(str(msg) + "\n")
    sys.stdout.flush()


class PipelineTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("pipeline_test", anonymous=True)
        cls.seq = rs.ensure_sim_sequence(log)
        cls.bag = os.path.join(cls.seq, "data.bag")
        cls.gt = os.path.join(cls.seq, "mav0", "state_groundtruth_estimate0", "data.csv")
        cls.odom = rs.OdomRecorder()
        cls.lock = threading.Lock()
        cls.path_len = 0
        cls.clouds = 0
        cls.diag = {}
        cls.diag_initialized_seen = False
        rospy.Subscriber(NS + "/odom", Odometry, cls.odom.callback, queue_size=1000)
        cls.imu_odom = rs.OdomRecorder()
        rospy.Subscriber(NS + "/odom_imu_rate", Odometry, cls.imu_odom.callback, queue_size=5000)
        rospy.Subscriber(NS + "/path", Path, cls.on_path, queue_size=10)
        rospy.Subscriber(NS + "/points", PointCloud2, cls.on_cloud, queue_size=10)
        rospy.Subscriber("/diagnostics", DiagnosticArray, cls.on_diag, queue_size=10)
        cls.gyro_bias = []
        rospy.Subscriber(NS + "/gyro_bias", Vector3Stamped, cls.on_gyro_bias, queue_size=1000)
        cls.tf_buffer = tf2_ros.Buffer(cache_time=rospy.Duration(60))
        cls.tf_listener = tf2_ros.TransformListener(cls.tf_buffer)
        cls.tmp = tempfile.mkdtemp(prefix="mono_msckf_rostest_")
        # The nodelets are up when their outputs are advertised.
        deadline = time.time() + 30 * rs.SLOWDOWN
        while time.time() < deadline:
            topics = [t for t, _ in rospy.get_published_topics()]
            if NS + "/odom" in topics and NS + "/features" in topics:
                break
            time.sleep(0.2)
        time.sleep(1.0)  # subscriptions connect

    @classmethod
    def on_path(cls, msg):
        with cls.lock:
            cls.path_len = len(msg.poses)

    @classmethod
    def on_cloud(cls, msg):
        with cls.lock:
            cls.clouds += 1

    @classmethod
    def on_diag(cls, msg):
        with cls.lock:
            for s in msg.status:
                if "filter" in s.name:
                    cls.diag = {kv.key: kv.value for kv in s.values}
                    cls.diag["_message"] = s.message
                    cls.diag_initialized_seen |= cls.diag.get("initialized") == "True"

    def play(self, rate, pause_at_s=None, pause_s=0.0, start_s=0.0, imu_target=None):
        # --queue: rosbag play drops messages beyond its own outgoing queue (default 100) when a
        # subscriber falls behind; 5 s of IMU at 200 Hz
        # --delay: subscribers connect before the first message (else the start of the bag is lost).
        play_rate = rate / rs.SLOWDOWN
        cmd = ["rosbag", "play", "--clock", "-q", "--queue=1000", "--delay=2", "-r", str(play_rate), "-s", str(start_s),
               self.bag]
        t0 = time.time()
        p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        if pause_at_s is not None:
            time.sleep(pause_at_s * rs.SLOWDOWN)
            p.send_signal(signal.SIGSTOP)  # paused: /clock and all topics stop
            time.sleep(pause_s)
            p.send_signal(signal.SIGCONT)
        self.assertEqual(p.wait(timeout=180 * rs.SLOWDOWN), 0, "rosbag play failed")
        # The pipeline may still work through a backlog (5x on a busy machine): wait until the
        # filter's IMU counter (diagnostics, 1 Hz) and the odometry stop moving, and the counter has
        # reached imu_target when one is given (a frame processed for seconds holds the counter
        # still with samples queued). The IMU is consumed long before the last frames when the
        # filter is slow (a sanitizer build: ~300 ms a frame); odometry of those frames arriving
        # after this returns would be counted as the next run's.
        last, stable_since = None, time.time()
        deadline = time.time() + 40.0 * rs.SLOWDOWN
        while time.time() < deadline:
            time.sleep(0.5)
            with self.lock:
                now = (self.diag.get("imu samples"), self.odom.count())
            if now != last:
                last, stable_since = now, time.time()
            elif time.time() - stable_since > 2.5 and (imu_target is None or int(now[0] or 0) >= imu_target):
                break
        log("played %s at %.3gx in %.1f s wall" % (os.path.basename(self.bag), play_rate, time.time() - t0))
        return self.odom.take()

    def run_offline(self):
        out = os.path.join(self.tmp, "offline")
        res = subprocess.run([os.path.join(rs.ROOT, "scripts", "offline"), "--input", self.bag, "--out", out,
                              "--quiet"], env=rs.without_preload(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                             universal_newlines=True)
        log(res.stdout[-1500:])
        self.assertEqual(res.returncode, 0, "offline runner failed")
        return rs.read_tum(os.path.join(out, "trajectory.tum"))

    def imu_count(self):
        with open(os.path.join(self.seq, "mav0", "imu0", "data.csv")) as f:
            return sum(1 for line in f if line.strip() and not line.startswith("#"))

    def first_image_time(self):
        with open(os.path.join(self.seq, "mav0", "cam0", "data.csv")) as f:
            for line in f:
                if not line.startswith("#"):
                    return int(line.split(",")[0]) * 1e-9
        return 0.0

    @classmethod
    def on_gyro_bias(cls, msg):
        with cls.lock:
            cls.gyro_bias.append((msg.vector.x, msg.vector.y, msg.vector.z))

    def check_gyro_bias_fed_back(self, odom_messages):
        # The back-end's gyro bias goes to the image processor (rotation prediction of the front-end).
        with self.lock:
            biases = list(self.gyro_bias)
        log("gyro_bias: %d messages, last %s" % (len(biases), biases[-1:] or "none"))
        self.assertGreater(len(biases), 0.9 * odom_messages, "gyro_bias not published with every odometry")
        self.assertTrue(all(math.isfinite(v) and abs(v) < 0.5 for b in biases for v in b), "implausible gyro bias")
        subscribers = dict(rospy.get_master().getSystemState()[2][1]).get(NS + "/gyro_bias", [])
        others = [n for n in subscribers if not n.startswith("/pipeline_test")]
        self.assertTrue(others, "nobody but the test subscribes gyro_bias (the image processor must): %s" % subscribers)

    def check_calibration_written(self):
        # msckf/write_calibration writes the estimated calibration as a Kalibr camchain and an ASL
        # sensor.yaml; the camchain must load and hold extrinsics near the configured EuRoC cam0.
        rospy.wait_for_service(NS + "/msckf/write_calibration", timeout=5.0 * rs.SLOWDOWN)
        res = rospy.ServiceProxy(NS + "/msckf/write_calibration", Trigger)()
        log("write_calibration: %s" % res.message)
        self.assertTrue(res.success, res.message)
        chain = res.message.split(",")[0]
        with open(chain) as f:
            cam = yaml.safe_load(f)["cam0"]
        T = cam["T_cam_imu"]
        R = [row[:3] for row in T[:3]]
        p_c_in_b = [-sum(R[r][k] * T[r][3] for r in range(3)) for k in range(3)]
        log("written T_cam_imu gives p_c_in_b (%.4f, %.4f, %.4f), timeshift_cam_imu %.3f ms" %
            (p_c_in_b[0], p_c_in_b[1], p_c_in_b[2], 1e3 * cam["timeshift_cam_imu"]))
        nominal = (-0.0216, -0.0647, 0.0098)
        self.assertLess(sum(abs(a - b) for a, b in zip(p_c_in_b, nominal)), 0.05)
        self.assertLess(abs(cam["timeshift_cam_imu"]), 0.005)
        # Intrinsics are estimated online: written back, and still near EuRoC cam0's after a short run.
        fx, fy, cx, cy = cam["intrinsics"]
        log("written intrinsics fx %.2f fy %.2f cx %.2f cy %.2f px" % (fx, fy, cx, cy))
        self.assertLess(abs(fx / 458.654 - 1.0), 0.02)
        self.assertLess(abs(fy / 457.296 - 1.0), 0.02)
        self.assertLess(abs(cx - 367.215) + abs(cy - 248.375), 10.0)

    def test_pipeline(self):
        t_first = self.first_image_time()

        # 1. 2x with a pause in the middle.
        live2 = self.play(2.0, pause_at_s=7.0, pause_s=3.0, imu_target=self.imu_count())
        log("2x run: %d odometry messages" % len(live2))
        self.assertGreater(len(live2), 100, "too few odometry messages at 2x")
        self.check_gyro_bias_fed_back(len(live2))
        self.check_calibration_written()
        t_init = live2[0][0] - t_first
        log("first odometry %.2f s after the first image (still start lasts %.1f s)" % (t_init, rs.SIM_STILL_S))
        self.assertLess(t_init, rs.SIM_STILL_S, "the filter did not initialize during the still start")
        last = self.odom.last
        self.assertIsNotNone(last)
        self.assertEqual(last.header.frame_id, "world")
        self.assertEqual(last.child_frame_id, "imu")
        self.assertGreater(last.pose.covariance[0], 0.0, "odom pose covariance missing")
        self.assertGreater(last.twist.covariance[0], 0.0, "odom twist covariance missing")
        with self.lock:
            path_len, clouds, diag = self.path_len, self.clouds, dict(self.diag)
        log("path: %d poses; point clouds received: %d; diagnostics: %s" % (path_len, clouds, diag))
        self.assertGreater(path_len, 0.9 * len(live2), "path not published (or too short)")
        self.assertGreater(clouds, 0, "no point cloud published")
        self.assertTrue(self.diag_initialized_seen, "diagnostics never reported an initialized filter")
        self.assertEqual(diag.get("imu dropped"), "0", "IMU samples were dropped")
        world_imu = self.tf_buffer.lookup_transform("world", "imu", rospy.Time(0), rospy.Duration(2.0))
        imu_cam = self.tf_buffer.lookup_transform("imu", "cam0", rospy.Time(0), rospy.Duration(2.0))
        t = imu_cam.transform.translation
        log("tf world->imu at %.3f; imu->cam0 translation (%.4f, %.4f, %.4f)" %
            (world_imu.header.stamp.to_sec(), t.x, t.y, t.z))
        # EuRoC cam0 sits at (-0.0216, -0.0647, 0.0098) m in the body frame (estimated online: 5 cm slack).
        self.assertLess(abs(t.x + 0.0216) + abs(t.y + 0.0647) + abs(t.z - 0.0098), 0.05)

        imu_rate = self.imu_odom.take()
        span = live2[-1][0] - live2[0][0]
        log("IMU-rate odometry: %d messages over %.1f s of image-rate odometry (%.0f Hz)" %
            (len(imu_rate), span, len(imu_rate) / max(span, 1e-9)))
        self.assertGreater(len(imu_rate), 0.9 * 200.0 * span, "odom_imu_rate not at IMU rate")

        est = os.path.join(self.tmp, "live_2x.tum")
        rs.write_tum(est, live2)
        ate = rs.evaluate_ate(est, self.gt, log)
        log("ATE (SE(3)) of the live 2x run: %.4f m (bound %.2f m)" % (ate, ATE_BOUND_M))

        # 2. 5x: the time jump back resets both nodelets; the run must repeat.
        live5 = self.play(5.0, imu_target=int(diag.get("imu samples", "0")) + self.imu_count())
        self.imu_odom.take()
        log("5x run: %d odometry messages" % len(live5))
        with self.lock:
            diag5 = dict(self.diag)
        log("diagnostics after the 5x run: %s" % diag5)
        self.assertGreaterEqual(int(diag5.get("resets", "0")), 1, "the time jump back did not reset the filter")
        self.assertEqual(diag5.get("imu dropped"), "0", "IMU samples were dropped at 5x")
        n_imu = self.imu_count()
        got2 = int(diag.get("imu samples", "0"))
        got5 = int(diag5.get("imu samples", "0")) - got2
        log("IMU samples received by the filter: 2x %d, 5x %d, in the bag %d; gaps: %s" %
            (got2, got5, n_imu, diag5.get("imu missing (gaps)")))
        self.assertEqual(got2, n_imu, "IMU samples lost at 2x")
        self.assertEqual(got5, n_imu, "IMU samples lost at 5x")
        self.assertEqual(diag5.get("imu missing (gaps)"), "0")

        # 3. Offline runner on the same bag.
        offline = self.run_offline()
        d2, n2 = rs.max_position_difference(live2, offline)
        d5, n5 = rs.max_position_difference(live5, offline)
        log("live 2x vs offline: max position difference %.3g m over %d poses (offline %d, live %d)" %
            (d2, n2, len(offline), len(live2)))
        log("live 5x vs offline: max position difference %.3g m over %d poses (live %d)" % (d5, n5, len(live5)))
        missing2 = int(diag.get("frames missing upstream", "0"))
        log("frames missing (logged) at 2x: %d" % missing2)
        if missing2 == 0:
            self.assertGreater(n2, 0.9 * len(offline))
            self.assertLess(d2, LIVE_VS_OFFLINE_M)  # nothing dropped: the same run
        else:
            # The CPU could not keep 2x (measured: 96 frames dropped upstream, logged, in a fresh root
            # sharing the cores): a different run, bounded by the ATE check below; IMU was not dropped.
            self.assertGreater(len(live2), 0.5 * len(offline), "the filter stopped at 2x")
        missing5 = int(diag5.get("frames missing upstream", "0")) - int(diag.get("frames missing upstream", "0"))
        log("frames missing (logged) at 5x: %d" % missing5)
        if missing5 == 0:
            self.assertLess(d5, LIVE_VS_OFFLINE_M)  # nothing dropped: the same run
        else:
            # This machine could not keep up: frames were dropped, and logged; IMU was not.
            self.assertGreater(len(live5), 0.3 * len(offline), "the filter stopped at 5x")

        # 4. A bag started mid-way (moving from the first message): the nodelets reset on the jump back
        # and the filter initializes from motion (2x: a dynamic attempt costs ~0.5 s of CPU).
        start_mid = rs.SIM_STILL_S + 5.0
        mid = self.play(2.0, start_s=start_mid)
        with self.lock:
            diag_mid = dict(self.diag)
        log("bag started %.0f s in: %d odometry messages; diagnostics: %s" %
            (start_mid, len(mid), diag_mid.get("_message")))
        self.assertGreater(len(mid), 100, "the filter did not start from motion")
        # All of the new timeline: a late message of the previous run would precede a jump back.
        stamps = [m[0] for m in mid]
        self.assertTrue(all(b > a for a, b in zip(stamps, stamps[1:])), "odometry of the previous run counted")
        t_mid_init = mid[0][0] - (t_first + start_mid)
        log("started mid-way: first odometry %.2f s after the first image played" % t_mid_init)
        self.assertLess(t_mid_init, 3.0, "dynamic initialization took longer than 3 s of data")
        est_mid = os.path.join(self.tmp, "live_mid.tum")
        rs.write_tum(est_mid, mid)
        ate_mid = rs.evaluate_ate(est_mid, self.gt, log)
        log("ATE (SE(3)) of the run started mid-way: %.4f m (bound %.2f m)" % (ate_mid, ATE_BOUND_M))
        self.assertLess(ate_mid, ATE_BOUND_M, "ATE of the run started mid-way above the bound")
        self.assertLess(ate, ATE_BOUND_M, "ATE above the bound")


if __name__ == "__main__":
    rostest.rosrun("mono_msckf", "pipeline", PipelineTest)

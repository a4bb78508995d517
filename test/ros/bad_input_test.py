#!/usr/bin/env python3
"""rostest: bad input over ROS never crashes the pipeline. Publishes a synthetic still scene (textured
image at 20 Hz, IMU at 200 Hz) on /cam0/image_raw and /imu0 and, in between, images with a wrong
encoding, a wrong size and a truncated buffer, IMU messages with NaN, and a timestamp jump back (as
when a bag loops). Checks that each is logged (rosout) and dropped or answered by a reset, that both
nodelets keep running (manager lists them, features keep flowing) and that the reset service works."""
import os
import sys
import threading
import time
import unittest

import rospy
import rostest
from diagnostic_msgs.msg import DiagnosticArray
from nodelet.srv import NodeletList
from rosgraph_msgs.msg import Log
from sensor_msgs.msg import Image, Imu
from std_srvs.srv import Trigger

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from ros_messages import H, W, image_msg, imu_msg, textured_image  # noqa: E402
from rostest_support import SLOWDOWN  # noqa: E402

NS = "/mono_msckf"


def log(msg):
    sys.stdout.write(str(msg) + "\n")
    sys.stdout.flush()


class BadInputTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("bad_input_test", anonymous=True)
        cls.lock = threading.Lock()
        cls.logs = []
        cls.features = 0
        cls.diag = {}
        cls.errors = []
        rospy.Subscriber("/rosout", Log, cls.on_log, queue_size=1000)
        rospy.Subscriber("/diagnostics", DiagnosticArray, cls.on_diag, queue_size=10)
        from mono_msckf.msg import ImageFeatures
        rospy.Subscriber(NS + "/features", ImageFeatures, cls.on_features, queue_size=100)
        cls.img_pub = rospy.Publisher("/cam0/image_raw", Image, queue_size=100)
        cls.imu_pub = rospy.Publisher("/imu0", Imu, queue_size=1000)
        cls.image = textured_image()
        deadline = time.time() + 30 * SLOWDOWN
        while time.time() < deadline:
            if cls.img_pub.get_num_connections() > 0 and cls.imu_pub.get_num_connections() >= 2:
                break
            time.sleep(0.2)
        time.sleep(1.0)

    @classmethod
    def on_log(cls, msg):
        with cls.lock:
            cls.logs.append(msg.msg)

    @classmethod
    def on_diag(cls, msg):
        with cls.lock:
            for s in msg.status:
                if "filter" in s.name:
                    cls.diag = {kv.key: kv.value for kv in s.values}
                    if s.level == s.ERROR:
                        cls.errors.append(s.message)

    @classmethod
    def on_features(cls, msg):
        with cls.lock:
            cls.features += 1

    def imu(self, t, nan=False):
        return imu_msg(t, nan=nan)

    def img(self, t, **kw):
        return image_msg(t, self.image, **kw)

    def stream(self, t0, seconds, bad_image=None):
        """Good IMU at 200 Hz and images at 20 Hz from t0, in real time; bad_image(k, t) may replace
        an image. Returns the time after the last sample."""
        n = int(seconds * 200)
        start = time.time()
        for k in range(n):
            t = t0 + k * 0.005
            self.imu_pub.publish(self.imu(t))
            if k % 10 == 0:
                m = bad_image(k // 10, t) if bad_image else None
                self.img_pub.publish(m if m is not None else self.img(t))
            delay = start + (k + 1) * 0.005 * SLOWDOWN - time.time()
            if delay > 0:
                time.sleep(delay)
        return t0 + n * 0.005

    def logged(self, text):
        with self.lock:
            return any(text in m for m in self.logs)

    def test_bad_input(self):
        t = rospy.Time.now().to_sec()
        t = self.stream(t, 2.0)
        with self.lock:
            f0 = self.features
        log("good stream: %d feature frames" % f0)
        self.assertGreater(f0, 20, "no features from the good stream")

        # Images with a wrong encoding, a wrong size, a truncated buffer; one 8-bit color image (accepted).
        bad = {2: lambda t: self.img(t, encoding="32FC1"),
               4: lambda t: self.img(t, width=640, height=480),
               6: lambda t: self.img(t, data=bytes(1000)),
               8: lambda t: self.img(t, encoding="bgr8", data=bytes(W * H * 3))}
        t = self.stream(t, 1.0, bad_image=lambda k, tt: bad[k](tt) if k in bad else None)
        # IMU with NaN.
        for i in range(5):
            self.imu_pub.publish(self.imu(t + 0.001 * i, nan=True))
        t = self.stream(t + 0.01, 1.0)
        # Lone wild stamps in a good stream: IMU 1000 s ahead and 2 s back, an image 1000 s ahead, an
        # image whose stamp + timeshift (-2 ms, bad_input.test) is negative: dropped, no reset.
        time.sleep(1.2 * SLOWDOWN)
        with self.lock:
            resets_before = int(self.diag.get("resets", "0"))
        self.imu_pub.publish(self.imu(t + 1000.0))
        t = self.stream(t, 0.2)
        self.imu_pub.publish(self.imu(t - 2.0))
        self.img_pub.publish(self.img(t + 1000.0))
        self.img_pub.publish(self.img(0.001))
        t = self.stream(t, 1.0)
        time.sleep(1.2 * SLOWDOWN)
        with self.lock:
            resets_wild = int(self.diag.get("resets", "0")) - resets_before
            wild = int(self.diag.get("imu wild stamps dropped", "0"))
        log("lone wild stamps: %d IMU dropped as wild, %d resets" % (wild, resets_wild))
        self.assertEqual(resets_wild, 0, "a lone wild stamp reset the filter")
        self.assertGreaterEqual(wild, 2, "the far-future / far-past IMU stamps were not dropped as wild")
        # Timestamp jump back by 10 s (a bag looping).
        t = self.stream(t - 10.0, 2.0)
        with self.lock:
            f1 = self.features
        time.sleep(1.5 * SLOWDOWN)  # diagnostics and rosout catch up
        with self.lock:
            diag = dict(self.diag)
            n_logs = len(self.logs)
        log("feature frames after the bad input: %d; rosout messages: %d" % (f1 - f0, n_logs))
        log("diagnostics: %s" % diag)

        checks = [("encoding '32FC1'", "wrong encoding"), ("is 640x480 but camera/resolution is 752x480", "wrong size"),
                  ("is malformed", "truncated image"), ("NaN", "NaN IMU"),
                  ("jumped back", "time jump back"), ("resetting the filter", "filter reset"),
                  ("front-end restarted", "front-end restart"), ("lone stamp", "wild stamp"),
                  ("is not a positive time", "negative shifted stamp"),
                  ("front-end failed on the image", "front-end exception")]
        for text, what in checks:
            log("%-20s logged: %s" % (what, self.logged(text)))
        for text, what in checks:
            self.assertTrue(self.logged(text), "%s not logged (expected a message containing '%s')" % (what, text))
        self.assertGreater(f1 - f0, 40, "features stopped after the bad input")
        self.assertGreaterEqual(int(diag.get("imu dropped", "0")), 5, "NaN IMU messages not counted as dropped")
        self.assertGreaterEqual(int(diag.get("resets", "0")), 1, "the time jump back did not reset the filter")

        # Both nodelets are still loaded, and the reset service answers.
        rospy.wait_for_service(NS + "/mono_msckf_manager/list", timeout=5.0 * SLOWDOWN)
        names = rospy.ServiceProxy(NS + "/mono_msckf_manager/list", NodeletList)().nodelets
        log("manager lists: %s" % names)
        self.assertIn(NS + "/image_processor", names)
        self.assertIn(NS + "/msckf", names)
        rospy.wait_for_service(NS + "/msckf/reset", timeout=5.0 * SLOWDOWN)
        res = rospy.ServiceProxy(NS + "/msckf/reset", Trigger)()
        log("reset service: success=%s '%s'" % (res.success, res.message))
        self.assertTrue(res.success)
        t = self.stream(t, 1.0)
        with self.lock:
            self.assertGreater(self.features, f1, "features stopped after the reset service")

    def test_z_divergence_shows_on_diagnostics(self):
        """After the still start, 0.4 s of 120 m/s^2 (as from a broken accelerometer) drive the speed
        past max_speed_m_s: the filter resets at once, and /diagnostics must still show the ERROR."""
        t = rospy.Time.now().to_sec() + 20.0  # after anything the other test published
        t = self.stream(t, 2.5)
        with self.lock:
            self.errors.clear()
        n = 80
        for k in range(n):
            self.imu_pub.publish(imu_msg(t + 0.005 * k, accel=(120.0, 0.0, 9.81)))
            if k % 10 == 0:
                self.img_pub.publish(self.img(t + 0.005 * k))
            time.sleep(0.005 * SLOWDOWN)
        t = self.stream(t + 0.005 * n, 2.5)
        with self.lock:
            errors = list(self.errors)
        log("diagnostics ERROR messages after the fault: %s" % errors[:3])
        self.assertTrue(any("diverged" in e for e in errors), "no ERROR 'diverged' on /diagnostics")


if __name__ == "__main__":
    rostest.rosrun("mono_msckf", "bad_input", BadInputTest)

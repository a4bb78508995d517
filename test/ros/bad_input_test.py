#!/usr/bin/env python3
"""rostest: bad input over ROS never crashes the pipeline. Publishes a synthetic still scene (textured
image at 20 Hz, IMU at 200 Hz) on /cam0/image_raw and /imu0 and, in between, images with a wrong
encoding, a wrong size and a truncated buffer, IMU messages with NaN, and a timestamp jump back (as
when a bag loops). Checks that each is logged (rosout) and dropped or answered by a reset, that both
nodelets keep running (manager lists them, features keep flowing) and that the reset service works."""
import math
import os
import random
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

NS = "/mono_msckf"
W, H = 752, 480


def log(msg):
    sys.stdout.write(str(msg) + "\n")
    sys.stdout.flush()


def textured_image(seed=3, block=24):
    """Random gray blocks: corners everywhere, identical in every frame (a still scene)."""
    rnd = random.Random(seed)
    cols = [[rnd.randint(20, 235) for _ in range(W // block + 1)] for _ in range(H // block + 1)]
    rows = []
    for y in range(H):
        r = cols[y // block]
        rows.append(bytes(r[x // block] for x in range(W)))
    return b"".join(rows)


class BadInputTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("bad_input_test", anonymous=True)
        cls.lock = threading.Lock()
        cls.logs = []
        cls.features = 0
        cls.diag = {}
        rospy.Subscriber("/rosout", Log, cls.on_log, queue_size=1000)
        rospy.Subscriber("/diagnostics", DiagnosticArray, cls.on_diag, queue_size=10)
        from mono_msckf.msg import ImageFeatures
        rospy.Subscriber(NS + "/features", ImageFeatures, cls.on_features, queue_size=100)
        cls.img_pub = rospy.Publisher("/cam0/image_raw", Image, queue_size=100)
        cls.imu_pub = rospy.Publisher("/imu0", Imu, queue_size=1000)
        cls.image = textured_image()
        deadline = time.time() + 30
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

    @classmethod
    def on_features(cls, msg):
        with cls.lock:
            cls.features += 1

    def imu(self, t, nan=False):
        m = Imu()
        m.header.stamp = rospy.Time.from_sec(t)
        m.header.frame_id = "imu"
        rnd = random.gauss
        m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z = (
            rnd(0, 0.002), rnd(0, 0.002), float("nan") if nan else rnd(0, 0.002))
        m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z = (
            rnd(0, 0.02), rnd(0, 0.02), 9.81 + rnd(0, 0.02))
        return m

    def img(self, t, encoding="mono8", width=W, height=H, data=None, step=None):
        m = Image()
        m.header.stamp = rospy.Time.from_sec(t)
        m.header.frame_id = "cam0"
        m.width, m.height, m.encoding = width, height, encoding
        bpp = {"mono8": 1, "bgr8": 3, "32FC1": 4}[encoding]
        m.step = step if step is not None else width * bpp
        m.data = data if data is not None else (self.image if (width, height, bpp) == (W, H, 1) else
                                                bytes(width * height * bpp))
        return m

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
            delay = start + (k + 1) * 0.005 - time.time()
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
        # Timestamp jump back by 10 s (a bag looping).
        t = self.stream(t - 10.0, 2.0)
        with self.lock:
            f1 = self.features
        time.sleep(1.5)  # diagnostics and rosout catch up
        with self.lock:
            diag = dict(self.diag)
            n_logs = len(self.logs)
        log("feature frames after the bad input: %d; rosout messages: %d" % (f1 - f0, n_logs))
        log("diagnostics: %s" % diag)

        checks = [("encoding '32FC1'", "wrong encoding"), ("is 640x480 but camera/resolution is 752x480", "wrong size"),
                  ("is malformed", "truncated image"), ("NaN", "NaN IMU"),
                  ("jumped back", "time jump back"), ("resetting the filter", "filter reset"),
                  ("front-end restarted", "front-end restart")]
        for text, what in checks:
            log("%-20s logged: %s" % (what, self.logged(text)))
        for text, what in checks:
            self.assertTrue(self.logged(text), "%s not logged (expected a message containing '%s')" % (what, text))
        self.assertGreater(f1 - f0, 40, "features stopped after the bad input")
        self.assertGreaterEqual(int(diag.get("imu dropped", "0")), 5, "NaN IMU messages not counted as dropped")
        self.assertGreaterEqual(int(diag.get("resets", "0")), 1, "the time jump back did not reset the filter")

        # Both nodelets are still loaded, and the reset service answers.
        rospy.wait_for_service(NS + "/mono_msckf_manager/list", timeout=5.0)
        names = rospy.ServiceProxy(NS + "/mono_msckf_manager/list", NodeletList)().nodelets
        log("manager lists: %s" % names)
        self.assertIn(NS + "/image_processor", names)
        self.assertIn(NS + "/msckf", names)
        rospy.wait_for_service(NS + "/msckf/reset", timeout=5.0)
        res = rospy.ServiceProxy(NS + "/msckf/reset", Trigger)()
        log("reset service: success=%s '%s'" % (res.success, res.message))
        self.assertTrue(res.success)
        t = self.stream(t, 1.0)
        with self.lock:
            self.assertGreater(self.features, f1, "features stopped after the reset service")


if __name__ == "__main__":
    rostest.rosrun("mono_msckf", "bad_input", BadInputTest)

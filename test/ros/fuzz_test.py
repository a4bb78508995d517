#!/usr/bin/env python3
"""rostest: fuzz of both nodelets over ROS. A synthetic still scene (textured image at 20 Hz, IMU at
200 Hz) with more than 10,000 mutated messages mixed into it: NaN / inf / huge IMU values,
duplicated, reordered and far-jumping stamps, bursts and gaps; images that are empty, truncated, of
the wrong size, step or encoding, black, saturated or with wild stamps. Then good data only. Checks:
both nodelets still loaded, every odometry message finite, and after the fuzz the filter initializes
(again) and tracks: odometry flows and /diagnostics says so. Counts are printed (README)."""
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
from nav_msgs.msg import Odometry
from nodelet.srv import NodeletList
from sensor_msgs.msg import Image, Imu

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from ros_messages import H, W, image_msg, imu_msg, textured_image  # noqa: E402
from rostest_support import SLOWDOWN  # noqa: E402

NS = "/mono_msckf"
MUTATED_TARGET = 10000
FUZZ_SECONDS = 12.0  # wall time over which the mutated messages are spread


def log(msg):
    sys.stdout.write(str(msg) + "\n")
    sys.stdout.flush()


def finite_odom(m):
    p, q = m.pose.pose.position, m.pose.pose.orientation
    v, w = m.twist.twist.linear, m.twist.twist.angular
    vals = [p.x, p.y, p.z, q.x, q.y, q.z, q.w, v.x, v.y, v.z, w.x, w.y, w.z]
    vals += list(m.pose.covariance) + list(m.twist.covariance)
    return all(math.isfinite(x) for x in vals)


class Mutator:
    def __init__(self, seed, still):
        self.rnd = random.Random(seed)
        self.still = still

    def imu(self, t):
        r = self.rnd
        kind = r.randrange(9)
        if kind == 0:
            return imu_msg(t, accel=(float("nan"), 0.0, 9.81), rnd=r)
        if kind == 1:
            return imu_msg(t, gyro=(float("inf"), 0.0, -float("inf")), rnd=r)
        if kind == 2:
            return imu_msg(t, accel=(1e30, -1e30, 1e30), rnd=r)
        if kind == 3:
            return imu_msg(t, rnd=r)                                   # duplicated stamp
        if kind == 4:
            return imu_msg(t - r.uniform(1e-4, 0.4), rnd=r)           # reordered / back
        if kind == 5:
            return imu_msg(t + r.choice((1, -1)) * 10 ** r.uniform(0, 8.5), rnd=r)  # far jump
        if kind == 6:
            return imu_msg(r.uniform(0.0, 1.0), rnd=r)                 # sub-second stamp
        if kind == 7:
            m = imu_msg(t, rnd=r)
            m.angular_velocity.y = float("nan")
            m.linear_acceleration.z = float("-inf")
            return m
        return imu_msg(t + r.uniform(1.0, 3.0), rnd=r)                  # seconds ahead

    def image(self, t):
        r = self.rnd
        kind = r.randrange(9)
        if kind == 0:
            return image_msg(t, self.still, width=0, height=0, data=b"")
        if kind == 1:
            return image_msg(t, self.still, data=self.still[: r.randrange(len(self.still))])  # truncated
        if kind == 2:
            w, h = r.randrange(1, 200), r.randrange(1, 200)
            return image_msg(t, self.still, width=w, height=h, data=bytes(w * h))     # wrong size
        if kind == 3:
            return image_msg(t, self.still, step=r.randrange(0, W))                    # wrong step
        if kind == 4:
            return image_msg(t, self.still, encoding=r.choice(("32FC1", "16UC1", "mono16", "yuv422")),
                             width=64, height=48)
        if kind == 5:
            return image_msg(t, self.still, data=bytes(W * H))                        # black
        if kind == 6:
            return image_msg(t, self.still, data=b"\xff" * (W * H))                   # saturated
        if kind == 7:
            return image_msg(t + r.choice((1, -1)) * 10 ** r.uniform(0, 6), self.still)  # wild stamp
        return image_msg(t, self.still, width=W, height=H - 1, data=self.still[: W * (H - 1)])


class FuzzTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("fuzz_test", anonymous=True)
        cls.lock = threading.Lock()
        cls.odom = 0
        cls.odom_bad = 0
        cls.diag = {}
        cls.diag_level = None
        rospy.Subscriber(NS + "/odom", Odometry, cls.on_odom, queue_size=1000)
        rospy.Subscriber("/diagnostics", DiagnosticArray, cls.on_diag, queue_size=10)
        cls.img_pub = rospy.Publisher("/cam0/image_raw", Image, queue_size=200)
        cls.imu_pub = rospy.Publisher("/imu0", Imu, queue_size=2000)
        cls.still = textured_image()
        deadline = time.time() + 30 * SLOWDOWN
        while time.time() < deadline:
            if cls.img_pub.get_num_connections() > 0 and cls.imu_pub.get_num_connections() >= 2:
                break
            time.sleep(0.2)
        time.sleep(1.0)

    @classmethod
    def on_odom(cls, msg):
        with cls.lock:
            cls.odom += 1
            cls.odom_bad += 0 if finite_odom(msg) else 1

    @classmethod
    def on_diag(cls, msg):
        with cls.lock:
            for s in msg.status:
                if "filter" in s.name:
                    cls.diag = {kv.key: kv.value for kv in s.values}
                    cls.diag_level = s.level

    def stream(self, t0, seconds, mutate=None):
        """Good IMU at 200 Hz and still images at 20 Hz from t0 in real time; mutate(t) publishes bad
        messages after each good IMU sample and returns how many. Returns (end time, mutated)."""
        n = int(seconds * 200)
        start = time.time()
        mutated = 0
        for k in range(n):
            t = t0 + k * 0.005
            self.imu_pub.publish(imu_msg(t))
            if k % 10 == 0:
                self.img_pub.publish(image_msg(t, self.still))
            if mutate:
                mutated += mutate(t)
            delay = start + (k + 1) * 0.005 * SLOWDOWN - time.time()
            if delay > 0:
                time.sleep(delay)
        return t0 + n * 0.005, mutated

    def test_fuzz(self):
        mut = Mutator(20261216, self.still)
        per_tick = int(math.ceil(MUTATED_TARGET / (FUZZ_SECONDS * 200)))
        counts = {"imu": 0, "image": 0}

        def mutate(t):
            n = 0
            for _ in range(per_tick):
                if mut.rnd.random() < 0.9:
                    self.imu_pub.publish(mut.imu(t))
                    counts["imu"] += 1
                else:
                    self.img_pub.publish(mut.image(t))
                    counts["image"] += 1
                n += 1
            if mut.rnd.random() < 0.002:  # a gap: good data missing for 0.1-0.5 s
                time.sleep(mut.rnd.uniform(0.1, 0.5) * SLOWDOWN)
            return n

        t = rospy.Time.now().to_sec()
        t, _ = self.stream(t, 2.5)
        t, mutated = self.stream(t, FUZZ_SECONDS, mutate)
        with self.lock:
            odom_fuzz = self.odom
        log("fuzz: %d mutated messages (%d IMU, %d images) in %.0f s among good data; odometry so far %d"
            % (mutated, counts["imu"], counts["image"], FUZZ_SECONDS, odom_fuzz))
        t, _ = self.stream(t, 5.0)
        time.sleep(1.5 * SLOWDOWN)
        with self.lock:
            odom_after = self.odom - odom_fuzz
            bad = self.odom_bad
            diag = dict(self.diag)
            level = self.diag_level
        log("after the fuzz: %d odometry messages, %d non-finite in all; diagnostics level %s: %s"
            % (odom_after, bad, level, diag))
        self.assertGreaterEqual(mutated, MUTATED_TARGET)
        rospy.wait_for_service(NS + "/mono_msckf_manager/list", timeout=5.0 * SLOWDOWN)
        names = rospy.ServiceProxy(NS + "/mono_msckf_manager/list", NodeletList)().nodelets
        self.assertIn(NS + "/image_processor", names)
        self.assertIn(NS + "/msckf", names)
        self.assertEqual(bad, 0, "non-finite odometry published")
        self.assertGreater(odom_after, 40, "no tracking on the good data after the fuzz")
        self.assertEqual(diag.get("initialized"), "True", diag)


if __name__ == "__main__":
    rostest.rosrun("mono_msckf", "fuzz", FuzzTest)

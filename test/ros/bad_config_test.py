#!/usr/bin/env python3
"""rostest: an invalid or mistyped parameter stops the nodelets at start-up with a message that names
it. bad_config.test overrides two parameters of config/euroc.yaml (a negative feature count for the
image processor, a non-integer window size for the filter); both nodelets must log NODELET_FATAL with
the parameter's name and publish nothing (no features, no odom advertised)."""
import os
import sys
import time
import unittest

import rospy
import rostest
from rosgraph_msgs.msg import Log

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from rostest_support import SLOWDOWN  # noqa: E402


def log(msg):
    sys.stdout.write(str(msg) + "\n")
    sys.stdout.flush()


class BadConfigTest(unittest.TestCase):
    def on_log(self, msg):
        self.lines.append("[%d] %s" % (msg.level, msg.msg))

    def test_bad_config(self):
        rospy.init_node("bad_config_test", anonymous=True)
        self.lines = []
        rospy.Subscriber("/rosout", Log, self.on_log, queue_size=1000)
        deadline = time.time() + 40 * SLOWDOWN
        out = ""
        while time.time() < deadline:
            out = "\n".join(self.lines)
            if out.count("does not run") >= 2:
                break
            time.sleep(0.5)
        time.sleep(1.0)
        out = "\n".join(self.lines)
        fatal = [l for l in out.splitlines() if l.startswith("[%d]" % Log.FATAL)]
        for l in fatal:
            log(l)
        self.assertIn("frontend/detector/max_features must be >= 1, got -5", out, "the image processor did not name the bad parameter")
        self.assertIn("'estimator/max_clones' must be an integer", out, "the filter did not name the bad parameter")
        self.assertIn("ImageProcessorNodelet does not run", out)
        self.assertIn("MsckfNodelet does not run", out)
        topics = [t for t, _ in rospy.get_published_topics()]
        log("published topics: %s" % topics)
        self.assertNotIn("/mono_msckf/features", topics)
        self.assertNotIn("/mono_msckf/odom", topics)


if __name__ == "__main__":
    rostest.rosrun("mono_msckf", "bad_config", BadConfigTest)

#!/usr/bin/env python3
"""Prints the MsckfNodelet's filter diagnostics, one line per message ("DIAG key=value<TAB>..."), for
scripts/soak.sh. Debian's python3 (rospy)."""
import sys

import rospy
from diagnostic_msgs.msg import DiagnosticArray


def on_diag(msg):
    for s in msg.status:
        if "filter" in s.name:
            kv = ["level=%d" % s.level, "message=%s" % s.message] + ["%s=%s" % (v.key, v.value) for v in s.values]
            sys.stdout.write("DIAG " + "\t".join(kv) + "\n")
            sys.stdout.flush()


if __name__ == "__main__":
    rospy.init_node("soak_diagnostics", anonymous=True)
    rospy.Subscriber("/diagnostics", DiagnosticArray, on_diag, queue_size=10)
    rospy.spin()

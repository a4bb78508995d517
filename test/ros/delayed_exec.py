#!/usr/bin/env python3
"""Launch prefix that starts a process late: `delayed_exec.py SECONDS PROGRAM ARGS...` sleeps, then
exec()s PROGRAM in its place (same pid, so roslaunch still watches it).

Why not `bash -c 'sleep N; exec ...'`: the sanitizer runs of scripts/test.sh preload their run time
into every process the rostests start, and bash and dash crash at start-up with ThreadSanitizer
preloaded (SIGSEGV before the first line), which made bad_config.test fail under TSan for a reason
that had nothing to do with the nodelets. Debian's Python runs fine with it."""
import os
import sys
import time

if len(sys.argv) < 3:
    sys.stderr.write("usage: delayed_exec.py SECONDS PROGRAM [ARGS...]\n")
    sys.exit(2)
time.sleep(float(sys.argv[1]))
os.execvp(sys.argv[2], sys.argv[2:])

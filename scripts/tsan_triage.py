#!/usr/bin/env python3
"""Second pass over ThreadSanitizer report files (scripts/test.sh --sanitize thread).

Why: TSan applies scripts/tsan.supp while it runs, but inside the nodelet manager it cannot name the
frames of our plugin library. They print as `<null> <null> (libmono_msckf_nodelets.so+0x...)`, so
an entry such as boost's shared_ptr deleter does not match when that deleter is inlined into our
code. This pass names those frames with addr2line, inlined frames included, and applies the same
suppression entries to the named frames: a report is suppressed when any frame of any of its stacks
contains an entry's pattern, the rule TSan itself uses for function names.

Usage: tsan_triage.py REPORT_DIR SUPPRESSIONS LIB_DIR [--residual FILE]
Prints one summary line per outcome and exits 1 when a report is left. The reports that are left
go to FILE, symbolized (default REPORT_DIR/residual.txt).
"""
import collections
import glob
import os
import re
import subprocess
import sys

FRAME = re.compile(r"\(([^()\s]+?\.so[^+()\s]*)\+(0x[0-9a-f]+)\)")
KINDS = {"data race": "race", "lock-order-inversion (potential deadlock)": "deadlock",
         "heap-use-after-free": "race", "thread leak": "thread", "signal-unsafe call inside of a signal": "signal",
         "destroy of a locked mutex": "mutex", "unlock of an unlocked mutex": "mutex"}


def load_suppressions(path):
    entries = []
    for line in open(path):
        line = line.strip()
        if line and not line.startswith("#") and ":" in line:
            kind, pattern = line.split(":", 1)
            entries.append((kind, pattern))
    return entries


def reports_of(path):
    text = open(path, errors="replace").read()
    for block in text.split("WARNING: ThreadSanitizer: ")[1:]:
        block = block.split("\n==================")[0]
        yield block


def symbolize(libs_needed, lib_dir):
    """{(module, offset): [function names, innermost inline first]} for our libraries."""
    names = {}
    for module, offsets in libs_needed.items():
        path = os.path.join(lib_dir, os.path.basename(module))
        if not os.path.exists(path):
            continue
        offsets = sorted(offsets)
        out = subprocess.run(["addr2line", "-i", "-f", "-C", "-a", "-e", path] + offsets, stdout=subprocess.PIPE,
                             stderr=subprocess.DEVNULL, universal_newlines=True).stdout.splitlines()
        # Per address: the address line, then (function, file:line) pairs, innermost inline first.
        current, body = None, []
        for line in out + ["0x0"]:
            if re.fullmatch(r"0x[0-9a-f]+", line):
                if current is not None:
                    names[(module, current)] = [fn for fn in body[0::2] if fn != "??"]
                current, body = int(line, 16), []
            else:
                body.append(line)
    return names


def main(argv):
    if len(argv) < 4:
        sys.stderr.write(__doc__)
        return 2
    report_dir, supp_path, lib_dir = argv[1], argv[2], argv[3]
    residual_path = argv[argv.index("--residual") + 1] if "--residual" in argv else os.path.join(report_dir, "residual.txt")
    entries = load_suppressions(supp_path)
    # TSan's log_path files (tsan.<pid>) and the excerpts test.sh cut from the rostest logs (in_*).
    files = sorted(f for f in glob.glob(os.path.join(report_dir, "*"))
                   if os.path.isfile(f) and os.path.basename(f).startswith(("tsan.", "in_")))
    blocks = [(f, b) for f in files for b in reports_of(f)]
    needed = collections.defaultdict(set)
    for _, b in blocks:
        for m in FRAME.finditer(b):
            if "mono_msckf" in m.group(1):
                needed[m.group(1)].add(m.group(2))
    names = symbolize(needed, lib_dir)
    matched = collections.Counter()
    left = []
    for f, b in blocks:
        kind = KINDS.get(b.split(" (pid=")[0].strip(), "other")
        frames = []
        for line in b.splitlines():
            if not re.match(r"\s+#\d+ ", line):
                continue
            frames.append(line)
            m = FRAME.search(line)
            if m and "mono_msckf" in m.group(1):
                frames.extend(names.get((m.group(1), int(m.group(2), 16)), []))
        hit = next((p for k, p in entries if k == kind and any(p in fr for fr in frames)), None)
        if hit:
            matched["%s:%s" % (kind, hit)] += 1
        else:
            left.append((f, b, frames))
    print("tsan triage: %d reports in %d files; suppressed after naming our frames: %s" %
          (len(blocks), len(files), ", ".join("%s x%d" % kv for kv in sorted(matched.items())) or "none"))
    with open(residual_path, "w") as out:
        for f, b, frames in left:
            out.write("==== %s\nWARNING: ThreadSanitizer: %s\n-- named frames:\n%s\n\n" % (f, b, "\n".join(frames)))
    if left:
        print("tsan triage: %d reports left (ours to fix): %s" % (len(left), residual_path))
        return 1
    print("tsan triage: no report left")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))

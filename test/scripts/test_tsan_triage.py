"""scripts/tsan_triage.py: TSan reports whose frames in our libraries are unnamed (`<null> <null>
(libmono_msckf_*.so+0x...)`, as the nodelet manager prints them) are named with addr2line and
checked against the suppressions. A report goes only when a named frame matches an entry."""
import os
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
TRIAGE = os.path.join(ROOT, "scripts", "tsan_triage.py")

VICTIM = r"""
namespace boost { namespace detail {
// Stands in for the shared_ptr deleter that TSan cannot name inside our plugin.
__attribute__((noinline)) void sp_counted_fake_dispose(int* p) { delete p; }
}}
namespace mono_msckf_test {
__attribute__((noinline)) void ours(int* p) { *p += 1; }
}
extern "C" void keep(int* p) { mono_msckf_test::ours(p); boost::detail::sp_counted_fake_dispose(p); }
"""

REPORT = """==================
WARNING: ThreadSanitizer: data race (pid=42)
  Write of size 8 at 0x7b0800000000 by thread T6:
    #0 operator delete(void*, unsigned long) ../../../../src/libsanitizer/tsan/tsan_new_delete.cpp:150 (libtsan.so+0x86c3d)
    #1 <null> <null> (libmono_msckf_fake.so+{addr})
    #2 ros::SubscriptionQueue::call() <null> (libroscpp.so.4d+0x150265)

  Previous read of size 4 at 0x7b0800000000 by thread T7:
    #0 <null> <null> (libmono_msckf_fake.so+{other})
    #1 ros::SubscriptionQueue::call() <null> (libroscpp.so.4d+0x150265)

SUMMARY: ThreadSanitizer: data race ../../../../src/libsanitizer/tsan/tsan_new_delete.cpp:150 in operator delete
==================
"""


def symbol_offset(lib, name):
    out = subprocess.run(["nm", "-C", lib], stdout=subprocess.PIPE, universal_newlines=True, check=True).stdout
    for line in out.splitlines():
        if line.endswith(" " + name):
            return "0x%x" % (int(line.split()[0], 16) + 1)  # inside the function, as a return address is
    raise AssertionError("%s not in %s" % (name, lib))


@pytest.fixture(scope="module")
def victim(tmp_path_factory):
    d = tmp_path_factory.mktemp("lib")
    src = d / "victim.cpp"
    src.write_text(VICTIM)
    lib = d / "libmono_msckf_fake.so"
    subprocess.run(["g++", "-shared", "-fPIC", "-O1", "-g1", str(src), "-o", str(lib)], check=True)
    return d, symbol_offset(str(lib), "boost::detail::sp_counted_fake_dispose(int*)"), \
        symbol_offset(str(lib), "mono_msckf_test::ours(int*)")


def run(report_dir, lib_dir, entries, tmp_path):
    supp = tmp_path / "supp.txt"
    supp.write_text("# test\n" + "\n".join(entries) + "\n")
    return subprocess.run([sys.executable, TRIAGE, str(report_dir), str(supp), str(lib_dir),
                           "--residual", str(tmp_path / "residual.txt")],
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, universal_newlines=True)


def write_report(d, dispose, ours):
    d.mkdir(exist_ok=True)
    (d / "tsan.42").write_text("ThreadSanitizer: Matched 3 suppressions (pid=42):\n3 race:log4cxx\n" +
                               REPORT.format(addr=dispose, other=ours))


def test_a_named_frame_matching_an_entry_suppresses_the_report(victim, tmp_path):
    lib_dir, dispose, ours = victim
    write_report(tmp_path / "r", dispose, ours)
    r = run(tmp_path / "r", lib_dir, ["race:boost::detail::sp_counted_fake"], tmp_path)
    print(r.stdout)
    assert r.returncode == 0, r.stdout
    assert "race:boost::detail::sp_counted_fake x1" in r.stdout
    assert "no report left" in r.stdout


def test_a_report_no_entry_matches_is_left_with_its_frames_named(victim, tmp_path):
    lib_dir, dispose, ours = victim
    write_report(tmp_path / "r", dispose, ours)
    r = run(tmp_path / "r", lib_dir, ["race:log4cxx", "deadlock:boost::detail::sp_counted_fake"], tmp_path)
    print(r.stdout)
    assert r.returncode == 1, r.stdout
    assert "1 reports left" in r.stdout
    residual = (tmp_path / "residual.txt").read_text()
    assert "mono_msckf_test::ours(int*)" in residual  # named by addr2line, for whoever reads it


def test_without_the_library_the_frames_stay_unnamed_and_the_report_stays(victim, tmp_path):
    _, dispose, ours = victim
    write_report(tmp_path / "r", dispose, ours)
    r = run(tmp_path / "r", tmp_path / "no_such_dir", ["race:boost::detail::sp_counted_fake"], tmp_path)
    assert r.returncode == 1, r.stdout


def test_a_log_with_only_matched_suppressions_is_clean(tmp_path):
    d = tmp_path / "r"
    d.mkdir()
    (d / "tsan.7").write_text("ThreadSanitizer: Matched 2 suppressions (pid=7):\n2 race:log4cxx\n")
    r = run(d, tmp_path, ["race:log4cxx"], tmp_path)
    assert r.returncode == 0, r.stdout
    assert "0 reports in 1 files" in r.stdout

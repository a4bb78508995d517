#!/usr/bin/env bash
# Builds and runs every test: gtest unit tests of the core (ctest), pytest for the Python tools,
# and the rostest integration tests. Does its own set-up on a fresh machine. Exits non-zero on any
# failure; the output ends with the runners' summary lines and `tests: N passed, N failed, N skipped`.
# Usage: scripts/test.sh [--no-setup] [--quick] [--sanitize address|thread]
#   --quick             skips the rostest integration tests
#   --sanitize address  builds with ASan + UBSan (MONO_MSCKF_ASAN) in build/.ws-asan and runs ctest and
#                       the rostests on that build (pytest runs no C++ of the build: not repeated)
#   --sanitize thread   builds with TSan (MONO_MSCKF_TSAN) in build/.ws-tsan without the gtests and runs
#                       the rostests (the nodelets' and the offline runner's threads) on that build
# The normal build (build/.ws) is not touched by a sanitizer run; its logs go to build/logs-asan|tsan/.
# Under CI=true a test that cannot find its data or prerequisites fails instead of skipping.
set -uo pipefail

do_setup=1; quick=0; sanitize=""
while [ $# -gt 0 ]; do
  case "$1" in
    --no-setup) do_setup=0 ;;
    --quick) quick=1 ;;
    --sanitize) shift; sanitize="${1:-}" ;;
    --sanitize=*) sanitize="${1#--sanitize=}" ;;
    *) echo "[mono_msckf] unknown option $1" >&2; exit 2 ;;
  esac
  shift
done

build_args=()
root="$(cd "$(dirname "$0")/.." && pwd)"
build_dir="${MONO_MSCKF_BUILD:-$root/build}"
case "$sanitize" in
  "") ;;
  address|thread)
    # Its own workspace and log folder (forced: a MONO_MSCKF_WS from the caller is the normal build).
    ws_name=$([ "$sanitize" = address ] && echo asan || echo tsan)
    export MONO_MSCKF_WS="$build_dir/.ws-$ws_name"
    export MONO_MSCKF_LOGS="$build_dir/logs-$ws_name"
    if [ "$sanitize" = address ]; then build_args=(-DMONO_MSCKF_ASAN=ON -DMONO_MSCKF_TSAN=OFF -DMONO_MSCKF_BUILD_TESTS=ON)
    else build_args=(-DMONO_MSCKF_TSAN=ON -DMONO_MSCKF_ASAN=OFF -DMONO_MSCKF_BUILD_TESTS=OFF); fi ;;
  *) echo "[mono_msckf] --sanitize takes address or thread, not '$sanitize'" >&2; exit 2 ;;
esac
source "$(dirname "$0")/common.sh"
mkdir -p "$MONO_MSCKF_LOGS"
t_start=$(date +%s)

if [ -z "$sanitize" ]; then
  if [ "$do_setup" = 1 ]; then
    "$MONO_MSCKF_ROOT/scripts/setup.sh" || { log "setup failed"; exit 1; }
  fi
else
  if [ "$do_setup" = 1 ]; then
    "$MONO_MSCKF_ROOT/scripts/setup.sh" --no-build || { log "setup failed"; exit 1; }
  fi
  log "sanitizer build ($sanitize) in $MONO_MSCKF_WS"
  "$MONO_MSCKF_ROOT/scripts/build.sh" "${build_args[@]}" || { log "sanitizer build failed"; exit 1; }
fi
source_ros_ws

# Sanitizer run-time options. Reports of the processes the rostests start (the nodelet manager, the
# offline runner) go to files under $san_dir, checked after the rostests; ctest prints them inline.
san_dir="$MONO_MSCKF_LOGS/sanitizer_reports"
rostest_env=()
# The rostests play their bags and stream their messages this many times slower under a sanitizer
# (test/ros/rostest_support.py): ASan + UBSan at -O1 ran the filter's tests 16-17x slower.
slowdown="${MONO_MSCKF_TEST_SLOWDOWN:-10}"
case "$sanitize" in
  address)
    export ASAN_OPTIONS="detect_leaks=1:halt_on_error=1:detect_stack_use_after_return=1:strict_init_order=1"
    export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
    # The nodelet manager (/usr/lib/nodelet/nodelet) is not instrumented and dlopen()s the plugin:
    # the ASan run time must be loaded first, so it is preloaded into every process of the rostests
    # (Python included: no leak detection there, the interpreter's exit-time leaks are not ours).
    libasan="$(gcc -print-file-name=libasan.so)"
    rostest_env=(LD_PRELOAD="$libasan" MONO_MSCKF_TEST_SLOWDOWN="$slowdown"
                 ASAN_OPTIONS="detect_leaks=0:halt_on_error=1:log_path=$san_dir/asan"
                 UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1:log_path=$san_dir/ubsan") ;;
  thread)
    # scripts/tsan.supp: races and lock-order inversions inside uninstrumented ROS code only; why, and
    # the triage that justified each entry, is in the file. The counts of what matched are printed.
    tsan_common="halt_on_error=0:second_deadlock_stack=1:history_size=4:suppressions=$MONO_MSCKF_ROOT/scripts/tsan.supp"
    export TSAN_OPTIONS="$tsan_common"
    libtsan="$(gcc -print-file-name=libtsan.so)"
    rostest_env=(LD_PRELOAD="$libtsan" MONO_MSCKF_TEST_SLOWDOWN="$slowdown"
                 TSAN_OPTIONS="$tsan_common:print_suppressions=1:log_path=$san_dir/tsan") ;;
esac

# The rostests import these through Debian's python3; a missing one is a set-up bug, said plainly here
# instead of as a ModuleNotFoundError deep in a rostest log.
if [ "$quick" = 0 ]; then
  for mod in rospy rostest tf2_ros yaml diagnostic_msgs.msg nodelet.srv std_srvs.srv nav_msgs.msg \
             sensor_msgs.msg geometry_msgs.msg rosgraph_msgs.msg mono_msckf.msg; do
    /usr/bin/python3 -c "import $mod" 2>/dev/null || { log "python module $mod missing for the rostests (scripts/setup.sh must install it)"; exit 1; }
  done
fi

summary=()
status=0
passed=0
failed=0
skipped=0

# The TSan build has no gtests (MONO_MSCKF_BUILD_TESTS=OFF): the core is single-threaded; the threads
# are the nodelets' and the offline runner's, which the rostests drive.
if [ "$sanitize" = thread ]; then
  summary+=("ctest: not built under TSan (single-threaded core tests); the rostests below are the TSan run")
else
  log "gtest (ctest) on the core${sanitize:+ ($sanitize sanitizer)}"
  ctest_log="$MONO_MSCKF_LOGS/ctest.log"
  # --no-tests=error: a build that registered no test is a failure, not "0 tests, all passed". CMake
  # before 3.17 (Ubuntu 20.04 has 3.16) lacks the flag: there the "No tests were found" line decides.
  no_tests_flag=()
  ctest_version=$(ctest --version | head -1 | grep -oE '[0-9]+\.[0-9]+' | head -1)
  if printf '3.17\n%s\n' "$ctest_version" | sort -V -C; then no_tests_flag=(--no-tests=error); fi
  ( cd "$MONO_MSCKF_WS/build/mono_msckf" 2>/dev/null || cd "$MONO_MSCKF_WS/build"
    # Sanitizer runs take 10-30x the normal time (ASan + UBSan at -O1: test_estimator_intrinsics 92 s ->
    # 43 min on a loaded 2-core machine), so their tests run in parallel, with a longer timeout.
    ctest --output-on-failure "${no_tests_flag[@]}" ${sanitize:+-j"$(nproc)"} \
      --timeout "$([ -n "$sanitize" ] && echo 5400 || echo 900)" ) 2>&1 | tee "$ctest_log"
  ctest_rc=${PIPESTATUS[0]}
  grep -q 'No tests were found' "$ctest_log" && ctest_rc=1
  [ "$ctest_rc" = 0 ] || status=1
  summary+=("ctest: $(grep -E 'tests passed|tests failed|No tests were found' "$ctest_log" | tail -1)")
  ct_total=$(grep -oE 'out of [0-9]+' "$ctest_log" | tail -1 | grep -oE '[0-9]+' || echo 0)
  ct_failed=$(grep -oE '[0-9]+ tests failed' "$ctest_log" | tail -1 | grep -oE '^[0-9]+' || echo 0)
  # Skipped binaries (their tests called GTEST_SKIP, none failed) are listed under "did not run".
  ct_skipped=$(grep -cE '^[[:space:]]*[0-9]+ - .* \(Skipped\)$' "$ctest_log" || true)
  [ "$ctest_rc" = 0 ] || [ "${ct_failed:-0}" -gt 0 ] || ct_failed=1
  passed=$((passed + ${ct_total:-0} - ${ct_failed:-0} - ${ct_skipped:-0}))
  failed=$((failed + ${ct_failed:-0})); skipped=$((skipped + ${ct_skipped:-0}))
  [ "${ct_skipped:-0}" = 0 ] || summary+=("ctest: ${ct_skipped} test binaries skipped (see 'did not run' above)")
fi

if [ -z "$sanitize" ] && [ -d "$MONO_MSCKF_ROOT/test/scripts" ] && ls "$MONO_MSCKF_ROOT"/test/scripts/test_*.py >/dev/null 2>&1; then
  log "pytest on scripts/"
  pytest_log="$MONO_MSCKF_LOGS/pytest.log"
  "$MONO_MSCKF_VENV/bin/python" -m pytest -q -rs "$MONO_MSCKF_ROOT/test/scripts" 2>&1 | tee "$pytest_log"
  py_rc=${PIPESTATUS[0]}
  [ "$py_rc" = 0 ] || status=1
  summary+=("pytest: $(tail -1 "$pytest_log")")
  py_passed=$(tail -1 "$pytest_log" | grep -oE '[0-9]+ passed' | grep -oE '[0-9]+' || echo 0)
  py_failed=$(tail -1 "$pytest_log" | grep -oE '[0-9]+ (failed|errors?)' | grep -oE '[0-9]+' | awk '{s+=$1} END {print s+0}')
  py_skipped=$(tail -1 "$pytest_log" | grep -oE '[0-9]+ skipped' | grep -oE '[0-9]+' || echo 0)
  [ "$py_rc" = 0 ] || [ "${py_failed:-0}" -gt 0 ] || py_failed=1
  passed=$((passed + ${py_passed:-0})); failed=$((failed + ${py_failed:-0})); skipped=$((skipped + ${py_skipped:-0}))
fi

if [ "$quick" = 0 ] && ls "$MONO_MSCKF_ROOT"/test/ros/*.test >/dev/null 2>&1; then
  log "rostest integration tests${sanitize:+ ($sanitize sanitizer)}"
  rm -rf "$san_dir"; mkdir -p "$san_dir"
  for t in "$MONO_MSCKF_ROOT"/test/ros/*.test; do
    rt_log="$MONO_MSCKF_LOGS/rostest_$(basename "$t" .test).log"
    env "${rostest_env[@]}" rostest --text "$t" 2>&1 | tee "$rt_log"
    rc=${PIPESTATUS[0]}
    # rostest can exit 0 with a failed test: trust its RESULT line too.
    grep -q 'RESULT: SUCCESS' "$rt_log" && ! grep -q 'RESULT: FAIL' "$rt_log" || rc=1
    if [ "$rc" = 0 ]; then passed=$((passed + 1)); else status=1; failed=$((failed + 1)); fi
    summary+=("rostest $(basename "$t"): $(grep -oE 'RESULT: [A-Z]+' "$rt_log" | tail -1) rc=$rc")
  done
  if [ -n "$sanitize" ]; then
    # UBSan in a process it was not preloaded into (the plugin links it) may print to the
    # process's stderr, i.e. the rostest log, instead of log_path: those count as reports too.
    grep -l -E "runtime error:|ERROR: AddressSanitizer|WARNING: ThreadSanitizer" "$MONO_MSCKF_LOGS"/rostest_*.log \
      2>/dev/null | while read -r f; do
        grep -A 30 -E "runtime error:|ERROR: AddressSanitizer|WARNING: ThreadSanitizer" "$f" > "$san_dir/in_$(basename "$f")"
      done
    if [ "$sanitize" = thread ]; then
      # A TSan log that only lists the suppressions it matched is not a report; its counts go to the summary.
      suppressed=$(cat "$san_dir"/tsan.* 2>/dev/null | awk '/^ThreadSanitizer: Matched/ {on=1; next}
        on && /^ *[0-9]+ (race|deadlock|signal|mutex|thread|called_from_lib):/ {n[$2]+=$1; next} {on=0}
        END {for (k in n) printf "%s%s x%d", (c++ ? ", " : ""), k, n[k]}')
      [ -z "$suppressed" ] || summary+=("$sanitize sanitizer: suppressed by TSan (scripts/tsan.supp, ROS-internal): $suppressed")
      # TSan cannot name our plugin's frames inside the nodelet manager: the triage names them with
      # addr2line and applies the same suppressions; what it leaves is ours (scripts/tsan_triage.py).
      triage=$(/usr/bin/python3 "$MONO_MSCKF_ROOT/scripts/tsan_triage.py" "$san_dir" "$MONO_MSCKF_ROOT/scripts/tsan.supp" \
               "$MONO_MSCKF_WS/devel/lib" --residual "$MONO_MSCKF_LOGS/tsan_residual.txt")
      triage_rc=$?
      echo "$triage"
      while IFS= read -r line; do summary+=("$sanitize sanitizer: $line"); done <<< "$triage"
      reports=""
      [ "$triage_rc" = 0 ] || reports="$MONO_MSCKF_LOGS/tsan_residual.txt"
    else
      reports=$(find "$san_dir" -type f -size +0 2>/dev/null | sort)
    fi
    if [ -n "$reports" ]; then
      status=1; failed=$((failed + 1))
      summary+=("$sanitize sanitizer: reports from the rostest processes: $(echo "$reports" | tr '\n' ' ')")
      for f in $reports; do echo "==== $f"; head -n 80 "$f"; done
    else
      summary+=("$sanitize sanitizer: no report from the rostest processes")
    fi
  fi
fi

echo
echo "==== test summary${sanitize:+ ($sanitize sanitizer)} ===="
for line in "${summary[@]}"; do echo "$line"; done
echo "wall time: $(( $(date +%s) - t_start )) s"
[ "$status" = 0 ] && echo "ALL TESTS PASSED" || echo "SOME TESTS FAILED"
echo "tests: $passed passed, $failed failed, $skipped skipped${sanitize:+ ($sanitize sanitizer)}"
exit "$status"

#!/usr/bin/env bash
# Builds and runs every test: gtest unit tests of the core (ctest), pytest for the Python tools,
# and the rostest integration tests. Does its own set-up on a fresh machine. Exits non-zero on any
# failure; the output ends with the runners' summary lines.
# Usage: scripts/test.sh [--no-setup] [--quick]   (--quick skips the rostest integration tests)
set -uo pipefail
source "$(dirname "$0")/common.sh"

do_setup=1; quick=0
for arg in "$@"; do
  case "$arg" in
    --no-setup) do_setup=0 ;;
    --quick) quick=1 ;;
    *) log "unknown option $arg"; exit 2 ;;
  esac
done

if [ "$do_setup" = 1 ]; then
  "$MONO_MSCKF_ROOT/scripts/setup.sh" || { log "setup failed"; exit 1; }
fi
source_ros_ws

# The rostests import these through Debian's python3; a missing one is a set-up bug, said plainly here
# instead of as a ModuleNotFoundError deep in a rostest log.
if [ "$quick" = 0 ]; then
  for mod in rospy rostest tf2_ros diagnostic_msgs.msg nodelet.srv std_srvs.srv nav_msgs.msg \
             sensor_msgs.msg rosgraph_msgs.msg mono_msckf.msg; do
    /usr/bin/python3 -c "import $mod" 2>/dev/null || { log "python module $mod missing for the rostests (scripts/setup.sh must install it)"; exit 1; }
  done
fi

summary=()
status=0
passed=0
failed=0

log "gtest (ctest) on the core"
ctest_log="$MONO_MSCKF_BUILD/ctest.log"
( cd "$MONO_MSCKF_WS/build/mono_msckf" 2>/dev/null || cd "$MONO_MSCKF_WS/build"; ctest --output-on-failure --timeout 900 ) 2>&1 | tee "$ctest_log"
ctest_rc=${PIPESTATUS[0]}
[ "$ctest_rc" = 0 ] || status=1
summary+=("ctest: $(grep -E 'tests passed|tests failed' "$ctest_log" | tail -1)")
ct_total=$(grep -oE 'out of [0-9]+' "$ctest_log" | tail -1 | grep -oE '[0-9]+' || echo 0)
ct_failed=$(grep -oE '[0-9]+ tests failed' "$ctest_log" | tail -1 | grep -oE '^[0-9]+' || echo 0)
[ "$ctest_rc" = 0 ] || [ "${ct_failed:-0}" -gt 0 ] || ct_failed=1
passed=$((passed + ${ct_total:-0} - ${ct_failed:-0})); failed=$((failed + ${ct_failed:-0}))

if [ -d "$MONO_MSCKF_ROOT/test/scripts" ] && ls "$MONO_MSCKF_ROOT"/test/scripts/test_*.py >/dev/null 2>&1; then
  log "pytest on scripts/"
  pytest_log="$MONO_MSCKF_BUILD/pytest.log"
  "$MONO_MSCKF_VENV/bin/python" -m pytest -q "$MONO_MSCKF_ROOT/test/scripts" 2>&1 | tee "$pytest_log"
  py_rc=${PIPESTATUS[0]}
  [ "$py_rc" = 0 ] || status=1
  summary+=("pytest: $(tail -1 "$pytest_log")")
  py_passed=$(tail -1 "$pytest_log" | grep -oE '[0-9]+ passed' | grep -oE '[0-9]+' || echo 0)
  py_failed=$(tail -1 "$pytest_log" | grep -oE '[0-9]+ (failed|error)' | grep -oE '[0-9]+' | awk '{s+=$1} END {print s+0}')
  [ "$py_rc" = 0 ] || [ "${py_failed:-0}" -gt 0 ] || py_failed=1
  passed=$((passed + ${py_passed:-0})); failed=$((failed + ${py_failed:-0}))
fi

if [ "$quick" = 0 ] && ls "$MONO_MSCKF_ROOT"/test/ros/*.test >/dev/null 2>&1; then
  log "rostest integration tests"
  for t in "$MONO_MSCKF_ROOT"/test/ros/*.test; do
    rt_log="$MONO_MSCKF_BUILD/rostest_$(basename "$t" .test).log"
    rostest --text "$t" 2>&1 | tee "$rt_log"
    rc=${PIPESTATUS[0]}
    # rostest can exit 0 with a failed test: trust its RESULT line too.
    grep -q 'RESULT: SUCCESS' "$rt_log" && ! grep -q 'RESULT: FAIL' "$rt_log" || rc=1
    if [ "$rc" = 0 ]; then passed=$((passed + 1)); else status=1; failed=$((failed + 1)); fi
    summary+=("rostest $(basename "$t"): $(grep -oE 'RESULT: [A-Z]+' "$rt_log" | tail -1) rc=$rc")
  done
fi

echo
echo "==== test summary ===="
for line in "${summary[@]}"; do echo "$line"; done
[ "$status" = 0 ] && echo "ALL TESTS PASSED" || echo "SOME TESTS FAILED"
echo "tests: $passed passed, $failed failed"
exit "$status"

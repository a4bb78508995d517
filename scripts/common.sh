# Shared by the scripts in scripts/: paths and the ROS environment. Source it, do not run it.
# Debian's ROS tools need Debian's python3, not a pyenv/conda one that may shadow it.
MONO_MSCKF_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
MONO_MSCKF_BUILD="${MONO_MSCKF_BUILD:-$MONO_MSCKF_ROOT/build}"
# Hidden, so that roslaunch/roslib, which walk the package folder following links, do not find the
# package a second time through the workspace's src/mono_msckf link back to this repository.
# MONO_MSCKF_WS chooses another workspace (the sanitizer builds of scripts/test.sh: build/.ws-asan,
# build/.ws-tsan); keep it hidden (a dot name) under build/ for the same reason.
MONO_MSCKF_WS="${MONO_MSCKF_WS:-$MONO_MSCKF_BUILD/.ws}"
# Where build.sh and test.sh write their logs (build.log, ctest.log, ...).
MONO_MSCKF_LOGS="${MONO_MSCKF_LOGS:-$MONO_MSCKF_BUILD}"
MONO_MSCKF_PKG_BUILD="$MONO_MSCKF_WS/build/mono_msckf"   # tests/ and bench/ binaries live here
MONO_MSCKF_VENV="${MONO_MSCKF_VENV:-$MONO_MSCKF_ROOT/.venv}"
export PATH="/usr/bin:/bin:/usr/sbin:/sbin:$PATH"

# On Ubuntu 20.04 ROS Noetic lives in /opt/ros/noetic; Debian's ROS is in /usr already.
if [ -f /opt/ros/noetic/setup.bash ] && [ -z "${ROS_DISTRO:-}" ]; then
  set +u
  # shellcheck disable=SC1091
  source /opt/ros/noetic/setup.bash
  set -u
fi

log() { printf '[mono_msckf] %s\n' "$*" >&2; }

# Sources the catkin devel space (ROS_PACKAGE_PATH, plugin paths) if it was built.
source_ros_ws() {
  if [ -f "$MONO_MSCKF_WS/devel/setup.bash" ]; then
    set +u
    # shellcheck disable=SC1091
    source "$MONO_MSCKF_WS/devel/setup.bash"
    set -u
  fi
}

#!/usr/bin/env bash
# One-command set-up on a fresh Debian 12 (or Ubuntu 20.04 + ROS Noetic) machine:
# system packages (apt, idempotent), the Python venv for scripts/, and the catkin build.
# Usage: scripts/setup.sh [--no-apt] [--no-venv] [--no-build]
set -euo pipefail
source "$(dirname "$0")/common.sh"

do_apt=1; do_venv=1; do_build=1
for arg in "$@"; do
  case "$arg" in
    --no-apt) do_apt=0 ;;
    --no-venv) do_venv=0 ;;
    --no-build) do_build=0 ;;
    -h|--help) sed -n 2,4p "$0"; exit 0 ;;
    *) log "unknown option $arg"; exit 2 ;;
  esac
done

SUDO=""
if [ "$(id -u)" != 0 ]; then SUDO="sudo"; fi

# Debian 12 names; on Ubuntu 20.04 the ROS ones come from ROS Noetic (ros-noetic-*), see README.
APT_PACKAGES=(
  build-essential cmake pkg-config git
  ros-base-dev catkin libnodelet-dev libtf2-ros-dev libcv-bridge-dev libimage-transport-dev
  librosbag-dev libdiagnostic-updater-dev python3-rostest python3-rosbag python3-sensor-msgs
  libstd-srvs-dev libnav-msgs-dev libdiagnostic-msgs-dev libgeometry-msgs-dev libsensor-msgs-dev
  python3-nav-msgs python3-geometry-msgs python3-std-msgs
  rviz libsuitesparse-dev libeigen3-dev libopencv-dev libgtest-dev
  libtf2-geometry-msgs-dev python3-roslaunch python3-tf2-ros
  python3-rospy python3-diagnostic-msgs python3-nodelet python3-std-srvs python3-rosgraph-msgs
  libyaml-cpp-dev libboost-math-dev libdeflate-dev
  xvfb imagemagick python3-venv python3-pip python3-yaml
)

# Ubuntu 20.04 + ROS Noetic (packages from the ROS apt repository, which must already be set up).
if grep -q 'VERSION_CODENAME=focal' /etc/os-release 2>/dev/null; then
  APT_PACKAGES=(
    build-essential cmake pkg-config git
    ros-noetic-ros-base ros-noetic-nodelet ros-noetic-tf2-ros ros-noetic-cv-bridge
    ros-noetic-image-transport ros-noetic-rosbag ros-noetic-diagnostic-updater ros-noetic-rostest
    ros-noetic-std-srvs ros-noetic-nav-msgs ros-noetic-tf2-geometry-msgs ros-noetic-rviz
    ros-noetic-diagnostic-msgs ros-noetic-rospy ros-noetic-tf2-ros
    libyaml-cpp-dev libboost-dev libsuitesparse-dev libeigen3-dev libopencv-dev libgtest-dev libdeflate-dev
    xvfb imagemagick python3-venv python3-pip python3-yaml
  )
fi

if [ "$do_apt" = 1 ]; then
  missing=()
  for p in "${APT_PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if [ "${#missing[@]}" -gt 0 ]; then
    log "apt: installing ${missing[*]}"
    $SUDO apt-get update -q
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
  else
    log "apt: all ${#APT_PACKAGES[@]} system packages already installed"
  fi
fi

if [ "$do_venv" = 1 ]; then
  req="$MONO_MSCKF_ROOT/scripts/requirements.txt"
  stamp="$MONO_MSCKF_VENV/.requirements.sha"
  want="$(sha1sum "$req" | cut -d' ' -f1)"
  if [ ! -x "$MONO_MSCKF_VENV/bin/python" ]; then
    log "venv: creating $MONO_MSCKF_VENV with /usr/bin/python3"
    /usr/bin/python3 -m venv "$MONO_MSCKF_VENV"
  fi
  if [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
    log "venv: installing pinned requirements from scripts/requirements.txt"
    "$MONO_MSCKF_VENV/bin/python" -m pip install -q --upgrade pip
    "$MONO_MSCKF_VENV/bin/python" -m pip install -q -r "$req"
    echo "$want" > "$stamp"
  else
    log "venv: requirements up to date"
  fi
fi

if [ "$do_build" = 1 ]; then
  "$MONO_MSCKF_ROOT/scripts/build.sh"
fi
log "setup done"

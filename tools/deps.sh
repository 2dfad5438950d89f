#!/usr/bin/env bash
# Installs what gestalt needs to build, test and benchmark on Debian 12 (run as root or via sudo).
set -euo pipefail
SUDO=""
if [ "$(id -u)" != 0 ]; then SUDO=sudo; fi
pkgs=(cmake g++ make git libeigen3-dev libnanoflann-dev catch2 libopencv-dev libbenchmark-dev clang libclang-rt-14-dev clang-format
  pybind11-dev python3-dev python3-numpy python3-pytest python3-distributed python3-open3d
  libsensor-msgs-dev libroscpp-dev libvisualization-msgs-dev libpcl-dev libsvm-dev chromium fonts-dejavu-core doxygen)
missing=()
for p in "${pkgs[@]}"; do dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p"); done
if [ ${#missing[@]} -gt 0 ]; then
  echo "deps: installing ${missing[*]}"
  $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
else
  echo "deps: all present"
fi

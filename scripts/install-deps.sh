#!/usr/bin/env bash
# Installs every Debian 12 package that building and testing dsag needs.
# Idempotent: safe to run again; apt-get skips what is already installed.
set -euo pipefail

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi

PACKAGES=(
  # toolchain
  build-essential cmake ninja-build pkg-config git
  clang libclang-rt-14-dev clang-format
  # libraries (DESIGN.md, "Real components")
  libeigen3-dev libceres-dev libhdf5-dev libtbb-dev libcli11-dev
  libopencv-dev libgif-dev
  libtorch-dev libopenblas-dev libgloo-dev
  libyaml-cpp-dev libspdlog-dev libfmt-dev nlohmann-json3-dev zlib1g-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  # interop tests only: the real producers of the files we read
  python3 python3-numpy python3-joblib python3-h5py python3-scipy python3-torch
)

export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update
$SUDO apt-get install -y --no-install-recommends "${PACKAGES[@]}"

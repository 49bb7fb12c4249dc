#!/bin/bash
# Set-up shared by the two README commands: install the Debian 12 packages volmem needs (only those
# missing), then configure and build into build/ (binaries in build/bin/).
#   VOLMEM_BUILD_DIR   build directory (default: build)
#   VOLMEM_CMAKE_ARGS  extra arguments for cmake's configure step
#   VOLMEM_SETUP_FUZZ=1      also install clang and the libFuzzer runtime (scripts/fuzz.sh, .ci/run)
#   VOLMEM_SETUP_NO_BUILD=1  install the packages only (no configure, no build)
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(
  build-essential cmake ninja-build pkg-config ccache
  libprotobuf-dev protobuf-compiler libzstd-dev libcli11-dev libgtest-dev libgmock-dev libbenchmark-dev
  libpng-dev zlib1g-dev libxxhash-dev libnifti2-dev libteem-dev
  libvolpack1-dev                   # brainsmall.den, the real MRI head the tests and docs use
  gnuplot-nox                       # analysis plots
  jq                                # report inspection in scripts and acceptance checks
  parallel                          # GNU parallel: runs analysis sweep --emit-jobs lines (tests/analysis/sweep_jobs_test.sh)
  python3 python3-protobuf python3-zstandard python3-numpy   # python/ trace reader and its tests
  python3-venv python3-pip python3-setuptools                 # pip install ./python (interop_python_install)
)
if [ "${VOLMEM_SETUP_FUZZ:-0}" = 1 ]; then
  packages+=(clang libclang-rt-dev)  # Debian 12: clang 14 and its compiler-rt (libFuzzer, ASan, UBSan)
fi
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -q
  apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

[ "${VOLMEM_SETUP_NO_BUILD:-0}" = 1 ] && exit 0
build=${VOLMEM_BUILD_DIR:-build}
# shellcheck disable=SC2086
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release ${VOLMEM_CMAKE_ARGS:-}
cmake --build "$build" -j"$(nproc)"

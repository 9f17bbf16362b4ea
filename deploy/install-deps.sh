#!/usr/bin/env bash
# Installs every Debian 12 package the build, the tests and the demo need. Idempotent: packages
# already present are skipped, so a second run costs a dpkg query and nothing else.
set -euo pipefail

packages=(
  # toolchain
  build-essential cmake ninja-build pkg-config ccache git ca-certificates
  # libraries (design.md: Qt 5 because Debian's VTK 9 Qt module is built on it)
  qtbase5-dev libqt5charts5-dev libqt5opengl5-dev
  libvtk9-dev libvtk9-qt-dev
  libopencv-dev libeigen3-dev libnanoflann-dev
  libboost-dev libboost-system-dev
  libprotobuf-dev protobuf-compiler
  libsqlite3-dev libssl-dev libcli11-dev libspdlog-dev libfmt-dev
  # TLS: OpenSSL 3's library (libssl-dev, above) and its tool, which deploy/pki/make-dev-pki.sh runs
  openssl
  # tests and benchmarks
  libgtest-dev libgmock-dev libbenchmark-dev
  # fuzzing (deploy/fuzz.sh): clang with libFuzzer's runtime, llvm-symbolizer for the reports
  clang libclang-rt-14-dev llvm
  # GUI tests and the console under a virtual display
  xvfb xauth libgl1-mesa-dri
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi

sudo=""
if [ "$(id -u)" != 0 ]; then
  command -v sudo >/dev/null || { echo "install-deps: need root or sudo to install: ${missing[*]}" >&2; exit 1; }
  sudo=sudo
fi
echo "install-deps: installing ${#missing[@]} packages: ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -q
$sudo apt-get install -y -q --no-install-recommends "${missing[@]}"

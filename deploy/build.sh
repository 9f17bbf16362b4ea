#!/usr/bin/env bash
# Configures and builds Release into build/; every executable lands in build/bin/.
# Uses ccache when it is installed. Extra arguments go to CMake's configure step.
set -euo pipefail
cd "$(dirname "$0")/.."

usage() {
  cat <<'USAGE'
usage: deploy/build.sh [--sanitize] [CMAKE_ARGS...]

Configures and builds Release with Ninja (and ccache when installed); binaries land in build/bin/.

  --sanitize   build with AddressSanitizer and UndefinedBehaviorSanitizer into build-asan/
               instead (no benchmarks); any UB report aborts. Run the tests there with
               `cd build-asan && ctest --parallel 2` (docs/security.md, "Fuzzing and sanitizers").
  -h, --help   this text

Other arguments go to CMake's configure step, e.g. -DROVER_BUILD_GUI=OFF.
USAGE
}

dir=build
config=()
args=()
for a in "$@"; do
  case "$a" in
    --sanitize) dir=build-asan; config=(-DROVER_SANITIZE=ON -DROVER_BUILD_BENCH=OFF) ;;
    -h|--help) usage; exit 0 ;;
    *) args+=("$a") ;;
  esac
done

launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
start=$(date +%s)
cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=Release "${launcher[@]}" "${config[@]}" "${args[@]}" >/dev/null
cmake --build "$dir" --parallel "$(nproc)"
echo "build: done in $(( $(date +%s) - start )) s; binaries in $dir/bin/"

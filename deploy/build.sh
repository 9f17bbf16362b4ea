#!/usr/bin/env bash
# Configures and builds Release into build/; every executable lands in build/bin/.
# Uses ccache when it is installed. Extra arguments go to CMake's configure step.
set -euo pipefail
cd "$(dirname "$0")/.."

launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
start=$(date +%s)
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release "${launcher[@]}" "$@" >/dev/null
cmake --build build --parallel "$(nproc)"
echo "build: done in $(( $(date +%s) - start )) s; binaries in build/bin/"

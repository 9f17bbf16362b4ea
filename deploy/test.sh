#!/usr/bin/env bash
# The README's test command: installs what is missing, builds, and runs every test with ctest
# (the console's tests run under Xvfb by themselves). Extra arguments go to ctest, e.g. -R gui.
set -euo pipefail
cd "$(dirname "$0")/.."

./deploy/install-deps.sh
./deploy/build.sh
cd build
ctest --output-on-failure --parallel "$(nproc)" --timeout 600 "$@"

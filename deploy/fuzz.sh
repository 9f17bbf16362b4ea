#!/usr/bin/env bash
# Builds the libFuzzer harnesses of tests/fuzz with clang (ASan + UBSan) into build-fuzz/ and runs
# each for SECONDS (default 60), one after another at the lowest priority. New inputs go to
# build-fuzz/corpus/NAME (the checked-in seeds in tests/fuzz/corpus/NAME are read, never written);
# a crash, leak, UB report or timeout leaves its input in build-fuzz/artifacts/NAME/ and makes the
# script exit 1. Prints the executions of each harness and their total.
set -euo pipefail
cd "$(dirname "$0")/.."

usage() {
  cat <<'USAGE'
usage: deploy/fuzz.sh [SECONDS] [HARNESS...]

Builds the fuzz harnesses with clang into build-fuzz/ and runs each for SECONDS (default 60).
Harnesses: frame_decoder session options world ply_reader calibration_yaml (default: all).
A finding's input lands in build-fuzz/artifacts/HARNESS/; copy it into tests/fuzz/corpus/HARNESS/
once fixed, so the ctest replay (fuzz_replay.HARNESS) keeps trying it.
USAGE
}

seconds=60
harnesses=()
for a in "$@"; do
  case "$a" in
    -h|--help) usage; exit 0 ;;
    *[!0-9]*) harnesses+=("$a") ;;
    *) seconds="$a" ;;
  esac
done
[ ${#harnesses[@]} -gt 0 ] || harnesses=(frame_decoder session options world ply_reader calibration_yaml)

if ! command -v clang++ >/dev/null || ! ls /usr/lib/llvm-*/lib/clang/*/lib/linux/libclang_rt.fuzzer-x86_64.a >/dev/null 2>&1; then
  echo "fuzz: clang and libFuzzer are missing; run ./deploy/install-deps.sh" >&2
  exit 2
fi

launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
start=$(date +%s)
CC=clang CXX=clang++ cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=Release -DROVER_BUILD_FUZZERS=ON \
  -DROVER_BUILD_GUI=OFF -DROVER_BUILD_BENCH=OFF "${launcher[@]}" >/dev/null
targets=()
for h in "${harnesses[@]}"; do targets+=("${h}_fuzzer"); done
nice -n 19 cmake --build build-fuzz --parallel "$(nproc)" --target "${targets[@]}"
echo "fuzz: built in $(( $(date +%s) - start )) s"

# Text-format inputs get a dictionary of every field name in proto/, so mutations make keys.
dict=build-fuzz/textproto.dict
grep -ohE '^\s*(repeated\s+|optional\s+)?[A-Za-z0-9_.]+\s+[a-z_][a-z0-9_]*\s*=\s*[0-9]+' proto/*.proto |
  awk '{print $(NF-2)}' | sort -u | sed 's/.*/"&"/' > "$dict"

export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
total=0
failed=()
printf '%-18s %12s %10s %s\n' harness executions exec/s result
for h in "${harnesses[@]}"; do
  corpus=build-fuzz/corpus/$h
  artifacts=build-fuzz/artifacts/$h/
  log=build-fuzz/logs/$h.log
  mkdir -p "$corpus" "$artifacts" "$(dirname "$log")"
  extra=()
  case "$h" in options|world) extra=(-dict="$dict") ;; esac
  status=0
  nice -n 19 build-fuzz/fuzz/"${h}_fuzzer" -max_total_time="$seconds" -timeout=60 -rss_limit_mb=2048 \
    -max_len=8192 -print_final_stats=1 -artifact_prefix="$artifacts" "${extra[@]}" \
    "$corpus" "tests/fuzz/corpus/$h" >"$log" 2>&1 || status=$?
  runs=$(grep -oE 'stat::number_of_executed_units: *[0-9]+' "$log" | grep -oE '[0-9]+$' | tail -1)
  runs=${runs:-0}
  rate=$(( runs / (seconds > 0 ? seconds : 1) ))
  result=ok
  if [ "$status" -ne 0 ]; then
    result="FAILED (exit $status; $log, input in $artifacts)"
    failed+=("$h")
  fi
  total=$(( total + runs ))
  printf '%-18s %12d %10d %s\n' "$h" "$runs" "$rate" "$result"
done
printf '%-18s %12d\n' total "$total"
[ ${#failed[@]} -eq 0 ] || { echo "fuzz: findings in: ${failed[*]}" >&2; exit 1; }

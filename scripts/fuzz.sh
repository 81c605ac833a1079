#!/usr/bin/env bash
# Fuzz every decoder with clang's libFuzzer and AddressSanitizer, bounded in time.
#   scripts/fuzz.sh [SECONDS [TARGET...]]     (default: 60 s each, every target)
# Builds the fuzz targets into $FUZZ_BUILD_DIR (default build-fuzz/) with clang++-14, starts each
# from its seed corpus (tests/fuzz/corpus/NAME, copied to $FUZZ_BUILD_DIR/corpus/NAME, where new
# inputs are kept between runs) and stops it after SECONDS. A crash, a leak, a timeout (10 s per
# input) or an allocation above 1024 MB fails the run; the input is saved in
# $FUZZ_BUILD_DIR/crashes/NAME/. Prints one line per target: runs, time, corpus size, result.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
seconds=${1:-60}
shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(policy dataset session robomimic json link spacemouse)
build=${FUZZ_BUILD_DIR:-$here/build-fuzz}
cxx=${FUZZ_CXX:-$(command -v clang++-14 || command -v clang++ || true)}
cc=${FUZZ_CC:-$(command -v clang-14 || command -v clang || true)}
if [ -z "$cxx" ] || [ -z "$cc" ]; then
  echo "fuzz.sh: clang++ not found; install clang-14 and libclang-rt-14-dev (scripts/install-deps.sh)" >&2
  exit 2
fi
[ -f "$build/CMakeCache.txt" ] ||
  cmake -S "$here" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_C_COMPILER="$cc" -DCMAKE_CXX_COMPILER="$cxx" -DCUBEDAGGER_FUZZ=ON \
    -DCUBEDAGGER_NATIVE=OFF -DCUBEDAGGER_BUILD_GUI=OFF -DCUBEDAGGER_BUILD_BENCHMARKS=OFF >/dev/null
cmake --build "$build" -j "${FUZZ_JOBS:-2}" --target $(printf 'fuzz_%s ' "${targets[@]}") >/dev/null
failed=0
for t in "${targets[@]}"; do
  corpus=$build/corpus/$t crashes=$build/crashes/$t
  mkdir -p "$corpus" "$crashes"
  cp -n "$here/tests/fuzz/corpus/$t/"* "$corpus/" 2>/dev/null || true
  log=$build/fuzz_$t.log
  set +e
  (cd "$crashes" && ASAN_OPTIONS=detect_leaks=1:abort_on_error=0 "$build/tests/fuzz/fuzz_$t" \
    -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -malloc_limit_mb=1024 \
    -max_len=65536 -print_final_stats=1 "$corpus" >"$log" 2>&1)
  rc=$?
  set -e
  runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo '?')
  if [ $rc -eq 0 ]; then
    result=ok
  else
    result="FAILED (exit $rc, see $log; inputs in $crashes)"
    failed=1
  fi
  printf '%-11s %8s runs in %4s s, corpus %4d inputs: %s\n' "$t" "$runs" "$seconds" \
    "$(ls "$corpus" | wc -l)" "$result"
done
exit $failed

#!/usr/bin/env bash
# Builds the libFuzzer harnesses of tests/fuzz with clang + ASan + UBSan and runs each for
# a bounded time; any crash, sanitizer report, leak or timeout fails (docs/RELIABILITY.md).
#
#   bash scripts/fuzz.sh [HARNESS...]      (default: every tests/fuzz/fuzz_*.cpp)
#
# The seed corpus tests/fuzz/corpus/<harness>/ is read, never written: new inputs go into
# BUILD_DIR/corpus/<harness>/ (kept between runs, so later runs start further on), and a
# crashing input into BUILD_DIR/artifacts/<harness>-crash-*. Each harness's last libFuzzer
# status line (executions, cov, ft, corpus) is printed in the summary.
# Env: HALFJOINT_FUZZ_SECONDS (60 per harness), HALFJOINT_FUZZ_SEED (1), HALFJOINT_FUZZ_DIR (build-fuzz),
#      HALFJOINT_JOBS (build jobs, default nproc), HALFJOINT_FUZZ_CXX (clang++).
set -uo pipefail

# shellcheck source=scripts/lib.sh
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
cd "$HALFJOINT_ROOT" || exit 1

BUILD_DIR=${HALFJOINT_FUZZ_DIR:-build-fuzz}
[[ "$BUILD_DIR" = /* ]] || BUILD_DIR="$HALFJOINT_ROOT/$BUILD_DIR"
SECONDS_EACH=${HALFJOINT_FUZZ_SECONDS:-60}
# A fixed seed makes the test command's run reproducible: the same binary and seed corpus
# go through the same mutations (a faster machine only gets further along them). Set
# another seed, or more seconds, to explore.
SEED=${HALFJOINT_FUZZ_SEED:-1}
CXX_FUZZ=${HALFJOINT_FUZZ_CXX:-clang++}
JOBS=${HALFJOINT_JOBS:-$(nproc 2>/dev/null || echo 2)}

if ! command -v "$CXX_FUZZ" >/dev/null; then
  hj_die "fuzz: $CXX_FUZZ not found (scripts/setup.sh installs clang and libclang-rt-14-dev)"
fi

harnesses=("$@")
if [[ ${#harnesses[@]} -eq 0 ]]; then
  for f in tests/fuzz/fuzz_*.cpp; do
    harnesses+=("$(basename "$f" .cpp | sed 's/^fuzz_//')")
  done
fi

hj_log "fuzz: build $BUILD_DIR with $CXX_FUZZ"
mkdir -p "$BUILD_DIR"
# Only the core and the harnesses: no Python module, tests or benchmarks (their
# dependencies are not built with the sanitizers).
if ! CXX="$CXX_FUZZ" cmake -S "$HALFJOINT_ROOT" -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Debug \
  -DHALFJOINT_FUZZ=ON -DHALFJOINT_BUILD_TESTS=OFF -DHALFJOINT_BUILD_PYTHON=OFF \
  -DHALFJOINT_BUILD_BENCHMARKS=OFF -DHALFJOINT_SANITIZE=OFF >"$BUILD_DIR/configure.log" 2>&1; then
  cat "$BUILD_DIR/configure.log"
  hj_die "fuzz: configure failed"
fi
targets=()
for h in "${harnesses[@]}"; do targets+=(--target "fuzz_$h"); done
cmake --build "$BUILD_DIR" -j"$JOBS" "${targets[@]}" || hj_die "fuzz: build failed"

mkdir -p "$BUILD_DIR/artifacts"
failed=()
summary=()
for h in "${harnesses[@]}"; do
  exe="$BUILD_DIR/tests/fuzz/fuzz_$h"
  seeds="tests/fuzz/corpus/$h"
  work="$BUILD_DIR/corpus/$h"
  log="$BUILD_DIR/fuzz_$h.log"
  mkdir -p "$work"
  [[ -d "$seeds" ]] || seeds=""
  hj_log "fuzz: $h for ${SECONDS_EACH}s (seeds ${seeds:-none}, log $log)"
  # -timeout: one input taking longer is a finding (a hang); -rss_limit_mb: so is memory
  # beyond 2 GB (the caps of limits.hpp keep every accepted input far below).
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 \
    "$exe" -seed="$SEED" -max_total_time="$SECONDS_EACH" -timeout=20 -rss_limit_mb=2048 -print_final_stats=1 \
    -artifact_prefix="$BUILD_DIR/artifacts/$h-" "$work" ${seeds:+"$seeds"} >"$log" 2>&1
  rc=$?
  status=$(grep -E '^#[0-9]+' "$log" | tail -n 1)
  execs=$(grep -E '^stat::number_of_executed_units:' "$log" | awk '{print $2}')
  if [[ $rc -ne 0 ]]; then
    failed+=("$h")
    hj_err "fuzz: $h FAILED (exit $rc); last lines of $log:"
    tail -n 40 "$log" | sed 's/^/    /'
  fi
  summary+=("$h: exit $rc, ${execs:-?} executions; last status: ${status:-none}")
done

hj_log "fuzz: summary ($(date -u +%Y-%m-%dT%H:%MZ), $(nproc) cpus, ${SECONDS_EACH}s each)"
for line in "${summary[@]}"; do echo "  $line"; done
if [[ ${#failed[@]} -gt 0 ]]; then
  hj_err "fuzz: crashes in ${failed[*]} (inputs in $BUILD_DIR/artifacts/)"
  exit 1
fi
hj_log "fuzz: no crash"

#!/usr/bin/env bash
# The test command of halfjoint (CI runs it through .ci/run):
#
#   bash scripts/test.sh
#
# Stages, all run even when one fails; a summary with one PASS/FAIL/SKIP line per stage
# closes the run, and the exit code is non-zero when any stage failed.
#   setup            scripts/setup.sh (installs whatever Debian package is missing)
#   build            scripts/build.sh build (Release, module + tests + benchmarks)
#   native           ctest in build/
#   bench            a short smoke run of the benchmark binary (crashes fail, timings don't)
#   sanitize-build   ASan+UBSan build in build-sanitize (no Python, no benchmarks)
#   sanitize-native  ctest in build-sanitize; any sanitizer report fails the test
#   fuzz             scripts/fuzz.sh: the libFuzzer harnesses of tests/fuzz (clang, ASan+UBSan,
#                    build-fuzz), 60 s each (HALFJOINT_FUZZ_SECONDS); any crash fails
#   python           /usr/bin/python3 -m pytest tests/python (PYTHONPATH=build/python)
#   blender          pytest inside Blender 3.4 --background (when tests/blender has tests)
#   overlay          each tests/overlay/test_*.py as a script in a real Blender window
#                    under Xvfb (when there are any); exit code 0 = pass
#   blender43        the Blender tests again on Blender 4.3 in a Debian 13 chroot
#                    (scripts/blender_chroot.sh 4.3 test; HALFJOINT_SKIP_BLENDER43=1 skips it)
#   overlay43        the overlay scripts again in a real Blender 4.3 window: Blender in the
#                    chroot, the host's Xvfb (scripts/blender_chroot.sh 4.3 overlay; same skip
#                    rules as blender43; screenshots and logs in tests/artifacts/overlay43)
#   blender52        the Blender tests on Blender 5.2 in a Debian sid chroot
#                    (scripts/blender_chroot.sh 5.2 test; HALFJOINT_SKIP_BLENDER52=1 skips it)
#   overlay52        the overlay scripts in a real Blender 5.2 window (as overlay43;
#                    tests/artifacts/overlay52)
# Both chroots are created (first run on a machine only) in the background while the native
# code builds. sid is a moving target: when its packages cannot be installed (apt or
# debootstrap says so: package missing, unmet dependencies, mirror unreachable), blender52 and
# overlay52 are SKIP with apt's reason; any other failure of theirs is FAIL. The 4.3 stages
# fail on any failure.
#
# Overlay contract: scripts/test.sh runs every tests/overlay/test_*.py as
#   xvfb-run -a -s "-screen 0 1280x720x24" blender --factory-startup --enable-event-simulate \
#     --python-exit-code 1 --python tests/blender/run_pytest_in_blender.py --python FILE
# (HALFJOINT_PATHS_ONLY=1) so `import halfjoint` and the add-on work in FILE and it can send
# events with Window.event_simulate (Xvfb has no real input anyway); env HALFJOINT_BUILD (the
# build dir), HALFJOINT_ROOT and HALFJOINT_ARTIFACTS (a folder for screenshots) are set. FILE
# must quit Blender itself (e.g. from a bpy.app.timers callback) with exit code 0 on success
# and non-zero on failure; one that runs longer than HALFJOINT_OVERLAY_TIMEOUT (300 s) fails.
# overlay43 and overlay52 keep the contract (HALFJOINT_BUILD is build-trixie or build-sid
# there, paths are the chroot's: the checkout at /srv/halfjoint).
#
# Env knobs (for developers; CI sets none):
#   HALFJOINT_STAGES="build native"   run only these stages (others are reported SKIP)
#   HALFJOINT_BUILD=build              HALFJOINT_SANITIZE_DIR=build-sanitize
#   HALFJOINT_SKIP_BLENDER43=1         no Debian 13 / Blender 4.3 stages (blender43, overlay43)
#   HALFJOINT_SKIP_BLENDER52=1         no Debian sid / Blender 5.2 stages (blender52, overlay52)
#   HALFJOINT_CHROOT_43, HALFJOINT_CHROOT_52, ...   see scripts/blender_chroot.sh
set -uo pipefail

# shellcheck source=scripts/lib.sh
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
cd "$HALFJOINT_ROOT" || exit 1

BUILD_DIR=${HALFJOINT_BUILD:-build}
SAN_DIR=${HALFJOINT_SANITIZE_DIR:-build-sanitize}
[[ "$BUILD_DIR" = /* ]] || BUILD_DIR="$HALFJOINT_ROOT/$BUILD_DIR"
[[ "$SAN_DIR" = /* ]] || SAN_DIR="$HALFJOINT_ROOT/$SAN_DIR"
JOBS=$(nproc 2>/dev/null || echo 2)
PY=/usr/bin/python3
ARTIFACTS=${HALFJOINT_ARTIFACTS:-$HALFJOINT_ROOT/tests/artifacts}
RUNNER=tests/blender/run_pytest_in_blender.py
SKIP=77 # a stage function returns this to be reported SKIP

# Sanitizers: every report is fatal, leaks included, with a stack trace.
export ASAN_OPTIONS="halt_on_error=1:abort_on_error=0:detect_leaks=1:print_stacktrace=1:strict_string_checks=1:detect_stack_use_after_return=1:check_initialization_order=1:strict_init_order=1"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1:report_error_type=1"
export PYTHONDONTWRITEBYTECODE=1

STAGE_NAMES=()
STAGE_RESULTS=()
STAGE_SECS=()
STAGE_NOTES=()
NOTE=""

stage_wanted() {
  [[ -z "${HALFJOINT_STAGES:-}" ]] && return 0
  [[ " ${HALFJOINT_STAGES//,/ } " == *" $1 "* ]]
}

# run_stage NAME FUNCTION: header, timing, result bookkeeping.
run_stage() {
  local name=$1 fn=$2 rc t0 secs result
  NOTE=""
  if ! stage_wanted "$name"; then
    STAGE_NAMES+=("$name") STAGE_RESULTS+=(SKIP) STAGE_SECS+=(0) STAGE_NOTES+=("not in HALFJOINT_STAGES")
    return 0
  fi
  hj_header "stage: $name"
  t0=$(hj_now)
  "$fn"
  rc=$?
  secs=$(($(hj_now) - t0))
  case $rc in
    0) result=PASS ;;
    "$SKIP") result=SKIP ;;
    *) result=FAIL ;;
  esac
  [[ $result == FAIL && -z "$NOTE" ]] && NOTE="exit code $rc"
  hj_log "stage $name: $result in $(hj_fmt_secs "$secs")${NOTE:+ ($NOTE)}"
  STAGE_NAMES+=("$name") STAGE_RESULTS+=("$result") STAGE_SECS+=("$secs") STAGE_NOTES+=("$NOTE")
  return 0
}

# pytest exit codes: 0 ok; 5 = no tests collected, a failure where tests are expected.
pytest_rc() {
  local rc=$1
  if [[ $rc -eq 5 ]]; then
    NOTE="pytest collected no tests"
    return 1
  fi
  return "$rc"
}

ctest_in() {
  ctest --test-dir "$1" --output-on-failure --no-tests=error --timeout 600 -j"$JOBS"
}

# --------------------------------------------------------------------------- stages
st_setup() { bash scripts/setup.sh; }

# Explicit options: the cache may hold others from scripts/main.sh (which builds the same
# directory without tests), and the suite needs everything.
st_build() {
  bash scripts/build.sh "$BUILD_DIR" -DHALFJOINT_BUILD_TESTS=ON -DHALFJOINT_BUILD_BENCHMARKS=ON \
    -DHALFJOINT_BUILD_PYTHON=ON -DHALFJOINT_SANITIZE=OFF
}

st_native() { ctest_in "$BUILD_DIR"; }

st_bench() {
  local exe="$BUILD_DIR/benchmarks/halfjoint_bench"
  if [[ ! -x "$exe" ]]; then
    NOTE="no $exe"
    [[ -f "$BUILD_DIR/CMakeCache.txt" ]] && grep -q 'HALFJOINT_BUILD_BENCHMARKS:BOOL=OFF' \
      "$BUILD_DIR/CMakeCache.txt" && return "$SKIP"
    return 1
  fi
  # Only a smoke test: every benchmark runs briefly and must not crash.
  timeout 600 "$exe" --benchmark_min_time=0.01 --benchmark_color=false
}

st_sanitize_build() {
  bash scripts/build.sh "$SAN_DIR" -DCMAKE_BUILD_TYPE=Debug -DHALFJOINT_SANITIZE=ON \
    -DHALFJOINT_BUILD_PYTHON=OFF -DHALFJOINT_BUILD_BENCHMARKS=OFF -DHALFJOINT_BUILD_TESTS=ON
}

st_sanitize_native() {
  local log rc
  log=$(mktemp)
  ctest_in "$SAN_DIR" 2>&1 | tee "$log"
  rc=${PIPESTATUS[0]}
  # A sanitizer report always fails, even if a test somehow exited 0 after it.
  if grep -qE '^==[0-9]+==ERROR: |^SUMMARY: (Address|Undefined|Leak)Sanitizer|:[0-9]+:[0-9]+: runtime error: ' "$log"; then
    NOTE="sanitizer report in the output"
    rc=1
  fi
  rm -f "$log"
  return "$rc"
}

st_fuzz() { bash scripts/fuzz.sh; }

st_python() {
  if ! hj_has_tests tests/python; then
    NOTE="no test files in tests/python"
    return 1
  fi
  PYTHONPATH="$BUILD_DIR/python${PYTHONPATH:+:$PYTHONPATH}" \
    "$PY" -m pytest tests/python -p no:cacheprovider -ra
  pytest_rc $?
}

st_blender() {
  if ! hj_has_tests tests/blender; then
    NOTE="no test files in tests/blender"
    return "$SKIP"
  fi
  HALFJOINT_BUILD="$BUILD_DIR" timeout 1800 blender --background --factory-startup \
    --python-exit-code 1 --python "$RUNNER" -- tests/blender -q -ra </dev/null
  pytest_rc $?
}

st_overlay() {
  local files=() f rc passed=0 failed=0 failed_names=() log
  if [[ -d tests/overlay ]]; then
    mapfile -t files < <(find tests/overlay -maxdepth 1 -type f -name 'test_*.py' | sort)
  fi
  if [[ ${#files[@]} -eq 0 ]]; then
    NOTE="no tests/overlay/test_*.py"
    return "$SKIP"
  fi
  mkdir -p "$ARTIFACTS/overlay"
  for f in "${files[@]}"; do
    log="$ARTIFACTS/overlay/$(basename "$f" .py).log"
    hj_log "overlay: $f"
    HALFJOINT_BUILD="$BUILD_DIR" HALFJOINT_ARTIFACTS="$ARTIFACTS/overlay" HALFJOINT_PATHS_ONLY=1 \
      timeout -k 10 "${HALFJOINT_OVERLAY_TIMEOUT:-300}" \
      xvfb-run -a -s "-screen 0 1280x720x24" \
      blender --factory-startup --enable-event-simulate --python-exit-code 1 \
      --python "$RUNNER" --python "$f" \
      </dev/null >"$log" 2>&1
    rc=$?
    if [[ $rc -eq 0 ]]; then
      passed=$((passed + 1))
      hj_log "overlay: PASS $f"
    else
      failed=$((failed + 1))
      failed_names+=("$f")
      hj_log "overlay: FAIL $f (exit code $rc$([[ $rc -eq 124 ]] && echo ', timed out')); last lines of $log:"
      tail -n 40 "$log" | sed 's/^/    /'
    fi
  done
  [[ $failed -eq 0 ]] || NOTE="failed: ${failed_names[*]}"
  echo "overlay: $passed passed, $failed failed"
  [[ $failed -eq 0 ]]
}

# The chroots (scripts/blender_chroot.sh: 4.3 = Debian 13, 5.2 = Debian sid) are created
# (first run on a machine only) in the background while the native code builds: it is mostly
# download and dpkg, the builds are mostly CPU. Both at once, in parallel: measured on 2 cores
# beside a C++ build, from scratch, trixie alone 4m34s and sid alone 3m31s (8m05s one after
# the other), both together 5m35s and 5m59s; the 4.3 stages wait for the 4.3 chroot only.
CHROOT=scripts/blender_chroot.sh
EX_UNAVAILABLE=75 # blender_chroot.sh: the suite's packages cannot be installed
declare -A PREP_PID=() PREP_RC=()
prep_log() { printf '%s\n' "$ARTIFACTS/blender${1/./}-prepare.log"; }
start_chroot_prepares() {
  local t
  mkdir -p "$ARTIFACTS"
  for t in 4.3 5.2; do
    stage_wanted "blender${t/./}" || stage_wanted "overlay${t/./}" || continue
    bash "$CHROOT" "$t" wanted >/dev/null 2>&1 || continue
    hj_log "test: preparing the chroot for Blender $t in the background (log: $(prep_log "$t"))"
    bash "$CHROOT" "$t" prepare </dev/null >"$(prep_log "$t")" 2>&1 &
    PREP_PID[$t]=$!
  done
}
stop_chroot_prepares() {
  local t
  for t in "${!PREP_PID[@]}"; do
    if kill -0 "${PREP_PID[$t]}" 2>/dev/null; then
      kill "${PREP_PID[$t]}" 2>/dev/null
      wait "${PREP_PID[$t]}" 2>/dev/null
    fi
  done
}
trap stop_chroot_prepares EXIT

# wait_chroot_prepare TARGET STAGE: the first stage of TARGET waits for its background
# preparation; a failed one fails every stage of the target, or skips the 5.2 ones when sid's
# packages cannot be installed (blender_chroot.sh's UNAVAILABLE line gives the reason).
wait_chroot_prepare() {
  local t=$1 log reason
  log=$(prep_log "$t")
  if [[ -n "${PREP_PID[$t]:-}" ]]; then
    hj_log "$2: waiting for the background chroot preparation"
    wait "${PREP_PID[$t]}"
    PREP_RC[$t]=$?
    unset "PREP_PID[$t]"
    cat "$log"
  fi
  [[ ${PREP_RC[$t]:-0} -eq 0 ]] && return 0
  reason=$(sed -n 's/^\[halfjoint\] blender[0-9]*: UNAVAILABLE: \(.*\) (log: .*)$/\1/p' "$log" | head -n 1)
  if [[ ${PREP_RC[$t]} -eq $EX_UNAVAILABLE && -n "$reason" ]]; then
    NOTE=$reason
    if [[ $t == 5.2 ]]; then
      return "$SKIP"
    fi
    return 1
  fi
  NOTE="preparing the chroot failed (log: $log)"
  return 1
}

# chroot_wanted TARGET: the target's skip rules (blender_chroot.sh wanted), as a SKIP note.
chroot_wanted() {
  local why
  why=$(bash "$CHROOT" "$1" wanted 2>&1) && return 0
  NOTE=$why
  return 1
}

# chroot_test TARGET: the Blender tests in the target's Blender, --background.
chroot_test() {
  local t=$1
  chroot_wanted "$t" || return "$SKIP"
  wait_chroot_prepare "$t" "blender${t/./}" || return
  bash "$CHROOT" "$t" test -q -ra </dev/null
  pytest_rc $?
}

# chroot_overlay TARGET: the overlay scripts in a real window of the target's Blender.
chroot_overlay() {
  local t=$1 tag=${1/./} rc log
  chroot_wanted "$t" || return "$SKIP"
  if [[ -z "$(find tests/overlay -maxdepth 1 -type f -name 'test_*.py' -print -quit 2>/dev/null)" ]]; then
    NOTE="no tests/overlay/test_*.py"
    return "$SKIP"
  fi
  wait_chroot_prepare "$t" "overlay$tag" || return
  log=$(mktemp)
  HALFJOINT_ARTIFACTS="$ARTIFACTS/overlay$tag" bash "$CHROOT" "$t" overlay </dev/null 2>&1 |
    tee "$log"
  rc=${PIPESTATUS[0]}
  [[ $rc -ne 0 ]] && NOTE=$(sed -n "s/^\[halfjoint\] blender$tag: overlay \(failed: .*\)/\1/p" "$log" | head -n 1)
  rm -f "$log"
  return "$rc"
}

st_blender43() { chroot_test 4.3; }
st_overlay43() { chroot_overlay 4.3; }
st_blender52() { chroot_test 5.2; }
st_overlay52() { chroot_overlay 5.2; }

# --------------------------------------------------------------------------- main
T0=$(hj_now)
hj_log "test: checkout $HALFJOINT_ROOT, build dirs $BUILD_DIR and $SAN_DIR, $JOBS jobs"
run_stage setup st_setup
start_chroot_prepares
run_stage build st_build
run_stage native st_native
run_stage bench st_bench
run_stage sanitize-build st_sanitize_build
run_stage sanitize-native st_sanitize_native
run_stage fuzz st_fuzz
run_stage python st_python
run_stage blender st_blender
run_stage overlay st_overlay
run_stage blender43 st_blender43
run_stage overlay43 st_overlay43
run_stage blender52 st_blender52
run_stage overlay52 st_overlay52

hj_header "summary"
failures=0
for i in "${!STAGE_NAMES[@]}"; do
  printf '  %-4s  %-16s %7s  %s\n' "${STAGE_RESULTS[$i]}" "${STAGE_NAMES[$i]}" \
    "$(hj_fmt_secs "${STAGE_SECS[$i]}")" "${STAGE_NOTES[$i]}"
  [[ ${STAGE_RESULTS[$i]} == FAIL ]] && failures=$((failures + 1))
done
total=$(hj_fmt_secs $(($(hj_now) - T0)))
if [[ $failures -gt 0 ]]; then
  hj_log "test: $failures stage(s) FAILED (total $total)"
  exit 1
fi
hj_log "test: all stages passed (total $total)"

#!/usr/bin/env bash
# Configure and build halfjoint.
#
#   bash scripts/build.sh [BUILD_DIR] [extra cmake args...]
#
# BUILD_DIR defaults to "build" (relative paths are relative to the checkout). Extra
# arguments go to the configure step, e.g.
#   bash scripts/build.sh build-sanitize -DHALFJOINT_SANITIZE=ON -DHALFJOINT_BUILD_PYTHON=OFF
# Env: HALFJOINT_JOBS (default: nproc), HALFJOINT_GENERATOR (e.g. Ninja; default: CMake's).
set -euo pipefail

# shellcheck source=scripts/lib.sh
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

BUILD_DIR=${1:-build}
[[ $# -gt 0 ]] && shift
[[ "$BUILD_DIR" = /* ]] || BUILD_DIR="$HALFJOINT_ROOT/$BUILD_DIR"

JOBS=${HALFJOINT_JOBS:-$(nproc 2>/dev/null || echo 2)}
PYTHON=${HALFJOINT_PYTHON:-/usr/bin/python3}

gen_args=()
if [[ -n "${HALFJOINT_GENERATOR:-}" && ! -f "$BUILD_DIR/CMakeCache.txt" ]]; then
  gen_args=(-G "$HALFJOINT_GENERATOR")
fi

start=$(hj_now)
hj_log "build: configure $BUILD_DIR $*"
cmake -S "$HALFJOINT_ROOT" -B "$BUILD_DIR" "${gen_args[@]}" \
  -DPython_EXECUTABLE="$PYTHON" -DCMAKE_BUILD_TYPE=Release "$@"
hj_log "build: compile $BUILD_DIR with -j$JOBS"
cmake --build "$BUILD_DIR" -j"$JOBS"
hj_log "build: $BUILD_DIR done in $(hj_fmt_secs $(($(hj_now) - start)))"

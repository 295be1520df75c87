#!/usr/bin/env bash
# The test command of halfjoint (README; CI runs it through .ci/run):
#
#   bash scripts/test.sh [--stages "build native"] [--list]
#
# The stages, their prerequisites, PASS/SKIP/FAIL and the env knobs (HALFJOINT_STAGES,
# HALFJOINT_BUILD, HALFJOINT_SANITIZE_DIR, HALFJOINT_SKIP_BLENDER43/52, ...) are the Python
# test runner's: scripts/test.py (its docstring lists the knobs) and the stage table
# scripts/testing/stages.py. This wrapper only makes sure the runner's Python is there: on a
# fresh Debian 12 machine without /usr/bin/python3 it runs scripts/setup.sh first (the runner's
# own setup stage then finds everything installed).
set -euo pipefail

# shellcheck source=scripts/lib.sh
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

if [[ ! -x /usr/bin/python3 ]]; then
  hj_log "test: no /usr/bin/python3 yet; running scripts/setup.sh first"
  bash "$HALFJOINT_ROOT/scripts/setup.sh"
fi
exec /usr/bin/python3 "$HALFJOINT_ROOT/scripts/test.py" "$@"

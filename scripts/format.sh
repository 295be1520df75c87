#!/usr/bin/env bash
# Format the sources: clang-format (.clang-format) on the C++ files of native/ bindings/
# tests/ benchmarks/, ruff format (pyproject.toml [tool.ruff]) on the Python files.
#
#   bash scripts/format.sh            rewrite files in place
#   bash scripts/format.sh --check    change nothing; exit 1 if any file would change
#   bash scripts/format.sh --lint     also run `ruff check` (lint) on the Python files
#   bash scripts/format.sh [--check] FILE...   only these files
#
# Ruff: Debian 12 has no ruff package, so this uses Ruff's own WebAssembly build from the
# npm registry (@astral-sh/ruff-wasm-nodejs, pinned below), installed once with npm into
# $HALFJOINT_RUFF_PREFIX (default ~/.cache/halfjoint/ruff-wasm-VERSION) and driven by
# scripts/ruff.mjs with the machine's Node.js. clang-format comes from apt (setup.sh).
set -euo pipefail

# shellcheck source=scripts/lib.sh
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
cd "$HALFJOINT_ROOT"

RUFF_WASM_VERSION=0.17.4
RUFF_PREFIX=${HALFJOINT_RUFF_PREFIX:-${XDG_CACHE_HOME:-${HOME:-/root}/.cache}/halfjoint/ruff-wasm-$RUFF_WASM_VERSION}

check=0
lint=0
files=()
for a in "$@"; do
  case $a in
    --check) check=1 ;;
    --lint) lint=1 ;;
    -h | --help)
      awk 'NR > 1 && /^#/ { sub(/^# ?/, ""); print; next } NR > 1 { exit }' "${BASH_SOURCE[0]}"
      exit 0
      ;;
    -*) hj_die "format: unknown option $a" ;;
    *) files+=("$a") ;;
  esac
done

# Source files, skipping build trees, the chroot and artifacts.
list_files() {
  find "$@" \( -path './build*' -o -path './.chroot' -o -path './tests/artifacts' \
    -o -name node_modules -o -name .git \) -prune -o -type f -print 2>/dev/null | sort
}
cxx=()
py=()
if [[ ${#files[@]} -gt 0 ]]; then
  for f in "${files[@]}"; do
    case $f in
      *.cpp | *.hpp | *.h | *.cc | *.hh | *.cxx) cxx+=("$f") ;;
      *.py) py+=("$f") ;;
      *) hj_log "format: skipping $f (not C++ or Python)" ;;
    esac
  done
else
  dirs=()
  for d in native bindings tests benchmarks; do [[ -d $d ]] && dirs+=("./$d"); done
  if [[ ${#dirs[@]} -gt 0 ]]; then
    mapfile -t cxx < <(list_files "${dirs[@]}" | grep -E '\.(cpp|hpp|h|cc|hh|cxx)$' || true)
  fi
  mapfile -t py < <(list_files . | grep -E '\.py$' || true)
fi

rc=0

# ---- C++
if [[ ${#cxx[@]} -gt 0 ]]; then
  command -v clang-format >/dev/null 2>&1 || hj_die "format: clang-format missing (bash scripts/setup.sh)"
  if [[ $check -eq 1 ]]; then
    n=0
    for f in "${cxx[@]}"; do
      if ! clang-format --style=file "$f" | cmp -s - "$f"; then
        echo "would reformat: $f"
        n=$((n + 1))
      fi
    done
    hj_log "format: clang-format: ${#cxx[@]} file(s), $n would be reformatted"
    [[ $n -eq 0 ]] || rc=1
  else
    clang-format --style=file -i "${cxx[@]}"
    hj_log "format: clang-format: ${#cxx[@]} file(s) formatted"
  fi
fi

# ---- Python
if [[ ${#py[@]} -gt 0 ]]; then
  command -v node >/dev/null 2>&1 || hj_die "format: node is needed for ruff (apt-get install nodejs npm)"
  if [[ ! -f "$RUFF_PREFIX/node_modules/@astral-sh/ruff-wasm-nodejs/ruff_wasm_bg.wasm" ]]; then
    command -v npm >/dev/null 2>&1 || hj_die "format: npm is needed to install ruff (apt-get install npm)"
    hj_log "format: installing @astral-sh/ruff-wasm-nodejs@$RUFF_WASM_VERSION into $RUFF_PREFIX"
    mkdir -p "$RUFF_PREFIX"
    npm install --prefix "$RUFF_PREFIX" --no-save --no-audit --no-fund --no-package-lock \
      "@astral-sh/ruff-wasm-nodejs@$RUFF_WASM_VERSION" >/dev/null ||
      hj_die "format: npm install @astral-sh/ruff-wasm-nodejs@$RUFF_WASM_VERSION failed"
  fi
  export HALFJOINT_RUFF_PREFIX="$RUFF_PREFIX"
  # The [tool.ruff] settings, read by a real TOML parser (Python 3.11's tomllib), as JSON.
  HALFJOINT_RUFF_SETTINGS=$(/usr/bin/python3 -c 'import json, sys, tomllib
with open(sys.argv[1], "rb") as f:
    print(json.dumps(tomllib.load(f).get("tool", {}).get("ruff", {})))' pyproject.toml) ||
    hj_die "format: cannot read [tool.ruff] from pyproject.toml"
  export HALFJOINT_RUFF_SETTINGS
  fmt_args=()
  [[ $check -eq 1 ]] && fmt_args=(--check)
  node scripts/ruff.mjs format "${fmt_args[@]}" "${py[@]}" || rc=1
  if [[ $lint -eq 1 ]]; then
    node scripts/ruff.mjs check "${py[@]}" || rc=1
  fi
fi

exit $rc

#!/usr/bin/env bash
# Install everything halfjoint needs on Debian 12 (bookworm), as root, non-interactively.
# Idempotent: when every package is installed already, apt is not touched at all.
#
#   bash scripts/setup.sh            # install what is missing, then check Blender runs headless
#   HALFJOINT_SETUP_FORCE=1 ...       # run apt-get update + install even if all is installed
set -euo pipefail

# shellcheck source=scripts/lib.sh
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

export DEBIAN_FRONTEND=noninteractive

# Everything the project builds, tests and formats with. Blender's own Debian package has
# no Recommends in bookworm, so --no-install-recommends loses nothing there; the headless
# check below still proves it, and falls back to an install with recommends if it fails.
PACKAGES=(
  # toolchain
  g++ make cmake ninja-build git pkg-config
  # C++ dependencies
  libeigen3-dev libglm-dev pybind11-dev liborocos-kdl-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  # Python side (Debian's Blender embeds this same system Python 3.11)
  python3 python3-dev python3-numpy python3-pytest python3-matplotlib
  # `wheel pack` for the release wheels (scripts/package.sh)
  python3-wheel
  # Blender, the Mesa GL/EGL stack it draws and renders with (no GPU here: llvmpipe), and
  # a virtual display for the viewport-overlay tests
  blender libegl1 libegl-mesa0 libgl1-mesa-dri libglx-mesa0 xvfb xauth
  # formatting; clang with libFuzzer and the sanitizer runtimes for the fuzzing stage
  clang-format clang libclang-rt-14-dev
  # the lint and coverage stages: shell lint, C++ static analysis, line coverage
  shellcheck clang-tidy gcovr python3-coverage
  # real motion for the rig-zoo and analysis tests: CMU clips as BVH (assimp-testmodels)
  assimp-testmodels
  # the Debian 13 and sid chroots for the Blender 4.3 and 5.2 tests (scripts/blender_chroot.sh)
  debootstrap
  # batch: the Dask engine (scheduler + workers, tests/batch) and the report page's browser test
  python3-distributed chromium
)

# Run a command as root (directly, or through sudo for a developer who is not root).
as_root() {
  if [[ $(id -u) -eq 0 ]]; then
    "$@"
  elif command -v sudo >/dev/null 2>&1; then
    sudo DEBIAN_FRONTEND=noninteractive "$@"
  else
    hj_die "need root (or sudo) to run: $*"
  fi
}

APT_OPTS=(-y -q -o Acquire::Retries=3 -o DPkg::Lock::Timeout=600 -o Dpkg::Options::=--force-unsafe-io
  -o Dpkg::Options::=--force-confdef -o Dpkg::Options::=--force-confold)

missing_packages() {
  local p
  for p in "$@"; do
    if [[ "$(dpkg-query -W -f='${db:Status-Abbrev}' "$p" 2>/dev/null)" != ii* ]]; then
      printf '%s\n' "$p"
    fi
  done
}

start=$(hj_now)
hj_log "setup: checking ${#PACKAGES[@]} Debian packages"
command -v dpkg-query >/dev/null 2>&1 || hj_die "dpkg-query not found: this script is for Debian 12"

mapfile -t MISSING < <(missing_packages "${PACKAGES[@]}")
if [[ ${#MISSING[@]} -eq 0 && -z "${HALFJOINT_SETUP_FORCE:-}" ]]; then
  hj_log "setup: all packages already installed, skipping apt"
else
  hj_log "setup: missing: ${MISSING[*]:-(none, forced)}"
  hj_log "setup: apt-get update"
  as_root apt-get update -q -o Acquire::Retries=3 </dev/null
  hj_log "setup: apt-get install --no-install-recommends (${#MISSING[@]} missing)"
  as_root apt-get install "${APT_OPTS[@]}" --no-install-recommends "${PACKAGES[@]}" </dev/null
  mapfile -t STILL < <(missing_packages "${PACKAGES[@]}")
  [[ ${#STILL[@]} -eq 0 ]] || hj_die "setup: still not installed after apt-get: ${STILL[*]}"
fi

# Blender must start headless, import bpy and render a frame; a broken
# --no-install-recommends install would show here, and then gets its recommends.
blender_ok() {
  local out
  out=$(cd /tmp && timeout 120 blender --background --factory-startup --python-exit-code 1 \
    --python-expr "$HJ_BLENDER_CHECK_PY" \
    </dev/null 2>&1) || {
    printf '%s\n' "$out" | tail -n 20 >&2
    return 1
  }
  grep -q HALFJOINT_BPY_OK <<<"$out" || return 1
  hj_log "setup: $(grep HALFJOINT_BPY_OK <<<"$out" | sed 's/HALFJOINT_BPY_OK/blender headless OK:/')"
}
hj_log "setup: checking blender --background runs and renders"
if ! blender_ok; then
  hj_log "setup: blender does not run headless; installing it with recommends"
  as_root apt-get install "${APT_OPTS[@]}" --install-recommends blender </dev/null
  blender_ok || hj_die "setup: blender still does not run headless (see output above)"
fi

hj_log "setup: done in $(hj_fmt_secs $(($(hj_now) - start)))"

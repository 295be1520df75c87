#!/usr/bin/env bash
# A newer Blender from a newer Debian, in a chroot, for halfjoint's Blender tests. TARGET is
#   4.3   Blender 4.3 from Debian 13 "trixie" (Python 3.13), chroot /var/cache/halfjoint/trixie,
#         module build dir build-trixie, overlay artifacts tests/artifacts/overlay43
#   5.2   Blender 5.2 from Debian "sid" (Python 3.14), chroot /var/cache/halfjoint/sid,
#         module build dir build-sid, overlay artifacts tests/artifacts/overlay52
#
#   bash scripts/blender_chroot.sh TARGET prepare             create/update the chroot (cached, once)
#   bash scripts/blender_chroot.sh TARGET build               prepare + build the module in the chroot
#   bash scripts/blender_chroot.sh TARGET test [pytest args]  build + pytest in Blender --background
#                                                             (tests/blender unless a path is given)
#   bash scripts/blender_chroot.sh TARGET overlay [files]     build + each tests/overlay/test_*.py (or
#                                                             the files given) in a real Blender window
#   bash scripts/blender_chroot.sh TARGET run -- <blender args>   blender in the chroot, cwd = checkout
#   bash scripts/blender_chroot.sh TARGET exec -- <command>       any command in the chroot, cwd = checkout
#   bash scripts/blender_chroot.sh TARGET wheel DIR           build + the module's wheel for the chroot's
#                                                             Python into DIR (docs/PACKAGING.md)
#   bash scripts/blender_chroot.sh TARGET install-test ZIP SCENE FRAMES OUT
#                                 installs the extension ZIP as a user does into a clean user
#                                 folder and bakes SCENE's FRAMES (A:B) into OUT through it
#                                 (paths relative to the checkout; scripts/package.sh test)
#   bash scripts/blender_chroot.sh TARGET wanted              exit 0 if test.sh should run TARGET's stages
#   bash scripts/blender_chroot.sh TARGET umount              unmount whatever a killed run left mounted
#   bash scripts/blender_chroot.sh TARGET clean               unmount and delete the chroot
#
# Needs root (debootstrap, mount, chroot). The checkout is bind-mounted at /srv/halfjoint
# inside the chroot, and every mount is undone on exit (trap). The module is built inside with
# the target's own build directory in the checkout and found by
# tests/blender/run_pytest_in_blender.py through HALFJOINT_BUILD. The Debian mirror is the one
# this machine's apt uses ($HALFJOINT_DEBIAN_MIRROR overrides it). Per-target overrides, with
# TAG = 43 or 52: HALFJOINT_CHROOT_<TAG> (the chroot directory), HALFJOINT_CHROOT_BUILD_<TAG>
# (the build directory, relative to the checkout), HALFJOINT_CHROOT_EXTRA_PACKAGES_<TAG>
# (more packages, space-separated; e.g. a bogus name to try the "cannot install" path).
#
# The ready marker ($CHROOT/.halfjoint-ready) records the suite and the package list; a chroot
# is reused as long as they match (sid is not upgraded on every run: `clean` starts afresh).
#
# Exit code 75 (from every command that prepares): the chroot could not be prepared for reasons
# outside the project -- apt or debootstrap cannot get or install the suite's packages (package
# missing, no installation candidate, unmet dependencies, download or mirror errors, a package
# failing in dpkg); the line "[halfjoint] blender<TAG>: UNAVAILABLE: <reason>" says why.
# scripts/test.sh reports the 5.2 stages SKIP then (sid is a moving target); for 4.3 it is a
# failure. Any other failure exits 1.
#
# overlay: the contract of scripts/testing/overlay.py (one place for host and chroots): per
# file, Blender in a real window under Xvfb, exit code 0 = pass, HALFJOINT_OVERLAY_TIMEOUT
# (300 s) per file, with HALFJOINT_BUILD (the target's build dir), HALFJOINT_ROOT and
# HALFJOINT_ARTIFACTS set to the chroot's paths. Blender runs in the chroot,
# the X server is the host's Xvfb (xvfb-run of the host, package xvfb): the chroot shares the
# host's abstract X socket namespace but not its /tmp/.X*-lock files, so an Xvfb started inside
# would pick display numbers the host already uses. The cookie is copied into the chroot's
# /tmp. Screenshots and one log per file go to $HALFJOINT_ARTIFACTS (default the target's
# tests/artifacts/overlay<TAG>), bind-mounted at /srv/halfjoint-artifacts inside.
set -euo pipefail

# shellcheck source=scripts/lib.sh
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

EX_UNAVAILABLE=75
INNER_SRC=/srv/halfjoint
INNER_ARTIFACTS=/srv/halfjoint-artifacts
INNER_PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin
# What every chroot needs to build the module and run the add-on's tests in Blender.
# Blender's package does not pull in an EGL implementation: without libegl1/libegl-mesa0 any
# render or GPU call aborts ("Couldn't open libEGL.so.1"), so they are listed here. The real
# window (overlay) needs GLX (libglx-mesa0, llvmpipe in libgl1-mesa-dri) and libX11 (read
# by the overlay tests' screenshot fallback); Blender depends on them, they are listed so that
# nothing relies on that. The X server itself is the host's (see overlay above).
COMMON_PACKAGES=(blender libegl1 libegl-mesa0 libgl1-mesa-dri libglx-mesa0 libx11-6
  python3-pytest python3-numpy
  assimp-testmodels
  g++ cmake make pybind11-dev libeigen3-dev libglm-dev python3-dev
  libgtest-dev libbenchmark-dev liborocos-kdl-dev)

# target_settings TARGET: the per-target variables.
target_settings() {
  case $1 in
    4.3 | 43)
      TAG=43 VERSION=4.3 SUITE=trixie DISTRO="Debian 13"
      PACKAGES=("${COMMON_PACKAGES[@]}")
      APT_OPTS=(-o Acquire::Retries=3)
      ;;
    5.2 | 52)
      TAG=52 VERSION=5.2 SUITE=sid DISTRO="Debian sid"
      # Blender 5.2's own Python (_bpy_internal.http, remote asset libraries) imports cattrs
      # and requests, which Debian's package does not depend on; libgl1 and libopengl0 are
      # the GL dispatch libraries, listed like the GL stack above.
      PACKAGES=("${COMMON_PACKAGES[@]}" libgl1 libopengl0 python3-cattr python3-requests)
      # sid's Release is valid for a week only; a machine whose clock is ahead of the mirror's
      # would otherwise reject it as expired.
      APT_OPTS=(-o Acquire::Retries=3 -o Acquire::Check-Valid-Until=false)
      ;;
    *) return 1 ;;
  esac
  local var
  var=HALFJOINT_CHROOT_$TAG
  CHROOT=${!var:-/var/cache/halfjoint/$SUITE}
  CHROOT=${CHROOT%/}
  var=HALFJOINT_CHROOT_BUILD_$TAG
  CHROOT_BUILD=${!var:-build-$SUITE}
  var=HALFJOINT_CHROOT_EXTRA_PACKAGES_$TAG
  # shellcheck disable=SC2206 # a space-separated list on purpose
  [[ -n "${!var:-}" ]] && PACKAGES+=(${!var})
  LOG_DIR=$(dirname "$CHROOT")
  LOCK_FILE="$CHROOT.lock"
  BOOTSTRAPPED="$CHROOT/.halfjoint-debootstrapped"
  READY="$CHROOT/.halfjoint-ready"
}

usage() {
  local rc=${1:-2}
  awk 'NR > 1 && /^#/ { sub(/^# ?/, ""); print; next } NR > 1 { exit }' "${BASH_SOURCE[0]}" |
    if [[ $rc -eq 0 ]]; then cat; else cat >&2; fi
  exit "$rc"
}

[[ $# -gt 0 ]] || usage
case $1 in -h | --help | help) usage 0 ;; esac
target_settings "$1" || { hj_err "blender_chroot: unknown target '$1' (4.3 or 5.2)"; usage 2; }
shift

say() { hj_log "blender$TAG: $*"; }
die() { hj_die "blender$TAG: $*"; }

need_root() {
  [[ $(id -u) -eq 0 ]] || die "must run as root (debootstrap, mount and chroot need it)"
}

# ---------------------------------------------------------------- mounts
MOUNTED=() # mount points this process made, in order

# Mount points at or below $CHROOT, deepest first (from /proc/self/mountinfo).
mounts_below() {
  awk -v root="$CHROOT" '{ mp = $5; gsub(/\\040/, " ", mp)
       if (mp == root || index(mp, root "/") == 1) print length(mp) "\t" mp }' \
    /proc/self/mountinfo | sort -rn | cut -f2-
}

umount_all() {
  local mp _try mps
  for _try in 1 2 3; do
    mapfile -t mps < <(mounts_below)
    [[ ${#mps[@]} -eq 0 ]] && return 0
    for mp in "${mps[@]}"; do
      umount "$mp" 2>/dev/null || umount -l "$mp" 2>/dev/null || true
    done
  done
  mapfile -t mps < <(mounts_below)
  if [[ ${#mps[@]} -gt 0 ]]; then
    hj_err "blender$TAG: could not unmount: ${mps[*]}"
    return 1
  fi
}

cleanup() {
  local rc=$?
  if [[ ${#MOUNTED[@]} -gt 0 ]]; then
    MOUNTED=()
    if ! umount_all; then
      hj_err "blender$TAG: mounts left below $CHROOT; run: bash scripts/blender_chroot.sh $VERSION umount"
      [[ $rc -eq 0 ]] && exit 1
    fi
  fi
  exit $rc
}

# mount_at TARGET MOUNT-ARGS...: mount, after clearing a stale mount left on TARGET.
mount_at() {
  local target=$1
  shift
  mkdir -p "$target"
  if mountpoint -q "$target"; then
    say "stale mount on $target, unmounting it first"
    umount "$target" 2>/dev/null || umount -l "$target"
  fi
  mount "$@" "$target" || die "mount $* $target failed"
  MOUNTED+=("$target")
  mount --make-private "$target" 2>/dev/null || true
}

# /proc fresh; /dev and /sys as plain (non-recursive) binds, made private, so that nothing
# done inside ever propagates to the host's mounts.
mount_system() {
  [[ ${#MOUNTED[@]} -gt 0 ]] && return 0
  mount_at "$CHROOT/proc" -t proc proc
  mount_at "$CHROOT/dev" --bind /dev
  mount_at "$CHROOT/sys" --bind /sys
  cp -L /etc/resolv.conf "$CHROOT/etc/resolv.conf" 2>/dev/null || true
  # Blender (fsmenu) and others read the mount table from /etc/mtab.
  [[ -e "$CHROOT/etc/mtab" || -L "$CHROOT/etc/mtab" ]] || ln -s ../proc/self/mounts "$CHROOT/etc/mtab"
}

mount_checkout() {
  mount_system
  mount_at "$CHROOT$INNER_SRC" --bind "$HALFJOINT_ROOT"
}

# in_chroot [VAR=value...] -- COMMAND...: a clean environment inside the chroot.
in_chroot() {
  local envs=()
  while [[ $# -gt 0 && $1 != -- ]]; do
    envs+=("$1")
    shift
  done
  [[ ${1:-} == -- ]] && shift
  chroot "$CHROOT" /usr/bin/env -i HOME=/root PATH="$INNER_PATH" LANG=C.UTF-8 LC_ALL=C.UTF-8 \
    TERM="${TERM:-dumb}" TMPDIR=/tmp DEBIAN_FRONTEND=noninteractive ${CI:+CI="$CI"} \
    "${envs[@]}" "$@"
}

lock() {
  mkdir -p "$(dirname "$LOCK_FILE")"
  exec 9>"$LOCK_FILE"
  if ! flock -n 9; then
    say "waiting for another blender_chroot.sh using $CHROOT"
    flock -w 3600 9 || die "timed out waiting for the lock $LOCK_FILE"
  fi
}

# ---------------------------------------------------------------- prepare
remove_chroot() {
  umount_all || die "refusing to delete $CHROOT while something is mounted in it"
  [[ -n "$CHROOT" && "$CHROOT" != / ]] || die "bad chroot path '$CHROOT'"
  rm -rf --one-file-system "$CHROOT"
}

packages_stamp() { printf '%s\n' "$SUITE" "${PACKAGES[@]}"; }

prepare() {
  need_root
  if [[ -f "$READY" ]] && [[ "$(cat "$READY")" == "$(packages_stamp)" ]] &&
    [[ -x "$CHROOT/usr/bin/blender" ]]; then
    say "chroot ready at $CHROOT"
    return 0
  fi
  local t0 mirror log step version
  t0=$(hj_now)
  mkdir -p "$LOG_DIR"
  log="$LOG_DIR/$(basename "$CHROOT")-prepare.log"
  step="$log.step" # one step's output, classified when the step fails
  : >"$log"

  if [[ ! -f "$BOOTSTRAPPED" ]]; then
    if ! command -v debootstrap >/dev/null 2>&1; then
      say "installing debootstrap on the host"
      { DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends debootstrap ||
        { apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q \
          --no-install-recommends debootstrap; }; } </dev/null >>"$log" 2>&1 ||
        { tail -n 30 "$log" >&2; die "cannot install debootstrap (log: $log)"; }
    fi
    mirror=$(hj_debian_mirror) ||
      die "no Debian mirror found in /etc/apt/sources*; set HALFJOINT_DEBIAN_MIRROR"
    if [[ -e "$CHROOT" ]]; then
      say "removing an incomplete chroot at $CHROOT"
      remove_chroot
    fi
    say "debootstrap --variant=minbase $SUITE into $CHROOT (log: $log)"
    mkdir -p "$CHROOT"
    if ! debootstrap --variant=minbase "$SUITE" "$CHROOT" "$mirror" </dev/null >"$step" 2>&1; then
      cat "$step" >>"$log"
      tail -n 30 "$step" >&2
      [[ -f "$CHROOT/debootstrap/debootstrap.log" ]] && tail -n 20 "$CHROOT/debootstrap/debootstrap.log" >&2
      unavailable "debootstrap $SUITE from $mirror" "$log" "$step" "$CHROOT/debootstrap/debootstrap.log"
      die "debootstrap failed (log: $log); the next run starts it again"
    fi
    cat "$step" >>"$log"
    # No services start inside the chroot.
    printf '#!/bin/sh\nexit 101\n' >"$CHROOT/usr/sbin/policy-rc.d"
    chmod +x "$CHROOT/usr/sbin/policy-rc.d"
    touch "$BOOTSTRAPPED"
    say "debootstrap done in $(hj_fmt_secs $(($(hj_now) - t0)))"
  fi

  say "apt-get install --no-install-recommends ${PACKAGES[*]} (log: $log)"
  rm -f "$READY" # until the packages are in and Blender starts
  mount_system
  # shellcheck disable=SC2086 # $o: the apt options, words without blanks
  if ! in_chroot -- sh -c 'o=$1 && shift && dpkg --configure -a && apt-get update -q $o &&
        apt-get install -y -q $o --no-install-recommends "$@" && apt-get clean' \
    sh "${APT_OPTS[*]}" "${PACKAGES[@]}" </dev/null >"$step" 2>&1; then
    cat "$step" >>"$log"
    tail -n 30 "$step" >&2
    unavailable "apt-get cannot install $SUITE's packages" "$log" "$step"
    die "apt-get inside the chroot failed (log: $log)"
  fi
  cat "$step" >>"$log"
  say "checking that Blender starts headless and renders in the chroot"
  if ! in_chroot -- sh -c 'cd /tmp && exec blender --background --factory-startup \
        --python-exit-code 1 --python-expr "$1"' sh "$HJ_BLENDER_CHECK_PY" \
    </dev/null >"$step" 2>&1 || ! grep -q HALFJOINT_BPY_OK "$step"; then
    cat "$step" >>"$log"
    tail -n 30 "$step" >&2
    rm -f "$step"
    die "Blender does not start headless and render in the chroot (log: $log)"
  fi
  cat "$step" >>"$log"
  rm -f "$step"
  version=$(sed -n 's/^HALFJOINT_BPY_OK //p' "$log" | head -n 1)
  [[ $version == "$VERSION" || $version == "$VERSION".* ]] ||
    hj_err "blender$TAG: $SUITE has Blender $version now, not $VERSION: time to rename the target"
  packages_stamp >"$READY"
  say "chroot ready: Blender $version in $(hj_fmt_secs $(($(hj_now) - t0)))"
}

# What says that a failed apt-get or debootstrap could not get or install the suite's packages
# (the suite or the mirror, not this script): apt's and debootstrap's own messages.
UNAVAILABLE_RE='Unable to locate package|has no installation candidate|unmet dependencies'
UNAVAILABLE_RE+='|Unable to satisfy dependencies|held broken packages|Unable to correct problems'
UNAVAILABLE_RE+='|is not available, but is referred to|Version .* for .* was not found'
UNAVAILABLE_RE+='|Failed to fetch|Temporary failure resolving|Could not resolve|Could not connect'
UNAVAILABLE_RE+='|Unable to connect|Connection failed|Connection timed out|Connection refused'
UNAVAILABLE_RE+='|Network is unreachable|No route to host|Some index files failed to download'
UNAVAILABLE_RE+='|Hash Sum mismatch|File has unexpected size|Mirror sync in progress'
UNAVAILABLE_RE+='|is not valid yet|is expired|does not have a Release file|NO_PUBKEY|is not signed'
UNAVAILABLE_RE+='|Failed getting release|Invalid Release|Release signed by unknown key'
UNAVAILABLE_RE+="|Couldn't download|Couldn't find these debs|Failure while downloading"
UNAVAILABLE_RE+='|error processing (package|archive)|Sub-process /usr/bin/dpkg returned an error code'
UNAVAILABLE_RE+='|Failure trying to run: chroot .* dpkg'

# unavailable WHAT LOG FILE...: when one of FILEs (a failed step's output) holds such a message,
# report it and exit $EX_UNAVAILABLE; otherwise return (the caller fails as usual).
unavailable() {
  local what=$1 log=$2 reason
  shift 2
  reason=$(cat "$@" 2>/dev/null | grep -m1 -E "$UNAVAILABLE_RE" |
    sed -E 's/^(E|W|Err|Error): *//; s/[[:space:]]+/ /g; s/^ //; s/ $//' | cut -c1-200) || true
  rm -f "$log.step"
  [[ -n "$reason" ]] || return 0
  say "UNAVAILABLE: $what: $reason (log: $log)"
  exit "$EX_UNAVAILABLE"
}

# ---------------------------------------------------------------- build / test / run
build() {
  local t0
  t0=$(hj_now)
  say "building the module in $CHROOT_BUILD (Python $(in_chroot -- python3 -c 'import sys; print(sys.version.split()[0])'))"
  in_chroot -- sh -c 'cd "$1" &&
      cmake -S . -B "$2" -DPython_EXECUTABLE=/usr/bin/python3 -DCMAKE_BUILD_TYPE=Release \
        -DHALFJOINT_BUILD_TESTS=OFF -DHALFJOINT_BUILD_BENCHMARKS=OFF -DHALFJOINT_BUILD_PYTHON=ON &&
      cmake --build "$2" -j"$3"' sh "$INNER_SRC" "$CHROOT_BUILD" "$(nproc 2>/dev/null || echo 2)" ||
    die "building the module in the chroot failed"
  say "module built in $(hj_fmt_secs $(($(hj_now) - t0))): $(cd "$HALFJOINT_ROOT/$CHROOT_BUILD/python" 2>/dev/null && ls halfjoint*.so 2>/dev/null | tr '\n' ' ')"
}

blender_in_chroot() {
  in_chroot HALFJOINT_BUILD="$INNER_SRC/$CHROOT_BUILD" HALFJOINT_ROOT="$INNER_SRC" \
    -- sh -c 'cd "$1" && shift && exec blender "$@"' sh "$INNER_SRC" "$@"
}

cmd_test() {
  local args=("$@") a has_path=0
  for a in "${args[@]}"; do
    [[ $a != -* && -e "$HALFJOINT_ROOT/$a" ]] && has_path=1
  done
  [[ $has_path -eq 1 ]] || args=(tests/blender "${args[@]}")
  [[ -f "$HALFJOINT_ROOT/tests/blender/run_pytest_in_blender.py" ]] ||
    die "tests/blender/run_pytest_in_blender.py is missing"
  say "pytest in Blender $VERSION: ${args[*]}"
  set +e
  blender_in_chroot --background --factory-startup --python-exit-code 1 \
    --python tests/blender/run_pytest_in_blender.py -- "${args[@]}"
  local rc=$?
  set -e
  return $rc
}

# overlay_one BLENDER-COMMAND...: one overlay script's Blender command line (from
# scripts/testing/overlay.py, run by the host's xvfb-run: DISPLAY and XAUTHORITY set) in the
# chroot; cmd_overlay holds the lock and the mounts.
overlay_one() {
  local auth="" rc
  if [[ -n "${XAUTHORITY:-}" && -r "$XAUTHORITY" ]]; then
    auth=$(mktemp "$CHROOT/tmp/halfjoint-xauth.XXXXXX")
    cp "$XAUTHORITY" "$auth"
  fi
  set +e
  in_chroot HALFJOINT_BUILD="$INNER_SRC/$CHROOT_BUILD" HALFJOINT_ROOT="$INNER_SRC" \
    HALFJOINT_ARTIFACTS="$INNER_ARTIFACTS" HALFJOINT_PATHS_ONLY="${HALFJOINT_PATHS_ONLY:-}" \
    DISPLAY="$DISPLAY" ${auth:+XAUTHORITY="/tmp/${auth##*/}"} \
    -- sh -c 'cd "$1" && shift && exec "$@"' sh "$INNER_SRC" "$@"
  rc=$?
  set -e
  [[ -n "$auth" ]] && rm -f "$auth"
  return $rc
}

cmd_overlay() {
  local files=() f rel rc artifacts
  command -v xvfb-run >/dev/null 2>&1 ||
    die "overlay needs the host's xvfb-run (apt-get install xvfb; scripts/setup.sh does)"
  for f in "$@"; do
    rel=${f#"$HALFJOINT_ROOT"/}
    [[ $rel != /* && -f "$HALFJOINT_ROOT/$rel" ]] || die "no such file in the checkout: $f"
    files+=("$rel")
  done
  artifacts=${HALFJOINT_ARTIFACTS:-$HALFJOINT_ROOT/tests/artifacts/overlay$TAG}
  mkdir -p "$artifacts"
  artifacts=$(cd "$artifacts" && pwd)
  mount_at "$CHROOT$INNER_ARTIFACTS" --bind "$artifacts"
  set +e
  (cd "$HALFJOINT_ROOT" && /usr/bin/python3 scripts/testing/overlay.py --label "blender$TAG" \
    --artifacts "$artifacts" --launcher "$(printf '%q ' bash "$HALFJOINT_ROOT/scripts/blender_chroot.sh" \
      "$VERSION" _overlay-one)" "${files[@]}")
  rc=$?
  set -e
  rm -f "$CHROOT"/tmp/halfjoint-xauth.* # left by a timed-out file
  return $rc
}

# cmd_wheel DIR: the chroot Python's wheel from the chroot's build: the tree is laid out
# inside (scripts/packaging/wheel_tree.py, the target Python's tag), packed on the host by
# python3-wheel's `wheel pack` (the chroots have no wheel package).
cmd_wheel() {
  local dir=${1:-} tree
  [[ -n "$dir" && "$dir" != /* ]] || die "wheel: give the output folder, relative to the checkout"
  tree=$CHROOT_BUILD/wheel-tree
  in_chroot -- sh -c 'cd "$1" && exec python3 scripts/packaging/wheel_tree.py "$2" "$3"' \
    sh "$INNER_SRC" "$CHROOT_BUILD" "$tree" || die "laying out the wheel failed"
  mkdir -p "$HALFJOINT_ROOT/$dir"
  /usr/bin/python3 -m wheel pack "$HALFJOINT_ROOT/$tree" -d "$HALFJOINT_ROOT/$dir" ||
    die "wheel pack failed (the host needs python3-wheel)"
}

# cmd_install_test ZIP SCENE FRAMES OUT: the extension as a user installs it. A fresh user
# folder (BLENDER_USER_RESOURCES, all of Blender's user data) in the chroot's /tmp, no
# HALFJOINT_* variables, cwd /tmp: `blender --command extension install-file -r user_default
# -e ZIP`, then Blender starts with that user folder (the extension enabled by the install)
# and scripts/packaging/bake_installed.py bakes through it, refusing a checkout on sys.path.
cmd_install_test() {
  [[ $# -eq 4 ]] || die "install-test ZIP SCENE FRAMES OUT"
  local zip=$1 scene=$2 frames=$3 out=$4 user rc
  [[ -f "$HALFJOINT_ROOT/$zip" ]] || die "install-test: no $zip in the checkout"
  user=$(mktemp -d "$CHROOT/tmp/halfjoint-user.XXXXXX")
  set +e
  in_chroot BLENDER_USER_RESOURCES="/tmp/${user##*/}" -- sh -c 'cd /tmp &&
      blender --command extension install-file -r user_default -e "$1/$2" &&
      exec blender --background --python-exit-code 1 \
        --python "$1/scripts/packaging/bake_installed.py" -- \
        --package bl_ext.user_default.halfjoint_fatigue --scene "$1/$3" --frames "$4" \
        --out "$1/$5" --checkout "$1"' sh "$INNER_SRC" "$zip" "$scene" "$frames" "$out"
  rc=$?
  set -e
  rm -rf --one-file-system "$user"
  return $rc
}

wanted() {
  local skip=HALFJOINT_SKIP_BLENDER$TAG
  if [[ -n "${!skip:-}" ]]; then
    echo "$skip is set"
    return 1
  fi
  if ! hj_has_tests "$HALFJOINT_ROOT/tests/blender"; then
    echo "no test files in tests/blender"
    return 1
  fi
  if [[ $(id -u) -ne 0 ]]; then
    echo "not root: the $DISTRO chroot needs root"
    return 1
  fi
  if [[ $(uname -m) != x86_64 ]]; then
    echo "not x86_64"
    return 1
  fi
  echo "wanted"
}

# ---------------------------------------------------------------- main
[[ $# -gt 0 ]] || usage
cmd=$1
shift
case $cmd in
  wanted)
    wanted
    exit $?
    ;;
  _overlay-one) # internal, see cmd_overlay: the caller holds the lock and the mounts
    overlay_one "$@"
    exit $?
    ;;
esac

need_root
[[ $cmd == run || $cmd == exec ]] && [[ ${1:-} == -- ]] && shift
lock
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

case $cmd in
  prepare) prepare ;;
  build)
    prepare
    mount_checkout
    build
    ;;
  test)
    prepare
    mount_checkout
    build
    cmd_test "$@"
    ;;
  overlay)
    prepare
    mount_checkout
    build
    cmd_overlay "$@"
    ;;
  wheel)
    prepare
    mount_checkout
    build
    cmd_wheel "$@"
    ;;
  install-test)
    prepare
    mount_checkout
    cmd_install_test "$@"
    ;;
  run)
    prepare
    mount_checkout
    blender_in_chroot "$@"
    ;;
  exec)
    prepare
    mount_checkout
    [[ $# -gt 0 ]] || set -- bash
    in_chroot HALFJOINT_BUILD="$INNER_SRC/$CHROOT_BUILD" HALFJOINT_ROOT="$INNER_SRC" \
      -- sh -c 'cd "$1" && shift && exec "$@"' sh "$INNER_SRC" "$@"
    ;;
  umount)
    MOUNTED=(x) # make the trap check too
    umount_all
    say "nothing mounted below $CHROOT"
    ;;
  clean)
    remove_chroot
    rm -f "$LOCK_FILE" "$LOG_DIR/$(basename "$CHROOT")-prepare.log"
    say "removed $CHROOT"
    ;;
  *)
    hj_err "blender$TAG: unknown command '$cmd'"
    usage 2
    ;;
esac

#!/usr/bin/env bash
# Blender 4.3 (Debian 13 "trixie", Python 3.13) for halfjoint's Blender tests, in a chroot.
#
#   bash scripts/blender43.sh prepare             create/update the chroot (cached, once)
#   bash scripts/blender43.sh build               prepare + build the module in build-trixie
#   bash scripts/blender43.sh test [pytest args]  build + pytest in Blender 4.3 --background
#                                                 (tests/blender unless a path is given)
#   bash scripts/blender43.sh overlay [files]     build + each tests/overlay/test_*.py (or the
#                                                 files given) in a real Blender 4.3 window
#   bash scripts/blender43.sh run -- <blender args>   blender in the chroot, cwd = checkout
#   bash scripts/blender43.sh exec -- <command>       any command in the chroot, cwd = checkout
#   bash scripts/blender43.sh wanted              exit 0 if test.sh should run the 4.3 stages
#   bash scripts/blender43.sh umount              unmount whatever a killed run left mounted
#   bash scripts/blender43.sh clean               unmount and delete the chroot
#
# Needs root (debootstrap, mount, chroot). The chroot lives in $HALFJOINT_CHROOT (default
# /var/cache/halfjoint/trixie); the checkout is bind-mounted at /srv/halfjoint inside it,
# and every mount is undone on exit (trap). The module is built inside with its own build
# directory ($HALFJOINT_TRIXIE_BUILD, default build-trixie in the checkout) and found by
# tests/blender/run_pytest_in_blender.py through HALFJOINT_BUILD. The Debian mirror is the
# one this machine's apt uses ($HALFJOINT_DEBIAN_MIRROR overrides it).
#
# overlay: the same contract as the host's overlay stage in scripts/test.sh -- per file
#   xvfb-run -a -s "-screen 0 1280x720x24" blender --factory-startup --enable-event-simulate \
#     --python-exit-code 1 --python tests/blender/run_pytest_in_blender.py --python FILE
#   (HALFJOINT_PATHS_ONLY=1)
# with HALFJOINT_BUILD (build-trixie), HALFJOINT_ROOT and HALFJOINT_ARTIFACTS set; exit code 0
# = pass, HALFJOINT_OVERLAY_TIMEOUT (300 s) per file. Blender runs in the chroot, the X server
# is the host's Xvfb (xvfb-run of the host, package xvfb): the chroot shares the host's
# abstract X socket namespace but not its /tmp/.X*-lock files, so an Xvfb started inside
# would pick display numbers the host already uses. The cookie is copied into the chroot's
# /tmp. Screenshots and one log per file go to $HALFJOINT_ARTIFACTS (default
# tests/artifacts/overlay43), bind-mounted at /srv/halfjoint-artifacts inside.
set -euo pipefail

# shellcheck source=scripts/lib.sh
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

CHROOT=${HALFJOINT_CHROOT:-/var/cache/halfjoint/trixie}
CHROOT=${CHROOT%/}
SUITE=trixie
INNER_SRC=/srv/halfjoint
INNER_ARTIFACTS=/srv/halfjoint-artifacts
TRIXIE_BUILD=${HALFJOINT_TRIXIE_BUILD:-build-trixie}
LOG_DIR=$(dirname "$CHROOT")
LOCK_FILE="$CHROOT.lock"
# What the chroot needs to build the module and run the add-on's tests in Blender 4.3.
# Blender's package does not pull in an EGL implementation: without libegl1/libegl-mesa0 any
# render or GPU call aborts ("Couldn't open libEGL.so.1"), so they are listed here. The real
# window (overlay) needs GLX (libglx-mesa0, llvmpipe in libgl1-mesa-dri) and libX11 (read
# by the overlay tests' screenshot fallback); Blender depends on them, they are listed so that
# nothing relies on that. The X server itself is the host's (see overlay above).
PACKAGES=(blender libegl1 libegl-mesa0 libgl1-mesa-dri libglx-mesa0 libx11-6
  python3-pytest python3-numpy
  g++ cmake make pybind11-dev libeigen3-dev libglm-dev python3-dev
  libgtest-dev libbenchmark-dev liborocos-kdl-dev)
BOOTSTRAPPED="$CHROOT/.halfjoint-debootstrapped"
READY="$CHROOT/.halfjoint-ready"
INNER_PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin

b43() { hj_log "blender43: $*"; }

usage() {
  awk 'NR > 1 && /^#/ { sub(/^# ?/, ""); print; next } NR > 1 { exit }' "${BASH_SOURCE[0]}"
  exit "${1:-2}"
}

need_root() {
  [[ $(id -u) -eq 0 ]] || hj_die "blender43: must run as root (debootstrap, mount and chroot need it)"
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
    hj_err "blender43: could not unmount: ${mps[*]}"
    return 1
  fi
}

cleanup() {
  local rc=$?
  if [[ ${#MOUNTED[@]} -gt 0 ]]; then
    MOUNTED=()
    if ! umount_all; then
      hj_err "blender43: mounts left below $CHROOT; run: bash scripts/blender43.sh umount"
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
    b43 "stale mount on $target, unmounting it first"
    umount "$target" 2>/dev/null || umount -l "$target"
  fi
  mount "$@" "$target" || hj_die "blender43: mount $* $target failed"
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
    b43 "waiting for another blender43.sh using $CHROOT"
    flock -w 3600 9 || hj_die "blender43: timed out waiting for the lock $LOCK_FILE"
  fi
}

# ---------------------------------------------------------------- prepare
remove_chroot() {
  umount_all || hj_die "blender43: refusing to delete $CHROOT while something is mounted in it"
  [[ -n "$CHROOT" && "$CHROOT" != / ]] || hj_die "blender43: bad chroot path '$CHROOT'"
  rm -rf --one-file-system "$CHROOT"
}

packages_stamp() { printf '%s\n' "$SUITE" "${PACKAGES[@]}"; }

prepare() {
  need_root
  if [[ -f "$READY" ]] && [[ "$(cat "$READY")" == "$(packages_stamp)" ]] &&
    [[ -x "$CHROOT/usr/bin/blender" ]]; then
    b43 "chroot ready at $CHROOT"
    return 0
  fi
  local t0 mirror log
  t0=$(hj_now)
  mkdir -p "$LOG_DIR"
  log="$LOG_DIR/$(basename "$CHROOT")-prepare.log"
  : >"$log"

  if [[ ! -f "$BOOTSTRAPPED" ]]; then
    if ! command -v debootstrap >/dev/null 2>&1; then
      b43 "installing debootstrap on the host"
      { DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends debootstrap ||
        { apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q \
          --no-install-recommends debootstrap; }; } </dev/null >>"$log" 2>&1 ||
        { tail -n 30 "$log" >&2; hj_die "blender43: cannot install debootstrap (log: $log)"; }
    fi
    mirror=$(hj_debian_mirror) ||
      hj_die "blender43: no Debian mirror found in /etc/apt/sources*; set HALFJOINT_DEBIAN_MIRROR"
    if [[ -e "$CHROOT" ]]; then
      b43 "removing an incomplete chroot at $CHROOT"
      remove_chroot
    fi
    b43 "debootstrap --variant=minbase $SUITE into $CHROOT (log: $log)"
    mkdir -p "$CHROOT"
    if ! debootstrap --variant=minbase "$SUITE" "$CHROOT" "$mirror" </dev/null >>"$log" 2>&1; then
      tail -n 30 "$log" >&2
      [[ -f "$CHROOT/debootstrap/debootstrap.log" ]] && tail -n 20 "$CHROOT/debootstrap/debootstrap.log" >&2
      hj_die "blender43: debootstrap failed (log: $log); the next run starts it again"
    fi
    # No services start inside the chroot.
    printf '#!/bin/sh\nexit 101\n' >"$CHROOT/usr/sbin/policy-rc.d"
    chmod +x "$CHROOT/usr/sbin/policy-rc.d"
    touch "$BOOTSTRAPPED"
    b43 "debootstrap done in $(hj_fmt_secs $(($(hj_now) - t0)))"
  fi

  b43 "apt-get install --no-install-recommends ${PACKAGES[*]} (log: $log)"
  mount_system
  if ! in_chroot -- sh -c 'dpkg --configure -a && apt-get update -q -o Acquire::Retries=3 &&
        apt-get install -y -q -o Acquire::Retries=3 --no-install-recommends "$@" &&
        apt-get clean' sh "${PACKAGES[@]}" </dev/null >>"$log" 2>&1; then
    tail -n 30 "$log" >&2
    hj_die "blender43: apt-get inside the chroot failed (log: $log)"
  fi
  b43 "checking that Blender starts headless and renders in the chroot"
  if ! in_chroot -- sh -c 'cd /tmp && exec blender --background --factory-startup \
        --python-exit-code 1 --python-expr "$1"' sh "$HJ_BLENDER_CHECK_PY" \
    </dev/null >>"$log" 2>&1 || ! grep -q HALFJOINT_BPY_OK "$log"; then
    tail -n 30 "$log" >&2
    hj_die "blender43: Blender does not start headless and render in the chroot (log: $log)"
  fi
  packages_stamp >"$READY"
  b43 "chroot ready: $(grep -m1 HALFJOINT_BPY_OK "$log" | sed 's/HALFJOINT_BPY_OK/Blender/') in $(hj_fmt_secs $(($(hj_now) - t0)))"
}

# ---------------------------------------------------------------- build / test / run
build() {
  local t0
  t0=$(hj_now)
  b43 "building the module in $TRIXIE_BUILD (Python $(in_chroot -- python3 -c 'import sys; print(sys.version.split()[0])'))"
  in_chroot -- sh -c 'cd "$1" &&
      cmake -S . -B "$2" -DPython_EXECUTABLE=/usr/bin/python3 -DCMAKE_BUILD_TYPE=Release \
        -DHALFJOINT_BUILD_TESTS=OFF -DHALFJOINT_BUILD_BENCHMARKS=OFF -DHALFJOINT_BUILD_PYTHON=ON &&
      cmake --build "$2" -j"$3"' sh "$INNER_SRC" "$TRIXIE_BUILD" "$(nproc 2>/dev/null || echo 2)" ||
    hj_die "blender43: building the module in the chroot failed"
  b43 "module built in $(hj_fmt_secs $(($(hj_now) - t0))): $(cd "$HALFJOINT_ROOT/$TRIXIE_BUILD/python" 2>/dev/null && ls halfjoint*.so 2>/dev/null | tr '\n' ' ')"
}

blender_in_chroot() {
  in_chroot HALFJOINT_BUILD="$INNER_SRC/$TRIXIE_BUILD" HALFJOINT_ROOT="$INNER_SRC" \
    -- sh -c 'cd "$1" && shift && exec blender "$@"' sh "$INNER_SRC" "$@"
}

cmd_test() {
  local args=("$@") a has_path=0
  for a in "${args[@]}"; do
    [[ $a != -* && -e "$HALFJOINT_ROOT/$a" ]] && has_path=1
  done
  [[ $has_path -eq 1 ]] || args=(tests/blender "${args[@]}")
  [[ -f "$HALFJOINT_ROOT/tests/blender/run_pytest_in_blender.py" ]] ||
    hj_die "blender43: tests/blender/run_pytest_in_blender.py is missing"
  b43 "pytest in Blender 4.3: ${args[*]}"
  set +e
  blender_in_chroot --background --factory-startup --python-exit-code 1 \
    --python tests/blender/run_pytest_in_blender.py -- "${args[@]}"
  local rc=$?
  set -e
  return $rc
}

# overlay_one FILE: one overlay script, run by the host's xvfb-run (DISPLAY and XAUTHORITY
# set) from cmd_overlay, which holds the lock and the mounts.
overlay_one() {
  local file=$1 auth="" rc
  if [[ -n "${XAUTHORITY:-}" && -r "$XAUTHORITY" ]]; then
    auth=$(mktemp "$CHROOT/tmp/halfjoint-xauth.XXXXXX")
    cp "$XAUTHORITY" "$auth"
  fi
  set +e
  in_chroot HALFJOINT_BUILD="$INNER_SRC/$TRIXIE_BUILD" HALFJOINT_ROOT="$INNER_SRC" \
    HALFJOINT_ARTIFACTS="$INNER_ARTIFACTS" HALFJOINT_PATHS_ONLY=1 DISPLAY="$DISPLAY" \
    ${auth:+XAUTHORITY="/tmp/${auth##*/}"} \
    -- sh -c 'cd "$1" && exec blender --factory-startup --enable-event-simulate \
      --python-exit-code 1 --python tests/blender/run_pytest_in_blender.py --python "$2"' \
    sh "$INNER_SRC" "$file"
  rc=$?
  set -e
  [[ -n "$auth" ]] && rm -f "$auth"
  return $rc
}

cmd_overlay() {
  local files=() f rel rc log artifacts passed=0 failed=0 failed_names=()
  command -v xvfb-run >/dev/null 2>&1 ||
    hj_die "blender43: overlay needs the host's xvfb-run (apt-get install xvfb; scripts/setup.sh does)"
  if [[ $# -gt 0 ]]; then
    for f in "$@"; do
      rel=${f#"$HALFJOINT_ROOT"/}
      [[ $rel != /* && -f "$HALFJOINT_ROOT/$rel" ]] || hj_die "blender43: no such file in the checkout: $f"
      files+=("$rel")
    done
  elif [[ -d "$HALFJOINT_ROOT/tests/overlay" ]]; then
    mapfile -t files < <(cd "$HALFJOINT_ROOT" &&
      find tests/overlay -maxdepth 1 -type f -name 'test_*.py' | sort)
  fi
  if [[ ${#files[@]} -eq 0 ]]; then
    hj_err "blender43: no tests/overlay/test_*.py"
    return 5
  fi
  artifacts=${HALFJOINT_ARTIFACTS:-$HALFJOINT_ROOT/tests/artifacts/overlay43}
  mkdir -p "$artifacts"
  artifacts=$(cd "$artifacts" && pwd)
  mount_at "$CHROOT$INNER_ARTIFACTS" --bind "$artifacts"
  for f in "${files[@]}"; do
    log="$artifacts/$(basename "$f" .py).log"
    b43 "overlay: $f (Blender 4.3 window, log: $log)"
    set +e
    timeout -k 10 "${HALFJOINT_OVERLAY_TIMEOUT:-300}" \
      xvfb-run -a -s "-screen 0 1280x720x24" bash "${BASH_SOURCE[0]}" _overlay-one "$f" \
      </dev/null >"$log" 2>&1
    rc=$?
    set -e
    if [[ $rc -eq 0 ]]; then
      passed=$((passed + 1))
      b43 "overlay: PASS $f"
    else
      failed=$((failed + 1))
      failed_names+=("$f")
      b43 "overlay: FAIL $f (exit code $rc$([[ $rc -eq 124 ]] && echo ', timed out')); last lines of $log:"
      tail -n 40 "$log" | sed 's/^/    /'
    fi
  done
  rm -f "$CHROOT"/tmp/halfjoint-xauth.* # left by a timed-out file
  b43 "overlay: $passed passed, $failed failed (screenshots in $artifacts)"
  if [[ $failed -gt 0 ]]; then
    b43 "overlay failed: ${failed_names[*]}"
    return 1
  fi
}

wanted() {
  if [[ -n "${HALFJOINT_SKIP_BLENDER43:-}" ]]; then
    echo "HALFJOINT_SKIP_BLENDER43 is set"
    return 1
  fi
  if ! hj_has_tests "$HALFJOINT_ROOT/tests/blender"; then
    echo "no test files in tests/blender"
    return 1
  fi
  if [[ $(id -u) -ne 0 ]]; then
    echo "not root: the Debian 13 chroot needs root"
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
  -h | --help | help) usage 0 ;;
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
  run)
    prepare
    mount_checkout
    blender_in_chroot "$@"
    ;;
  exec)
    prepare
    mount_checkout
    [[ $# -gt 0 ]] || set -- bash
    in_chroot HALFJOINT_BUILD="$INNER_SRC/$TRIXIE_BUILD" HALFJOINT_ROOT="$INNER_SRC" \
      -- sh -c 'cd "$1" && shift && exec "$@"' sh "$INNER_SRC" "$@"
    ;;
  umount)
    MOUNTED=(x) # make the trap check too
    umount_all
    b43 "nothing mounted below $CHROOT"
    ;;
  clean)
    remove_chroot
    rm -f "$LOCK_FILE" "$LOG_DIR/$(basename "$CHROOT")-prepare.log"
    b43 "removed $CHROOT"
    ;;
  *)
    hj_err "blender43: unknown command '$cmd'"
    usage 2
    ;;
esac

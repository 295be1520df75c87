#!/usr/bin/env bash
# Release packages of halfjoint for Linux x86_64 (docs/PACKAGING.md), in dist/:
#
#   bash scripts/package.sh [build]   the module's wheels, the extension zip, the legacy zip
#   bash scripts/package.sh test      each package installed as a user does, a sample bake
#                                     through it compared with the checkout's CLI
#   bash scripts/package.sh all       build, then test (the `package` test stage)
#
# build writes
#   dist/wheels/halfjoint-<v>-cp311-cp311-linux_x86_64.whl  host Python 3.11 (Blender 3.4 here,
#                                                           official 4.2-5.0), build dir
#                                                           $HALFJOINT_BUILD (default `build`)
#   dist/wheels/halfjoint-<v>-cp313-cp313-linux_x86_64.whl  Debian 13 chroot (Blender 4.3), build-trixie
#   dist/wheels/halfjoint-<v>-cp314-cp314-linux_x86_64.whl  Debian sid chroot (Blender 5.2), build-sid
#   dist/halfjoint_fatigue-<v>.zip          the Blender 4.2+ extension with those wheels (the
#                                           manifest lists them), by `blender --command
#                                           extension build` of Blender 4.3
#   dist/halfjoint_fatigue-<v>-legacy.zip   the add-on for Blender 3.4-4.1 (Preferences > Add-ons
#                                           > Install), the three modules in compiled/
# test, each in a clean user folder with no checkout on sys.path, bakes frames
# $HALFJOINT_PACKAGE_FRAMES (default 1:30) of sample_scenes/$HALFJOINT_PACKAGE_SCENE (default
# box_lift.blend: IK, a held load, two feet) and requires fatigue.csv byte for byte equal to
# `scripts/halfjoint bake` from the checkout with the same module build:
#   Blender 3.4 (host)  the legacy zip, installed by bpy.ops.preferences.addon_install
#   Blender 4.3, 5.2    the extension, `blender --command extension install-file -r user_default`
# Outputs of test: dist/test/<blender>/{installed,cli}/.
#
# <v> is the version in addon/halfjoint_fatigue/blender_manifest.toml, the only place it is set
# (CMake reads it; bl_info must agree). Needs root (the chroots, scripts/blender_chroot.sh) and
# python3-wheel on the host. Exit code 75 when a chroot cannot be prepared (blender_chroot.sh).
set -euo pipefail

# shellcheck source=scripts/lib.sh
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

cd "$HALFJOINT_ROOT"
PY=/usr/bin/python3
DIST=dist
SCENE=${HALFJOINT_PACKAGE_SCENE:-box_lift.blend}
FRAMES=${HALFJOINT_PACKAGE_FRAMES:-1:30}
CHROOT_SH=(bash scripts/blender_chroot.sh)
HOST_BUILD=${HALFJOINT_BUILD:-build} # the host's build folder, as in scripts/test.sh
BUILD_43=${HALFJOINT_CHROOT_BUILD_43:-build-trixie} # the chroots' (scripts/blender_chroot.sh)
BUILD_52=${HALFJOINT_CHROOT_BUILD_52:-build-sid}

die() { hj_die "package: $*"; }
say() { hj_log "package: $*"; }

# run_chroot ARGS...: blender_chroot.sh, passing its exit code 75 (chroot unavailable) on.
run_chroot() {
  local rc=0
  "${CHROOT_SH[@]}" "$@" || rc=$?
  [[ $rc -eq 0 ]] && return 0
  [[ $rc -eq 75 ]] && exit 75
  die "blender_chroot.sh $* failed (exit $rc)"
}

VERSION=$($PY scripts/packaging/version.py)
$PY scripts/packaging/version.py check || exit 1

build_host_module() {
  if [[ -f "$HOST_BUILD/CMakeCache.txt" ]]; then
    cmake --build "$HOST_BUILD" -j"${HALFJOINT_JOBS:-$(nproc 2>/dev/null || echo 2)}" \
      --target halfjoint_python
  else
    bash scripts/build.sh "$HOST_BUILD" -DHALFJOINT_BUILD_TESTS=OFF -DHALFJOINT_BUILD_BENCHMARKS=OFF \
      -DHALFJOINT_BUILD_PYTHON=ON
  fi
}

cmd_build() {
  local t0 trees=() so
  t0=$(hj_now)
  $PY -c 'import wheel' 2>/dev/null || die "the host needs python3-wheel (apt-get install python3-wheel)"
  rm -rf "$DIST/wheels" "$DIST/.stage"
  mkdir -p "$DIST/wheels"
  say "wheel for the host's Python 3.11 ($HOST_BUILD)"
  build_host_module
  $PY scripts/packaging/wheel_tree.py "$HOST_BUILD" "$HOST_BUILD/wheel-tree"
  $PY -m wheel pack "$HOST_BUILD/wheel-tree" -d "$DIST/wheels"
  say "wheel for Blender 4.3's Python (chroot, $BUILD_43)"
  run_chroot 4.3 wheel "$DIST/wheels"
  say "wheel for Blender 5.2's Python (chroot, $BUILD_52)"
  run_chroot 5.2 wheel "$DIST/wheels"

  $PY scripts/packaging/stage_addon.py extension "$DIST/.stage" "$DIST/wheels"
  rm -f "$DIST/halfjoint_fatigue-$VERSION.zip"
  say "extension zip (blender --command extension build, Blender 4.3)"
  run_chroot 4.3 run -- --command extension build --source-dir "$DIST/.stage/halfjoint_fatigue" \
    --output-dir "$DIST"
  [[ -f "$DIST/halfjoint_fatigue-$VERSION.zip" ]] ||
    die "extension build wrote no $DIST/halfjoint_fatigue-$VERSION.zip"
  rm -rf "$DIST/.stage"

  for so in "$HOST_BUILD"/wheel-tree/halfjoint*.so "$BUILD_43"/wheel-tree/halfjoint*.so \
    "$BUILD_52"/wheel-tree/halfjoint*.so; do
    [[ -f "$so" ]] || die "no module in $so"
    trees+=("$so")
  done
  $PY scripts/packaging/stage_addon.py legacy "$DIST/halfjoint_fatigue-$VERSION-legacy.zip" "${trees[@]}"
  say "built in $(hj_fmt_secs $(($(hj_now) - t0))):"
  for so in "$DIST"/halfjoint_fatigue-"$VERSION"*.zip "$DIST"/wheels/*.whl; do
    printf '  %9d bytes  %s\n' "$(stat -c %s "$so")" "$so"
  done
}

# same_csv BLENDER: the installed bake's fatigue.csv is the CLI's, byte for byte.
same_csv() {
  local d=$DIST/test/$1
  cmp "$d/installed/fatigue.csv" "$d/cli/fatigue.csv" ||
    die "Blender $1: fatigue.csv of the installed package differs from the checkout's CLI"
  say "Blender $1: fatigue.csv identical ($(($(wc -l <"$d/cli/fatigue.csv") - 1)) rows), module $(
    $PY -c 'import json,sys; print(json.load(open(sys.argv[1]))["module_version"])' "$d/installed/summary.json")"
}

cmd_test() {
  local t0 zip legacy tmp rc
  t0=$(hj_now)
  zip=$DIST/halfjoint_fatigue-$VERSION.zip
  legacy=$DIST/halfjoint_fatigue-$VERSION-legacy.zip
  [[ -f "$zip" && -f "$legacy" ]] || die "no $zip or $legacy: run bash scripts/package.sh build"
  rm -rf "$DIST/test"
  mkdir -p "$DIST/test"

  say "Blender 3.4 (host): the legacy zip into a clean user scripts folder"
  tmp=$(mktemp -d /tmp/halfjoint-user.XXXXXX)
  rc=0
  (cd "$tmp" && env -i HOME="$tmp" PATH=/usr/bin:/bin LANG=C.UTF-8 TMPDIR="$tmp" \
    BLENDER_USER_SCRIPTS="$tmp/scripts" BLENDER_USER_CONFIG="$tmp/config" \
    blender --background --factory-startup --python-exit-code 1 \
    --python "$HALFJOINT_ROOT/scripts/packaging/bake_installed.py" -- \
    --package halfjoint_fatigue --legacy-zip "$HALFJOINT_ROOT/$legacy" \
    --scene "$HALFJOINT_ROOT/sample_scenes/$SCENE" --frames "$FRAMES" \
    --out "$HALFJOINT_ROOT/$DIST/test/3.4/installed" --checkout "$HALFJOINT_ROOT") || rc=$?
  rm -rf "$tmp"
  [[ $rc -eq 0 ]] || die "Blender 3.4: the bake through the legacy zip failed (exit $rc)"
  HALFJOINT_BUILD=$HOST_BUILD $PY scripts/halfjoint bake "sample_scenes/$SCENE" \
    --out "$DIST/test/3.4/cli" --frames "$FRAMES" --force >/dev/null
  same_csv 3.4

  local target
  for target in 4.3 5.2; do
    say "Blender $target (chroot): the extension via extension install-file"
    run_chroot "$target" install-test "$zip" "sample_scenes/$SCENE" "$FRAMES" \
      "$DIST/test/$target/installed"
    run_chroot "$target" exec -- python3 scripts/halfjoint bake "sample_scenes/$SCENE" \
      --out "$DIST/test/$target/cli" --frames "$FRAMES" --force >/dev/null
    same_csv "$target"
  done
  say "installed and compared on Blender 3.4, 4.3, 5.2 in $(hj_fmt_secs $(($(hj_now) - t0)))"
}

case ${1:-build} in
  build) cmd_build ;;
  test) cmd_test ;;
  all)
    cmd_build
    cmd_test
    ;;
  -h | --help | help) awk 'NR > 1 && /^#/ { sub(/^# ?/, ""); print; next } NR > 1 { exit }' "$0" ;;
  *) die "unknown command '$1' (build, test, all)" ;;
esac

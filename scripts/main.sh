#!/usr/bin/env bash
# The README's main command: from a fresh Debian 12 machine to fatigue reports and a review.
#
#   bash scripts/main.sh            # as root (or with sudo for the installs)
#
# Stages, one progress line each: setup (installs what is missing), build, bake box_lift,
# bake arm_lift (CSV + JSON + plot each), turntable of box_lift (MP4 + PNG frames), contact
# sheet of box_lift (one PNG), docs images. Everything lands in out/ (HALFJOINT_OUT overrides); the paths are listed at the end.
# Env: HALFJOINT_BUILD (default build), HALFJOINT_TURNTABLE_RES (default 640x360),
# HALFJOINT_SKIP_SETUP=1 (no apt), HALFJOINT_NO_DOCS=1 (do not refresh docs/images).
set -euo pipefail

# shellcheck source=scripts/lib.sh
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
cd "$HALFJOINT_ROOT"

OUT=${HALFJOINT_OUT:-$HALFJOINT_ROOT/out}
BUILD_DIR=${HALFJOINT_BUILD:-build}
[[ "$BUILD_DIR" = /* ]] || BUILD_DIR="$HALFJOINT_ROOT/$BUILD_DIR"
RES=${HALFJOINT_TURNTABLE_RES:-640x360}
LOGS="$OUT/logs"
PY=${HALFJOINT_PYTHON:-/usr/bin/python3}
T0=$(hj_now)
N_STAGES=7
STAGE=0

# stage NAME CMD...: one progress line, the command's output into out/logs/NAME.log; on
# failure the log's tail is shown and the run stops.
stage() {
  local name=$1 t0 rc
  shift
  STAGE=$((STAGE + 1))
  t0=$(hj_now)
  hj_log "[$STAGE/$N_STAGES] $name ..."
  "$@" >"$LOGS/$name.log" 2>&1 && rc=0 || rc=$?
  if [[ $rc -ne 0 ]]; then
    tail -n 30 "$LOGS/$name.log" | sed 's/^/    /' >&2
    hj_die "stage $name failed (exit $rc); full log: $LOGS/$name.log"
  fi
  hj_log "[$STAGE/$N_STAGES] $name done in $(hj_fmt_secs $(($(hj_now) - t0)))"
}

mkdir -p "$OUT" "$LOGS"
export HALFJOINT_BUILD="$BUILD_DIR"

if [[ -n "${HALFJOINT_SKIP_SETUP:-}" ]]; then
  STAGE=$((STAGE + 1))
  hj_log "[$STAGE/$N_STAGES] setup skipped (HALFJOINT_SKIP_SETUP)"
else
  stage setup bash scripts/setup.sh
fi
stage build bash scripts/build.sh "$BUILD_DIR" -DHALFJOINT_BUILD_TESTS=OFF \
  -DHALFJOINT_BUILD_BENCHMARKS=OFF

# The baked box_lift is kept (out/box_lift/box_lift_baked.blend) so the review renders it
# without baking again.
stage bake-box_lift "$PY" scripts/halfjoint bake sample_scenes/box_lift.blend \
  --out "$OUT/box_lift" --save "$OUT/box_lift/box_lift_baked.blend"
stage bake-arm_lift "$PY" scripts/halfjoint bake sample_scenes/arm_lift.blend \
  --out "$OUT/arm_lift" --save "$OUT/arm_lift/arm_lift_baked.blend"
# A short turntable: every 4th frame of the 8 s shot, one orbit, 48 images at 24 fps.
stage turntable "$PY" scripts/halfjoint render "$OUT/box_lift/box_lift_baked.blend" \
  --out "$OUT/box_lift/turntable" --turntable --step 4 --resolution "$RES"

# The review's contact sheet: 6 frames where fatigue peaks and changes most, and the plot.
stage sheet "$PY" scripts/halfjoint render "$OUT/box_lift/box_lift_baked.blend" \
  --out "$OUT/box_lift" --sheet --resolution "$RES"
SHEET_PNG="$OUT/box_lift/box_lift_baked_sheet.png"

TT="$OUT/box_lift/turntable"
mapfile -t PNGS < <(find "$TT/frames" -name '*.png' | sort)
[[ ${#PNGS[@]} -gt 0 ]] || hj_die "the turntable wrote no PNG frames"
FRAME_PNG="$OUT/box_lift/turntable_frame.png"
cp "${PNGS[$((${#PNGS[@]} * 3 / 4))]}" "$FRAME_PNG" # late in the hold: fatigue shows

docs_images() {
  # Small PNGs for the README, re-encoded by Blender (the one image tool sure to be here).
  mkdir -p docs/images
  blender --background --factory-startup --python-exit-code 1 --python-expr "
import bpy, sys
a = sys.argv[sys.argv.index('--') + 1:]
for src, dst, box in zip(a[0::3], a[1::3], a[2::3]):
    img = bpy.data.images.load(src)
    w, h = img.size
    bw, bh = (int(v) for v in box.split('x'))
    s = min(1.0, bw / w, bh / h)
    img.scale(max(1, int(w * s)), max(1, int(h * s)))
    img.filepath_raw = dst
    img.file_format = 'PNG'
    img.save()
" -- "$FRAME_PNG" docs/images/box_lift_turntable.png 640x360 \
    "$OUT/box_lift/fatigue.png" docs/images/box_lift_fatigue.png 640x360 \
    "$SHEET_PNG" docs/images/box_lift_sheet.png 1100x720
}
if [[ -n "${HALFJOINT_NO_DOCS:-}" ]]; then
  STAGE=$((STAGE + 1))
  hj_log "[$STAGE/$N_STAGES] docs images skipped (HALFJOINT_NO_DOCS)"
else
  stage docs-images docs_images
fi

hj_log "all done in $(hj_fmt_secs $(($(hj_now) - T0))). Outputs:"
for p in "$OUT"/box_lift/{fatigue.csv,summary.json,fatigue.png} \
  "$OUT"/arm_lift/{fatigue.csv,summary.json,fatigue.png} \
  "$TT/box_lift_baked.mp4" "$FRAME_PNG" "$SHEET_PNG"; do
  if [[ -e "$p" ]]; then printf '  %s\n' "${p#"$HALFJOINT_ROOT"/}"; else printf '  %s (MISSING)\n' "$p"; fi
done
printf '  %s\n' "${TT#"$HALFJOINT_ROOT"/}/frames/ (${#PNGS[@]} PNG frames)" "logs: ${LOGS#"$HALFJOINT_ROOT"/}/"

# shellcheck shell=bash
# Shared helpers for the halfjoint scripts. Source it; it defines functions only and sets
# HALFJOINT_ROOT (the checkout this file belongs to) when it is not set already.

if [[ -z "${HALFJOINT_ROOT:-}" ]]; then
  HALFJOINT_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
fi
export HALFJOINT_ROOT

hj_log() { printf '[halfjoint] %s\n' "$*"; }
hj_err() { printf '[halfjoint] ERROR: %s\n' "$*" >&2; }
hj_die() {
  hj_err "$*"
  exit 1
}

# hj_header NAME: a stage header that stands out in a long CI log.
hj_header() {
  printf '\n==================== %s ====================\n' "$*"
}

hj_now() { date +%s; }

# hj_fmt_secs N -> "1m05s" / "42s"
hj_fmt_secs() {
  local s=$1
  if ((s >= 60)); then printf '%dm%02ds' $((s / 60)) $((s % 60)); else printf '%ds' "$s"; fi
}

# The Debian mirror this machine's apt already uses (so no host name lives in the scripts).
# Prints e.g. "http://mirror.example/debian". HALFJOINT_DEBIAN_MIRROR overrides it.
hj_debian_mirror() {
  if [[ -n "${HALFJOINT_DEBIAN_MIRROR:-}" ]]; then
    printf '%s\n' "$HALFJOINT_DEBIAN_MIRROR"
    return 0
  fi
  local f uri=""
  # deb822 sources: the URIs of a stanza whose suites are the release itself (not -security).
  for f in /etc/apt/sources.list.d/*.sources; do
    [[ -r "$f" ]] || continue
    uri=$(awk '
      BEGIN { RS = ""; FS = "\n" }
      {
        u = ""; s = ""
        for (i = 1; i <= NF; i++) {
          if ($i ~ /^URIs:/) { u = $i; sub(/^URIs:[ \t]*/, "", u); sub(/[ \t].*/, "", u) }
          if ($i ~ /^Suites:/) { s = $i }
        }
        if (u != "" && s !~ /security/ && u ~ /\/debian\/?$/) { print u; exit }
      }' "$f")
    [[ -n "$uri" ]] && break
  done
  # One-line sources.
  if [[ -z "$uri" && -r /etc/apt/sources.list ]]; then
    uri=$(awk '$1 == "deb" && $0 !~ /security/ {
             for (i = 2; i <= NF; i++) if ($i ~ /^[a-z]+:\/\//) { print $i; exit }
           }' /etc/apt/sources.list)
  fi
  [[ -n "$uri" ]] || return 1
  printf '%s\n' "${uri%/}"
}

# hj_has_tests DIR: true when DIR holds pytest/script test files (test_*.py or *_test.py).
hj_has_tests() {
  local dir=$1
  [[ -d "$dir" ]] || return 1
  [[ -n "$(find "$dir" \( -name 'test_*.py' -o -name '*_test.py' \) -type f -print -quit)" ]]
}

# Python for `blender --background --python-expr`: imports bpy and renders a tiny Workbench
# frame (which needs a working GL/EGL stack, e.g. Mesa's llvmpipe), then prints a marker.
# shellcheck disable=SC2034
HJ_BLENDER_CHECK_PY='
import os, tempfile, bpy
scene = bpy.context.scene
scene.render.engine = "BLENDER_WORKBENCH"
scene.render.resolution_x, scene.render.resolution_y = 32, 24
scene.render.resolution_percentage = 100
path = os.path.join(tempfile.mkdtemp(prefix="halfjoint-check-"), "frame.png")
scene.render.filepath = path
bpy.ops.render.render(write_still=True)
assert os.path.getsize(path) > 0, "no image written"
os.remove(path)
os.rmdir(os.path.dirname(path))
print("HALFJOINT_BPY_OK", bpy.app.version_string)
'

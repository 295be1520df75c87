#!/usr/bin/env bash
# Blender 4.3 in the Debian 13 chroot: scripts/blender_chroot.sh 4.3 (see there).
exec bash "$(dirname "${BASH_SOURCE[0]}")/blender_chroot.sh" 4.3 "$@"

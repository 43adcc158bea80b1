#!/usr/bin/env bash
# Gathers what the device run of scripts/h100.sh needs into device/ (git-ignored; carry it):
# the release binary, the two meshes and the Vulkan loader (the device has no network).
# Usage: scripts/h100-prepare.sh [MESH_DIR]   (default ../shared/meshes)
set -euo pipefail
cd "$(dirname "$0")/.."
meshes=${1:-../shared/meshes}
cargo build --release --quiet
mkdir -p device/bin device/meshes device/lib
cp target/release/unfold device/bin/unfold
for m in graphite_violin os_mountain; do cp "$meshes/$m.obj" device/meshes/; done
loader=$(ldconfig -p | awk '/libvulkan\.so\.1 /{print $NF; exit}')
if [ -n "$loader" ]; then cp -L "$loader" device/lib/libvulkan.so.1; fi
du -sh device

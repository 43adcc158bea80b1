#!/usr/bin/env bash
# The GPU ARAP run of issue 19 on a hardware GPU: 100 ARAP iterations on graphite_violin and
# os_mountain midpoint-subdivided twice on the device (948,768 and 808,992 faces), the CPU path
# against the GPU (`unfold compare`: one LSCM start, fixed iteration count, setup timed apart),
# Jacobi against multigrid, and the device's per-dispatch cost and bandwidth (`unfold probe`)
# for the cost model; one table at the end (scripts/h100-table.py).
#
# Runs what scripts/h100-prepare.sh put in device/ (no network there): the binary, the meshes,
# and the Vulkan loader where the image has none. Finds the NVIDIA Vulkan driver (its ICD file,
# or libGLX_nvidia.so.0, for which it writes one) and says so when the image has neither.
#
# Usage: scripts/h100.sh [OUT_DIR]   (default $OUT, else /tmp/unfold-h100)
# Env: SUBDIVIDE (2), ITERATIONS (100), PRECONDITIONERS ("multigrid jacobi"),
#      MESHES ("graphite_violin os_mountain"), RUN_LIMIT_S (200, each compare),
#      BIN (device/bin/unfold), MESH_DIR (device/meshes).
set -u
cd "$(dirname "$0")/.."
out=${1:-${OUT:-/tmp/unfold-h100}}
mkdir -p "$out"
bin=${BIN:-device/bin/unfold}
dir=${MESH_DIR:-device/meshes}
sub=${SUBDIVIDE:-2}
its=${ITERATIONS:-100}
log="$out/h100.log"
say() { echo "$*" | tee -a "$log"; }

say "# unfold issue-19 device run, $(date -u +%FT%TZ)"
command -v nvidia-smi > /dev/null && nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader | tee -a "$log"
say "cpu: $(nproc) cores, $(awk '/MemTotal/{print int($2/1048576)" GiB"}' /proc/meminfo)"

# The Vulkan loader: the image's, else the carried one.
if ! ldconfig -p 2> /dev/null | grep -q 'libvulkan\.so\.1 '; then
    if [ -f device/lib/libvulkan.so.1 ]; then
        export LD_LIBRARY_PATH="$PWD/device/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
        say "vulkan loader: carried (device/lib)"
    else
        say "vulkan loader: none in the image and none carried"
    fi
fi
# The NVIDIA ICD: a file the driver installed, else one written for its library.
if [ -z "${VK_DRIVER_FILES:-}${VK_ICD_FILENAMES:-}" ]; then
    for f in /usr/share/vulkan/icd.d/nvidia_icd.json /etc/vulkan/icd.d/nvidia_icd.json \
        /usr/share/vulkan/icd.d/nvidia_icd.x86_64.json /etc/vulkan/icd.d/nvidia_icd.x86_64.json; do
        if [ -f "$f" ]; then export VK_DRIVER_FILES="$f"; break; fi
    done
fi
if [ -z "${VK_DRIVER_FILES:-}${VK_ICD_FILENAMES:-}" ]; then
    lib=$(ldconfig -p 2> /dev/null | awk '/libGLX_nvidia\.so\.0 /{print $NF; exit}')
    if [ -n "$lib" ]; then
        printf '{"file_format_version":"1.0.0","ICD":{"library_path":"%s","api_version":"1.3.0"}}\n' "$lib" > "$out/nvidia_icd.json"
        export VK_DRIVER_FILES="$out/nvidia_icd.json"
    else
        say "no NVIDIA Vulkan driver in this image (no ICD file, no libGLX_nvidia.so.0: the container lacks the 'graphics' driver capability); wgpu will find no hardware adapter"
    fi
fi
say "VK_DRIVER_FILES=${VK_DRIVER_FILES:-${VK_ICD_FILENAMES:-unset}}"
export WGPU_BACKEND=${WGPU_BACKEND:-vulkan}

timeout 120 "$bin" probe --json > "$out/probe.json" 2>> "$log" || say "probe failed (rc $?)"
cat "$out/probe.json" >> "$log"
for m in ${MESHES:-graphite_violin os_mountain}; do
    for pre in ${PRECONDITIONERS:-multigrid jacobi}; do
        f="$out/$m.x$sub.$pre.json"
        t0=$(date +%s.%N)
        timeout "${RUN_LIMIT_S:-200}" "$bin" compare "$dir/$m.obj" --subdivide "$sub" \
            --iterations "$its" --preconditioner "$pre" --json > "$f.tmp" 2>> "$log"
        rc=$?
        mv "$f.tmp" "$f"
        say "$m x$sub $pre: rc $rc, $(echo "$(date +%s.%N) - $t0" | bc 2> /dev/null || echo '?') s wall"
    done
done
if command -v python3 > /dev/null; then
    python3 scripts/h100-table.py "$out/probe.json" "$out"/*.x"$sub".*.json | tee "$out/table.md"
else
    say "no python3 here: the JSON in $out makes the table (scripts/h100-table.py)"
fi

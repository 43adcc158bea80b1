#!/usr/bin/env bash
# SLIM benchmark: `unfold param --method slim` against libigl's SLIM (PyPI `libigl`), in one run,
# both single-threaded, 50 iterations from the same start (unfold's cotangent-harmonic map on the
# circle, uniform Tutte where that flips, scaled to the 3D area), on the disk meshes (category A)
# of the shared corpus. Both results are judged by benches/slim_ref.py's own energy (symmetric
# Dirichlet, UVs scaled to the 3D area) and flip count.
#
# Usage: scripts/slim-bench.sh [MESH_DIR] [OUT_DIR]
#   UNFOLD=path/to/unfold (default target/release/unfold), ITERATIONS=50,
#   MESHES="bff_face bff_hemisphere" (default: every category A mesh of MESH_DIR/MANIFEST.md),
#   TABLE_ONLY=1 reprints the table from OUT_DIR.
set -euo pipefail
dir=${1:-../shared/meshes}
out=${2:-target/slim-bench}
unfold=${UNFOLD:-target/release/unfold}
iters=${ITERATIONS:-50}
here=$(cd "$(dirname "$0")/.." && pwd)
mkdir -p "$out"
if [ -z "${MESHES:-}" ]; then
  MESHES=$(awk -F'|' '/^\| *[^ ]+\.obj *\|/ { f=$2; c=$3; gsub(/ /,"",f); gsub(/^ +/,"",c); c=substr(c,1,1); if (c=="A") { sub(/\.obj$/,"",f); print f } }' "$dir/MANIFEST.md")
fi
export RAYON_NUM_THREADS=1 IGL_NUM_THREADS=1 OMP_NUM_THREADS=1
if [ -z "${TABLE_ONLY:-}" ]; then
  for m in $MESHES; do
    echo "slim-bench: $m" >&2
    "$unfold" param "$dir/$m.obj" -o "$out/$m.start.obj" --method tutte-cotan -q
    if [ "$(python3 "$here/benches/slim_ref.py" energy "$out/$m.start.obj" | python3 -c 'import json,sys; print(json.load(sys.stdin)["flipped"])')" != 0 ]; then
      "$unfold" param "$dir/$m.obj" -o "$out/$m.start.obj" --method tutte-uniform -q
    fi
    python3 "$here/benches/slim_ref.py" run "$dir/$m.obj" "$out/$m.start.obj" --iterations "$iters" \
      --uv-out "$out/$m.igl.obj" > "$out/$m.igl.json"
    "$unfold" param "$dir/$m.obj" -o "$out/$m.unfold.obj" --method slim --iterations "$iters" --tol 0 \
      --backend cpu --report "$out/$m.unfold.json" -q
    python3 "$here/benches/slim_ref.py" energy "$out/$m.unfold.obj" > "$out/$m.unfold.energy.json"
  done
fi
python3 - "$out" $MESHES <<'PY'
import json, sys
out, meshes = sys.argv[1], sys.argv[2:]
print("| mesh | faces | E libigl | E unfold | ratio | flipped libigl / unfold | libigl s | unfold s | speed-up |")
print("|---|---|---|---|---|---|---|---|---|")
for m in meshes:
    try:
        g = json.load(open(f"{out}/{m}.igl.json"))
        r = json.load(open(f"{out}/{m}.unfold.json"))
        e = json.load(open(f"{out}/{m}.unfold.energy.json"))
    except FileNotFoundError:
        continue
    t = r["timings"]["setup"] + r["timings"]["solve"]
    print(f"| {m} | {g['faces']} | {g['energy']:.4f} | {e['energy']:.4f} | {e['energy'] / g['energy']:.4f} | "
          f"{g['flipped']} / {e['flipped']} | {g['total_s']:.2f} | {t:.2f} | {g['total_s'] / t:.1f}x |")
PY

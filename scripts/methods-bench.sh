#!/usr/bin/env bash
# Conformal-family benchmark: unfold's LSCM, SCP, ABF++ and linear ABF against Blender's Angle
# Based, Conformal and Minimum Stretch unwraps (PyPI `bpy`), in one run, single-threaded, on the
# disk meshes (category A) of the shared corpus. Every result is judged by benches/slim_ref.py's
# own energies (conformal (s1 − s2)²/2 and symmetric Dirichlet, UVs scaled to the 3D area; ABF's
# angle energy) and flip count. Times: unfold's prepare + setup + solve (from its report; loading and writing
# excluded), Blender's `bpy.ops.uv.unwrap` call (one island, margin 0).
#
# Usage: scripts/methods-bench.sh [MESH_DIR] [OUT_DIR]
#   UNFOLD=path/to/unfold (default target/release/unfold),
#   TOOLS="lscm scp abf linear-abf bpy-angle-based bpy-conformal bpy-minimum-stretch",
#   MESHES="bff_face bff_hemisphere" (default: every category A mesh of MESH_DIR/MANIFEST.md),
#   TABLE_ONLY=1 reprints the table from OUT_DIR.
set -euo pipefail
dir=${1:-../shared/meshes}
out=${2:-target/methods-bench}
unfold=${UNFOLD:-target/release/unfold}
tools=${TOOLS:-lscm scp abf linear-abf bpy-angle-based bpy-conformal bpy-minimum-stretch}
here=$(cd "$(dirname "$0")/.." && pwd)
mkdir -p "$out"
if [ -z "${MESHES:-}" ]; then
  MESHES=$(awk -F'|' '/^\| *[^ ]+\.obj *\|/ { f=$2; c=$3; gsub(/ /,"",f); gsub(/^ +/,"",c); c=substr(c,1,1); if (c=="A") { sub(/\.obj$/,"",f); print f } }' "$dir/MANIFEST.md")
fi
export RAYON_NUM_THREADS=1 OMP_NUM_THREADS=1
if [ -z "${TABLE_ONLY:-}" ]; then
  for m in $MESHES; do
    for t in $tools; do
      echo "methods-bench: $m $t" >&2
      case $t in
        bpy-*)
          python3 "$here/benches/unwrap_ref.py" --method "${t#bpy-}" "$dir/$m.obj" "$out/$m.$t.obj" \
            --json "$out/$m.$t.json" > /dev/null ;;
        *)
          "$unfold" param "$dir/$m.obj" -o "$out/$m.$t.obj" --method "$t" --backend cpu \
            --report "$out/$m.$t.json" -q ;;
      esac
      python3 "$here/benches/slim_ref.py" energy "$out/$m.$t.obj" > "$out/$m.$t.energy.json"
    done
  done
fi
python3 - "$out" $MESHES <<'PY'
import json, os, sys
out, meshes = sys.argv[1], sys.argv[2:]
tools = os.environ.get("TOOLS", "lscm scp abf linear-abf bpy-angle-based bpy-conformal bpy-minimum-stretch").split()
print("| mesh | faces | method | conformal | ABF energy | symmetric Dirichlet | flipped | seconds |")
print("|---|---|---|---|---|---|---|---|")
for m in meshes:
    for t in tools:
        try:
            r = json.load(open(f"{out}/{m}.{t}.json"))
            e = json.load(open(f"{out}/{m}.{t}.energy.json"))
        except FileNotFoundError:
            continue
        if t.startswith("bpy-"):
            secs, faces = r["seconds"], r["faces"]
        else:
            tm = r["timings"]
            secs, faces = tm["prepare"] + tm["setup"] + tm["solve"], r["mesh"]["triangles"]
        sd = "inf (flips)" if e["energy"] == float("inf") else f"{e['energy']:.4f}"
        print(f"| {m} | {faces} | {t} | {e['conformal']:.5e} | {e['abf_energy']:.5g} | {sd} | {e['flipped']} | {secs:.3f} |")
PY

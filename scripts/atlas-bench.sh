#!/usr/bin/env bash
# Atlas benchmark: `unfold atlas` against xatlas (as is, and scaled to mean face area 1) and
# Blender's Smart UV Project, in one run, on the B–D meshes of the shared corpus. Every atlas
# is judged by the same code (`unfold metrics --atlas`, unfold::atlas::quality).
#
# Usage: scripts/atlas-bench.sh [MESH_DIR] [OUT_DIR]
#   UNFOLD=path/to/unfold (default target/release/unfold), TOOLS="unfold xatlas xatlas-scaled bpy",
#   MESHES="bff_bunny c3d_spot" (default: every B, C and D mesh of MESH_DIR/MANIFEST.md),
#   TABLE_ONLY=1 reprints the table from OUT_DIR.
# Needs: pip install xatlas bpy.  Resolution 1024, padding 2 for every tool.
set -euo pipefail
dir=${1:-../shared/meshes}
out=${2:-target/atlas-bench}
unfold=${UNFOLD:-target/release/unfold}
tools=${TOOLS:-unfold xatlas xatlas-scaled bpy}
here=$(cd "$(dirname "$0")/.." && pwd)
mkdir -p "$out"
if [ -z "${MESHES:-}" ]; then
  MESHES=$(awk -F'|' '/^\| *[^ ]+\.obj *\|/ { f=$2; c=$3; gsub(/ /,"",f); gsub(/^ +/,"",c); c=substr(c,1,1); if (c=="B"||c=="C"||c=="D") { sub(/\.obj$/,"",f); print f } }' "$dir/MANIFEST.md")
fi
if [ -z "${TABLE_ONLY:-}" ]; then
  for m in $MESHES; do
    for t in $tools; do
      echo "atlas-bench: $m $t" >&2
      if [ "$t" = unfold ]; then
        "$unfold" atlas "$dir/$m.obj" -o "$out/$m.$t.obj" --report "$out/$m.$t.json" -q ${UNFOLD_ARGS:-}
      else
        python3 "$here/benches/atlas_ref.py" --tool "$t" "$dir/$m.obj" "$out/$m.$t.obj" \
          --resolution 1024 --padding 2 --json "$out/$m.$t.json" > /dev/null
      fi
      # Padding 2 of 1024 texels: charts nearer than that count as too close (our page side
      # is 1; xatlas's UVs are over its own max(width, height)).
      "$unfold" metrics --atlas --json --min-distance 0.001953125 "$out/$m.$t.obj" > "$out/$m.$t.quality.json"
    done
  done
fi
python3 - "$out" $MESHES <<'PY'
import json, os, sys
out, meshes = sys.argv[1], sys.argv[2:]
tools = os.environ.get("TOOLS", "unfold xatlas xatlas-scaled bpy").split()
def load(m, t):
    try:
        return json.load(open(f"{out}/{m}.{t}.json")), json.load(open(f"{out}/{m}.{t}.quality.json"))
    except FileNotFoundError:
        return None
print("| mesh | faces | tool | seconds | charts | efficiency | ARAP (best scale) | L2 stretch | max chart L2 | flipped | mirrored charts | overlaps | too close | dropped |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
for m in meshes:
    for t in tools:
        rq = load(m, t)
        if rq is None:
            continue
        r, q = rq
        secs = r["timings"]["atlas"] if t == "unfold" else r["seconds"]
        dropped = 0 if t == "unfold" else r.get("dropped_faces", 0)
        print(f"| {m} | {r['mesh']['triangles'] if t == 'unfold' else r['faces']} | {t} | {secs:.3f} | {q['charts']} | {q['efficiency']:.4f} | {q['arap']:.6f} | {q['stretch']:.4f} | {q['max_chart_stretch']:.4f} | {q['flipped']} | {q['mirrored_charts']} | {q['overlaps']} | {q['close_charts']} | {dropped} |")
# The issue's figures, against each xatlas run: speed-up (meshes of 20k faces or more),
# charts within 1.1x, efficiency at least, ARAP energy at most.
if {"unfold", "xatlas", "xatlas-scaled"} <= set(tools):
    print()
    print("| mesh | faces | x faster (plain / scaled) | charts vs 1.1x (plain / scaled) | efficiency vs (plain / scaled) | ARAP vs (plain / scaled) |")
    print("|---|---|---|---|---|---|")
    for m in meshes:
        u, a, b = load(m, "unfold"), load(m, "xatlas"), load(m, "xatlas-scaled")
        if None in (u, a, b):
            continue
        (ur, uq), (ar, aq), (br, bq) = u, a, b
        f = ur["mesh"]["triangles"]
        ts = ur["timings"]["atlas"]
        mark = lambda ok: "" if ok else " ✗"
        sp = " / ".join(f"{x['seconds'] / ts:.1f}{mark(f < 20000 or x['seconds'] >= 5 * ts)}" for x in (ar, br))
        ch = " / ".join(f"{uq['charts']} vs {1.1 * x['charts']:.1f}{mark(uq['charts'] <= 1.1 * x['charts'])}" for x in (aq, bq))
        ef = " / ".join(f"{uq['efficiency']:.3f} vs {x['efficiency']:.3f}{mark(uq['efficiency'] >= x['efficiency'])}" for x in (aq, bq))
        ap = " / ".join(f"{uq['arap']:.5f} vs {x['arap']:.5f}{mark(uq['arap'] <= x['arap'])}" for x in (aq, bq))
        print(f"| {m} | {f} | {sp} | {ch} | {ef} | {ap} |")
PY

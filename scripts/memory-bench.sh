#!/usr/bin/env bash
# Peak memory of `unfold param --method arap` (CPU backend, default options) per face: on the
# largest mesh of the corpus (c3d_igea, closed, so --cut auto), on it midpoint-subdivided once
# (~1.07M faces), and on the disk mesh graphite_violin subdivided twice (~950k faces).
# Usage: scripts/memory-bench.sh [MESH_DIR] [OUT_DIR]    (UNFOLD=target/release/unfold)
set -euo pipefail
dir=${1:-../shared/meshes}
out=${2:-target/memory-bench}
unfold=${UNFOLD:-target/release/unfold}
here=$(cd "$(dirname "$0")/.." && pwd)
mkdir -p "$out"
[ -f "$out/c3d_igea_s1.obj" ] || python3 "$here/benches/subdivide.py" "$dir/c3d_igea.obj" "$out/c3d_igea_s1.obj" 1
[ -f "$out/graphite_violin_s2.obj" ] || python3 "$here/benches/subdivide.py" "$dir/graphite_violin.obj" "$out/graphite_violin_s2.obj" 2
echo "| mesh | faces | cut | peak RSS (MiB) | bytes per face | seconds | ARAP iterations |"
echo "|---|---|---|---|---|---|---|"
for m in "$dir/c3d_igea.obj:auto" "$out/c3d_igea_s1.obj:auto" "$dir/graphite_violin.obj:none" "$out/graphite_violin_s2.obj:none"; do
  f=${m%:*}; cut=${m##*:}; name=$(basename "$f" .obj)
  /usr/bin/time -f "%M %e" -o "$out/$name.time" "$unfold" param "$f" -o "$out/$name.out.obj" \
    --method arap --cut "$cut" --backend cpu --report "$out/$name.json" -q
  read -r kb secs < "$out/$name.time"
  python3 - "$out/$name.json" "$kb" "$secs" "$name" "$cut" <<'PY'
import json, sys
r = json.load(open(sys.argv[1])); kb = int(sys.argv[2]); faces = r["mesh"]["faces"]
print(f"| {sys.argv[4]} | {faces} | {sys.argv[5]} | {kb/1024:.0f} | {kb*1024/faces:.0f} | {float(sys.argv[3]):.1f} | {r['iterations']} |")
PY
done
# The same for `unfold atlas` (default options) on the closed meshes: the figure behind
# unfold::limits::ATLAS_BYTES_PER_FACE.
echo
echo "| atlas of | faces | peak RSS (MiB) | bytes per face | seconds |"
echo "|---|---|---|---|---|"
for f in "$dir/c3d_igea.obj" "$out/c3d_igea_s1.obj"; do
  name=$(basename "$f" .obj)
  /usr/bin/time -f "%M %e" -o "$out/$name.atlas.time" "$unfold" atlas "$f" -o "$out/$name.atlas.obj" \
    --report "$out/$name.atlas.json" -q
  read -r kb secs < "$out/$name.atlas.time"
  python3 - "$out/$name.atlas.json" "$kb" "$secs" "$name" <<'PY'
import json, sys
r = json.load(open(sys.argv[1])); kb = int(sys.argv[2]); faces = r["mesh"]["faces"]
print(f"| {sys.argv[4]} | {faces} | {kb/1024:.0f} | {kb*1024/faces:.0f} | {float(sys.argv[3]):.1f} |")
PY
done

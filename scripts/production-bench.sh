#!/usr/bin/env bash
# Production-like meshes (examples/production_meshes.rs: marching tetrahedra of noisy metaballs
# with floaters, and their vertex clustering) through `unfold atlas` and xatlas (PyPI, on the
# mesh scaled to mean face area 1), resolution 1024, padding 2, both judged by
# `unfold metrics --atlas`. Per-stage seconds from unfold's report; peak RSS from
# /usr/bin/time; xatlas capped at XATLAS_CAP seconds (default 600: "> 10 min") and run up to
# XATLAS_MAX faces (default 1100000).
# Usage: scripts/production-bench.sh [OUT_DIR]   (UNFOLD=target/release/unfold)
set -euo pipefail
out=${1:-target/production}
unfold=${UNFOLD:-target/release/unfold}
cap=${XATLAS_CAP:-600}
here=$(cd "$(dirname "$0")/.." && pwd)
mkdir -p "$out"
ls "$out"/metaballs_*.obj > /dev/null 2>&1 || cargo run --release --example production_meshes -- "$out"
echo "| mesh | faces | tool | seconds (load / repair / segment / parameterize / absorb / pack / write) | atlas s (repair excluded) | peak RSS (bytes/face) | charts | flipped | overlaps | efficiency |"
echo "|---|---|---|---|---|---|---|---|---|---|"
for f in $(ls "$out"/metaballs_*.obj "$out"/clustered_*.obj | grep -E '_[0-9]+\.obj$' | sort -t_ -k2 -n); do
  name=$(basename "$f" .obj)
  /usr/bin/time -f "%M" -o "$out/$name.unfold.time" "$unfold" atlas "$f" -o "$out/$name.unfold.out.obj" \
    --report "$out/$name.unfold.json" -q
  "$unfold" metrics --atlas --json --min-distance 0.001953125 "$out/$name.unfold.out.obj" > "$out/$name.unfold.q.json"
  faces=$(python3 -c "import json;print(json.load(open('$out/$name.unfold.json'))['mesh']['faces'])")
  if [ "$faces" -le "${XATLAS_MAX:-1100000}" ]; then
    if timeout "$cap" python3 "$here/benches/atlas_ref.py" --tool xatlas-scaled "$f" "$out/$name.xatlas.out.obj" \
        --resolution 1024 --padding 2 --json "$out/$name.xatlas.json" > /dev/null 2>&1; then
      "$unfold" metrics --atlas --json --min-distance 0.001953125 "$out/$name.xatlas.out.obj" > "$out/$name.xatlas.q.json"
    else
      echo "{\"timeout\": $cap}" > "$out/$name.xatlas.json"; rm -f "$out/$name.xatlas.q.json"
    fi
  fi
  python3 - "$out" "$name" "$faces" <<'PY'
import json, os, sys
out, name, faces = sys.argv[1], sys.argv[2], int(sys.argv[3])
r = json.load(open(f"{out}/{name}.unfold.json")); t = r["timings"]; q = json.load(open(f"{out}/{name}.unfold.q.json"))
kb = int(open(f"{out}/{name}.unfold.time").read().split()[-1])
print(f"| {name} | {faces} | unfold | {t['load']:.2f} / {t.get('repair', 0):.2f} / {t['segment']:.2f} / {t['parameterize']:.2f} / {t['absorb']:.2f} / {t['pack']:.2f} / {t['write']:.2f} | {t['atlas']:.2f} | {kb*1024/faces:.0f} | {q['charts']} | {q['flipped']} | {q['overlaps']} | {q['efficiency']:.4f} |")
xj = f"{out}/{name}.xatlas.json"
if os.path.exists(xj):
    x = json.load(open(xj))
    if "timeout" in x:
        print(f"| | | xatlas | | > {x['timeout']/60:.0f} min | | | | | |")
    else:
        xq = json.load(open(f"{out}/{name}.xatlas.q.json"))
        print(f"| | | xatlas | | {x['seconds']:.2f} | | {xq['charts']} | {xq['flipped']} | {xq['overlaps']} | {xq['efficiency']:.4f} |")
PY
done

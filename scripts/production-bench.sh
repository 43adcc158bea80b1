#!/usr/bin/env bash
# Production-like meshes (examples/production_meshes.rs: marching tetrahedra of noisy metaballs
# with floaters, their vertex clustering, thickened gyroid sheets, quadric decimation, and
# double-sided and flipped patches) through `unfold atlas` and xatlas (PyPI, on the mesh scaled
# to mean face area 1), resolution 1024, padding 2, both judged by `unfold metrics --atlas`.
# Each tool's own compute time (unfold's report `atlas` plus `repair`; xatlas's add_mesh +
# generate), the median of RUNS interleaved runs (unfold, xatlas, unfold, ...); xatlas only up to
# XATLAS_MAX faces (default 1100000), capped at XATLAS_CAP seconds a run (default 600:
# "> 10 min"), and run once above XATLAS_MEDIAN_MAX faces (default 200000). Per-stage seconds of
# unfold's median run; its wall time (`/usr/bin/time`, loading and writing included, the
# evaluation skipped by -q) and peak RSS.
# Usage: scripts/production-bench.sh [OUT_DIR]   (UNFOLD=target/release/unfold, RUNS=3,
#   MESHES="metaballs_104836 gyroid_84480": names in OUT_DIR, default every KIND_FACES.obj)
set -euo pipefail
out=${1:-target/production}
unfold=${UNFOLD:-target/release/unfold}
cap=${XATLAS_CAP:-600}
runs=${RUNS:-3}
here=$(cd "$(dirname "$0")/.." && pwd)
mkdir -p "$out"
ls "$out"/metaballs_*.obj > /dev/null 2>&1 || cargo run --release --example production_meshes -- "$out"
if [ -z "${MESHES:-}" ]; then
  MESHES=$(ls "$out" | grep -E '^[a-z]+_[0-9]+\.obj$' | sed 's/\.obj$//' | sort -t_ -k2 -n)
fi
echo "| mesh | faces | tool | seconds, median run: load / repair / segment / parameterize / absorb / pack / write | compute s (median of runs) | wall s | peak RSS, bytes per face | charts | flipped | overlaps | efficiency | ARAP |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|"
for name in $MESHES; do
  f="$out/$name.obj"
  faces=$(echo "$name" | sed 's/.*_//')
  for r in $(seq 1 "$runs"); do
    /usr/bin/time -f "%e %M" -o "$out/$name.unfold.$r.time" "$unfold" atlas "$f" -o "$out/$name.unfold.out.obj" \
      --report "$out/$name.unfold.$r.json" -q
    if [ "$faces" -le "${XATLAS_MAX:-1100000}" ] && { [ "$r" = 1 ] || [ "$faces" -le "${XATLAS_MEDIAN_MAX:-200000}" ]; }; then
      if timeout "$cap" python3 "$here/benches/atlas_ref.py" --tool xatlas-scaled "$f" "$out/$name.xatlas.out.obj" \
          --resolution 1024 --padding 2 --json "$out/$name.xatlas.$r.json" > /dev/null 2>&1; then
        :
      else
        echo "{\"timeout\": $cap}" > "$out/$name.xatlas.$r.json"
      fi
    fi
  done
  # Quality of the last runs' outputs (every run writes the same atlas).
  "$unfold" metrics --atlas --json --min-distance 0.001953125 "$out/$name.unfold.out.obj" > "$out/$name.unfold.q.json"
  rm -f "$out/$name.xatlas.q.json"
  if [ -f "$out/$name.xatlas.out.obj" ] && ! grep -q timeout "$out/$name.xatlas.1.json" 2>/dev/null; then
    "$unfold" metrics --atlas --json --min-distance 0.001953125 "$out/$name.xatlas.out.obj" > "$out/$name.xatlas.q.json"
  fi
  python3 - "$out" "$name" "$faces" "$runs" <<'PY'
import json, os, statistics, sys
out, name, faces, runs = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
rep = [json.load(open(f"{out}/{name}.unfold.{r}.json")) for r in range(1, runs + 1)]
tim = [open(f"{out}/{name}.unfold.{r}.time").read().split() for r in range(1, runs + 1)]
comp = [x["timings"]["atlas"] + x["timings"].get("repair", 0) for x in rep]
order = sorted(range(runs), key=lambda i: comp[i])
m = order[runs // 2]
t = rep[m]["timings"]
q = json.load(open(f"{out}/{name}.unfold.q.json"))
wall = statistics.median(float(x[0]) for x in tim)
kb = max(int(x[1]) for x in tim)
print(f"| {name} | {faces} | unfold | {t['load']:.2f} / {t.get('repair', 0):.2f} / {t['segment']:.2f} / {t['parameterize']:.2f} / {t['absorb']:.2f} / {t['pack']:.2f} / {t['write']:.2f} | {comp[m]:.2f} | {wall:.2f} | {kb*1024/faces:.0f} | {q['charts']} | {q['flipped']} | {q['overlaps']} | {q['efficiency']:.4f} | {q['arap']:.5f} |")
xs = [json.load(open(p)) for p in (f"{out}/{name}.xatlas.{r}.json" for r in range(1, runs + 1)) if os.path.exists(p)]
if xs:
    if any("timeout" in x for x in xs):
        print(f"| | | xatlas | | > {xs[0].get('timeout', 600)/60:.0f} min | | | | | | | |")
    else:
        xq = json.load(open(f"{out}/{name}.xatlas.q.json"))
        sec = statistics.median(x["seconds"] for x in xs)
        print(f"| | | xatlas ({len(xs)} run{'s' if len(xs) > 1 else ''}) | | {sec:.2f} ({sec/comp[m]:.1f}× unfold's) | | | {xq['charts']} | {xq['flipped']} | {xq['overlaps']} | {xq['efficiency']:.4f} | {xq['arap']:.5f} |")
PY
  rm -f "$out"/"$name".xatlas.[0-9].json.tmp
done

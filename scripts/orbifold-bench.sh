#!/usr/bin/env bash
# Orbifold Tutte maps (issue: seamless and cone parameterizations) on every closed genus-0
# single-component corpus mesh: each orbifold with mean-value weights and far-apart cones, and
# a single-cut LSCM (`--cut auto`) beside it. Judged by `unfold metrics --json` on the written
# OBJ: flips, the seam check (largest transition mismatch over the UV diagonal, cones found by
# their UV angle sums) and MIPS (scale-free). Seconds: prepare + setup + solve from the report.
#
# Usage: scripts/orbifold-bench.sh OUT_DIR (UNFOLD=path/to/unfold, MESHES=../shared/meshes)
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
U=${UNFOLD:-$here/target/release/unfold}
meshes=${MESHES:-$here/../shared/meshes}
mkdir -p "$1" && cd "$1"
for m in gc_fox gp_slice igl_decimated_knight igl_cow c3d_spot c3d_homer bff_bunny c3d_beast os_hammer igl_armadillo c3d_nefertiti c3d_igea; do
  f=$meshes/$m.obj
  for t in 442 333 632 2222 lscm; do
    if [ $t = lscm ]; then args=(--method lscm --cut auto); else args=(--method orbifold --orbifold $t); fi
    $U param $f -o $m.$t.obj "${args[@]}" -q --report $m.$t.json 2>$m.$t.err || { echo "$m $t FAILED"; continue; }
    $U metrics $m.$t.obj --json > $m.$t.metrics.json
    python3 - $m $t <<'PY'
import json,sys
m,t=sys.argv[1:]
r=json.load(open(f"{m}.{t}.json")); x=json.load(open(f"{m}.{t}.metrics.json"))
tm=r["timings"]; s=tm["prepare"]+tm["setup"]+tm["solve"]
tri=sum(c['triangles'] for c in r['components'])
mips=x['mips']
name=t if t!='lscm' else 'LSCM, --cut auto'
print(f"| {m} | {tri} | {name} | {x['flipped']} | {x['seams']['max_mismatch']:.1e} | {len(x['seams']['cones'])} | {mips if mips is None else round(mips,4)} | {s:.2f} |")
PY
  done
done

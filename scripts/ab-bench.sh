#!/usr/bin/env bash
# Two builds of unfold timed against each other (a refactor must not slow a mesh down): each
# run's own compute time from its report (param: prepare + setup + solve; atlas: the atlas
# stages), RUNS interleaved runs each (A, B, A, B, ...), median per mesh, and B/A.
#
# Usage: scripts/ab-bench.sh A_BIN B_BIN [OUT_DIR]
#   RUNS (default 3), PARAM_MESHES, PARAM_METHODS, ATLAS_MESHES narrow or widen the set.
set -euo pipefail
a=${1:?usage: ab-bench.sh A_BIN B_BIN [OUT_DIR]}
b=${2:?usage: ab-bench.sh A_BIN B_BIN [OUT_DIR]}
out=${3:-target/ab-bench}
dir=${MESH_DIR:-../shared/meshes}
runs=${RUNS:-3}
pm=${PARAM_MESHES:-bff_face os_mountain graphite_violin}
pk=${PARAM_METHODS:-arap lscm abf slim scp}
am=${ATLAS_MESHES:-bff_bunny os_boot bff_kitten}
mkdir -p "$out"
for r in $(seq 1 "$runs"); do
  for m in $pm; do
    for k in $pk; do
      for t in a b; do
        bin=$a; [ "$t" = b ] && bin=$b
        "$bin" param "$dir/$m.obj" -o "$out/$m.$k.$t.obj" --method "$k" --backend cpu -q \
          --report "$out/param.$m.$k.$t.$r.json"
      done
    done
  done
  for m in $am; do
    for t in a b; do
      bin=$a; [ "$t" = b ] && bin=$b
      "$bin" atlas "$dir/$m.obj" -o "$out/$m.atlas.$t.obj" -q --report "$out/atlas.$m.$t.$r.json"
    done
  done
done
python3 - "$out" "$runs" "$pm" "$pk" "$am" <<'PY'
import json, statistics, sys
out, runs, pm, pk, am = sys.argv[1], int(sys.argv[2]), *[s.split() for s in sys.argv[3:]]
def secs(path, kind):
    r = json.load(open(path))
    t = r["timings"]
    return t["prepare"] + t["setup"] + t["solve"] if kind == "param" else t["atlas"]
print("| mesh | run | A median s | B median s | B / A |")
print("|---|---|---|---|---|")
rows = [("param", m, k) for m in pm for k in pk] + [("atlas", m, None) for m in am]
for kind, m, k in rows:
    name = f"{kind}.{m}.{k}" if k else f"{kind}.{m}"
    med = [statistics.median(secs(f"{out}/{name}.{t}.{r}.json", kind) for r in range(1, runs + 1)) for t in "ab"]
    print(f"| {m} | {kind} {k or ''} | {med[0]:.3f} | {med[1]:.3f} | {med[1] / med[0]:.3f} |")
PY

#!/usr/bin/env bash
# Flip-free ARAP benchmark (issue: every method on every disk): on every disk mesh, unfold's
# unconstrained ARAP, bijective ARAP (`--injective on`) and SLIM, libigl's SLIM (100 iterations
# from unfold's SLIM start map) and Blender's Minimum Stretch, in one run, single-threaded.
# Every result is judged by benches/bijective_ref.py's own numpy code (ARAP energy at the best
# uniform scale, symmetric Dirichlet, flips) and `unfold metrics` (boundary crossings). Seconds:
# each tool's own compute time (unfold: prepare + setup + solve from its report; libigl: its
# precompute + 100 iterations; Blender: the `bpy.ops.uv.unwrap` call).
#
# Usage: scripts/bijective-bench.sh OUT_DIR MESH.obj...
#   UNFOLD=path/to/unfold (default target/release/unfold), PY=python with libigl and bpy
#   (default python3), TABLE_ONLY=1 reprints the table from OUT_DIR, ONLY_BIJECTIVE=1 reruns
#   unfold's bijective ARAP alone and keeps the other tools' files in OUT_DIR.
set -euo pipefail
out=${1:?usage: bijective-bench.sh OUT_DIR MESH.obj...}
shift
unfold=${UNFOLD:-target/release/unfold}
py=${PY:-python3}
here=$(cd "$(dirname "$0")/.." && pwd)
mkdir -p "$out"
export RAYON_NUM_THREADS=1 IGL_NUM_THREADS=1 OMP_NUM_THREADS=1
if [ -z "${TABLE_ONLY:-}" ]; then
  for path in "$@"; do
    m=$(basename "$path" .obj)
    echo "bijective-bench: $m" >&2
    tools=(arap bijective slim)
    [ -n "${ONLY_BIJECTIVE:-}" ] && tools=(bijective)
    for t in "${tools[@]}"; do
      case $t in
        arap) args=(--method arap --injective off) ;;
        bijective) args=(--method arap --injective on) ;;
        slim) args=(--method slim) ;;
      esac
      "$unfold" param "$path" -o "$out/$m.$t.obj" "${args[@]}" --backend cpu -q \
        --report "$out/$m.$t.json"
    done
    if [ -n "${ONLY_BIJECTIVE:-}" ]; then
      "$py" "$here/benches/bijective_ref.py" "$path" "$out/$m.bijective.obj" > "$out/$m.bijective.energy.json"
      "$unfold" metrics "$out/$m.bijective.obj" --json > "$out/$m.bijective.metrics.json" 2>/dev/null || true
      continue
    fi
    "$unfold" param "$path" -o "$out/$m.start.obj" --method tutte-relaxed -q
    # libigl's SLIM from unfold's own SLIM start (cotangent, uniform or relaxed Tutte).
    python3 - "$out/$m.slim.json" "$path" "$out/$m.start.obj" "$unfold" <<'PY'
import json, subprocess, sys
w = json.load(open(sys.argv[1]))["components"][0].get("start_weights") or "cotan"
subprocess.run([sys.argv[4], "param", sys.argv[2], "-o", sys.argv[3], "--method", f"tutte-{w}", "-q"], check=True)
PY
    "$py" "$here/benches/slim_ref.py" run "$path" "$out/$m.start.obj" --iterations 100 \
      --uv-out "$out/$m.igl.obj" > "$out/$m.igl.json" || echo '{"failed": true}' > "$out/$m.igl.json"
    "$py" "$here/benches/unwrap_ref.py" --method minimum-stretch "$path" "$out/$m.bpy.obj" \
      --json "$out/$m.bpy.json" > /dev/null
    for t in arap bijective slim igl bpy; do
      if [ -f "$out/$m.$t.obj" ]; then
        "$py" "$here/benches/bijective_ref.py" "$path" "$out/$m.$t.obj" > "$out/$m.$t.energy.json"
        "$unfold" metrics "$out/$m.$t.obj" --json > "$out/$m.$t.metrics.json" 2>/dev/null || true
      fi
    done
  done
fi
python3 - "$out" "$@" <<'PY'
import json, os, sys
out, paths = sys.argv[1], sys.argv[2:]
names = {"arap": "ARAP", "bijective": "bijective ARAP", "slim": "SLIM", "igl": "libigl SLIM",
         "bpy": "Blender min. stretch"}
print("| mesh | faces | method | ARAP (best scale) | symmetric Dirichlet | flipped | boundary crossings | seconds |")
print("|---|---|---|---|---|---|---|---|")
def load(p):
    try:
        return json.load(open(p))
    except Exception:
        return {}
for path in paths:
    m = os.path.splitext(os.path.basename(path))[0]
    for t, label in names.items():
        e = load(f"{out}/{m}.{t}.energy.json")
        if not e:
            print(f"| {m} | | {label} | failed | | | | |")
            continue
        mt = load(f"{out}/{m}.{t}.metrics.json")
        cr = mt.get("boundary_crossings", mt.get("metrics", {}).get("boundary_crossings", "?"))
        if t == "igl":
            sec = load(f"{out}/{m}.igl.json").get("total_s", float("nan"))
        elif t == "bpy":
            sec = load(f"{out}/{m}.bpy.json").get("seconds", float("nan"))
        else:
            tm = load(f"{out}/{m}.{t}.json").get("timings", {})
            sec = sum(tm.get(k, 0.0) for k in ("prepare", "setup", "solve"))
        sd = e["symmetric_dirichlet"]
        sd = "inf (flips)" if sd is None else f"{sd:.4f}"
        print(f"| {m} | {e['faces']} | {label} | {e['arap']:.5f} | {sd} | {e['flipped']} | {cr} | {sec:.2f} |")
PY

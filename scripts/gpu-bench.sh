#!/usr/bin/env bash
# GPU vs CPU ARAP on the same machine, one table. Runs a binary built beforehand (the GPU machine
# has no network): UNFOLD=path/to/unfold (default target/release/unfold).
# Usage: scripts/gpu-bench.sh [MESH_DIR] [ITERATIONS] [--large]
#   every disk mesh (MANIFEST category A) of MESH_DIR (default ../shared/meshes), and with
#   --large also graphite_violin subdivided 2 and 3 times (~950k, ~3.8M faces) and os_mountain
#   subdivided twice (~800k faces), generated in memory by `unfold compare --subdivide`.
# TABLE_ONLY=1 prints the table of the results already in $OUT (default gpu-bench-results).
set -uo pipefail
cd "$(dirname "$0")/.."
UNFOLD="${UNFOLD:-target/release/unfold}"
DIR="${1:-../shared/meshes}"
ITERS="${2:-100}"
LARGE="${3:-}"
OUT="${OUT:-gpu-bench-results}"
mkdir -p "$OUT"
if [ "${TABLE_ONLY:-0}" = 1 ]; then runs_skip=1; else runs_skip=0; fi
[ "$runs_skip" = 1 ] || "$UNFOLD" --version
runs=()
for f in $(awk -F'|' '$3 ~ /^ *A *$/ {gsub(/ /, "", $2); print $2}' "$DIR/MANIFEST.md"); do
  runs+=("$f:0")
done
if [ "$LARGE" = "--large" ]; then
  runs+=("graphite_violin.obj:2" "os_mountain.obj:2" "graphite_violin.obj:3")
fi
[ "$runs_skip" = 1 ] && runs=()
for r in "${runs[@]}"; do
  f="${r%%:*}"; s="${r##*:}"
  name="${f%.obj}"; [ "$s" != 0 ] && name="$name-s$s"
  echo "== $name" >&2
  "$UNFOLD" compare "$DIR/$f" --iterations "$ITERS" --subdivide "$s" --json > "$OUT/$name.json" 2> "$OUT/$name.err" \
    || echo "   (exit $?: $(tail -1 "$OUT/$name.err"))" >&2
done
python3 - "$OUT" <<'PY'
import json, sys, glob, os
rows = []
for p in sorted(glob.glob(os.path.join(sys.argv[1], "*.json"))):
    try:
        r = json.load(open(p))
    except Exception:
        continue
    ph = r["gpu_phases"]; it = max(r["iterations"], 1)
    rows.append(r)
    if len(rows) == 1:
        print(f"adapter: {r['adapter']}; {r['iterations']} ARAP iterations; CG target {r.get('cg_tol', 1e-6):g}\n")
        print("| mesh | faces | start s | setup cpu/gpu s | iter cpu s | iter gpu s | iter speed-up | E cpu | E gpu | dE rel | flips cpu/gpu | UV dev | CPU f32-start dev | local ms/it | rhs ms/it | CG ms/it | CG it/step | readback ms/it | pass |")
        print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    name = os.path.basename(p)[:-5]
    ec, eg = r["energy_cpu"][-1], r["energy_gpu"][-1]
    ic, ig = r.get("iterations_cpu_s", r["time_cpu_s"]), r.get("iterations_gpu_s", r["time_gpu_s"])
    print(f"| {name} | {r['triangles']} | {r.get('start_s', float('nan')):.3f} | {r.get('setup_cpu_s', float('nan')):.3f}/{r.get('setup_gpu_s', float('nan')):.3f} | {ic:.3f} | {ig:.3f} | {ic/ig:.2f} | {ec:.6g} | {eg:.6g} | {r['energy_rel_diff']:.1e} | {r['flipped_cpu']}/{r['flipped_gpu']} | {r['uv_deviation']:.1e} | {r.get('cpu_f32_start_deviation', float('nan')):.1e} | "
          f"{1e3*ph['local']/(it+1):.2f} | {1e3*ph['rhs']/it:.2f} | {1e3*ph['cg']/it:.1f} | {ph['cg_iterations']/max(ph['global_steps'],1):.1f} | {1e3*ph['readback']/(it+1):.2f} | {'yes' if r['pass'] else 'NO'} |")
PY

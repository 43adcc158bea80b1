#!/usr/bin/env bash
# Cone and disk flattenings against LSCM (issue: seamless and cone parameterizations), judged
# from the written OBJs by scripts/uv-stats.py (flips, area-weighted mean |ln σ1σ2| at the best
# uniform scale, mean σ1/σ2) and by `unfold metrics` (the seam check's mismatch and cones):
#   closed genus 0: BFF through cones (defaults: at most 8, target 0.25), the 442 orbifold,
#                   single-cut LSCM (`--cut auto`);
#   closed genus 1: the flat torus (`--method orbifold`) and single-cut LSCM;
#   disks (the corpus's category A): BFF (u = 0 on the boundary; harmonic and conjugate
#   extension; onto a circle), LSCM and ABF++.
# Seconds: prepare + setup + solve from the report. With BFF_PROGRAM=path/to/bff-command-line
# (Sawhney and Crane's program, built from its public source), its maps too: `--nCones=8` on
# the closed meshes, the default (u = 0) on the disks, with its wall-clock seconds (reading and
# writing included) and, on the disks, the largest corner distance from unfold's conjugate map
# (without and with the program's Laplacian shift 1e-8, `--bff-shift 1e-8`) after the best
# similarity, relative to the UV diagonal (scripts/uv-compare.py).
#
# Usage: scripts/cones-bench.sh OUT_DIR (UNFOLD=path/to/unfold, MESHES=../shared/meshes,
#   PYTHON=python3 with numpy, BFF_PROGRAM)
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
U=${UNFOLD:-$here/target/release/unfold}
meshes=${MESHES:-$here/../shared/meshes}
py=${PYTHON:-python3}
mkdir -p "$1" && cd "$1"
row() { # mesh label file.obj report.json
  $U metrics "$3" --json > "$3.metrics.json"
  $py "$here/scripts/uv-stats.py" "$3" > "$3.stats.json"
  $py - "$@" <<'PY'
import json,sys
m,label,obj,rep=sys.argv[1:]
r=json.load(open(rep)); x=json.load(open(obj+".metrics.json")); s=json.load(open(obj+".stats.json"))
tm=r["timings"]; t=tm["prepare"]+tm["setup"]+tm["solve"]
cones=[len(c["orbifold"]["cones"]) for c in r["components"] if c.get("orbifold")]
print(f"| {m} | {s['triangles']} | {label} | {cones[0] if cones else '-'} | {s['flipped']} | "
      f"{x['seams']['max_mismatch']:.1e} | {s['area_distortion_best_scale']:.4f} | "
      f"{s['mean_stretch_ratio']:.4f} | {t:.2f} |")
PY
}
program() { # mesh label compare-with... (UV files of the same mesh) -- args...
  [ -n "${BFF_PROGRAM:-}" ] || return 0
  local m=$1 label=$2; shift 2
  local with=()
  while [ "$1" != -- ]; do with+=("$1"); shift; done
  shift
  local f=$m.${label// /_}
  local t0=$(date +%s.%N)
  if "$BFF_PROGRAM" "$meshes/$m.obj" "$f.obj" "$@" > "$f.err" 2>&1; then
    local t=$(echo "$(date +%s.%N) - $t0" | bc)
    $py "$here/scripts/uv-stats.py" "$f.obj" > "$f.obj.stats.json"
    : > "$f.cmp.json"
    for w in "${with[@]}"; do $py "$here/scripts/uv-compare.py" "$w" "$f.obj" >> "$f.cmp.json"; done
    $py - "$m" "$label" "$f.obj" "$t" "$f.cmp.json" <<'PY'
import json,sys
m,label,obj,t,cmp=sys.argv[1:]
s=json.load(open(obj+".stats.json"))
dev=" / ".join(f"{json.loads(l)['max']:.1e}" for l in open(cmp) if l.strip())
print(f"| {m} | {s['triangles']} | {label} | - | {s['flipped']} | {dev or '-'} | "
      f"{s['area_distortion_best_scale']:.4f} | {s['mean_stretch_ratio']:.4f} | {float(t):.2f} |")
PY
  else
    echo "| $m | | $label | FAILED: $(tail -1 "$f.err") |"
  fi
}
run() { # mesh label args...
  local m=$1 label=$2; shift 2
  local f=$m.${label// /_}
  if $U param "$meshes/$m.obj" -o "$f.obj" -q --report "$f.json" "$@" 2> "$f.err"; then
    row "$m" "$label" "$f.obj" "$f.json"
  else
    echo "| $m | | $label | FAILED: $(tail -1 "$f.err") |"
  fi
}
echo "| mesh | triangles | map | cones | flipped | seam mismatch (program: deviation from conjugate / from conjugate with the shift) | area distortion | mean σ1/σ2 | seconds |"
echo "|---|---|---|---|---|---|---|---|---|"
for m in ${CLOSED:-gc_fox gp_slice igl_decimated_knight igl_cow c3d_spot c3d_homer bff_bunny c3d_beast os_hammer igl_armadillo c3d_nefertiti c3d_igea}; do
  run $m "BFF cones" --method bff
  run $m "orbifold 442" --method orbifold
  run $m "LSCM cut" --method lscm --cut auto
  program $m "BFF program, 8 cones" -- --nCones=8
done
for m in ${TORI:-os_torus bff_kitten}; do
  run $m "flat torus" --method orbifold
  run $m "LSCM cut" --method lscm --cut auto
done
disks=${DISKS:-$(awk -F'|' '/^\| *[^ ]+\.obj *\|/ { f=$2; c=$3; gsub(/ /,"",f); gsub(/ /,"",c); if (substr(c,1,1)=="A") { sub(/\.obj$/,"",f); print f } }' "$meshes/MANIFEST.md")}
for m in $disks; do
  run $m "BFF" --method bff
  run $m "BFF conjugate" --method bff --bff-extension conjugate
  [ -n "${BFF_PROGRAM:-}" ] && run $m "BFF as the program" --method bff --bff-extension conjugate --bff-shift 1e-8
  run $m "BFF circle" --method bff --bff-boundary circle
  run $m "LSCM" --method lscm
  run $m "ABF" --method abf
  program $m "BFF program" "$m.BFF_conjugate.obj" "$m.BFF_as_the_program.obj" --
done
